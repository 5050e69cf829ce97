"""Grading curves: Fuller, Bolomey and measured sieve tables.

All curves give the cumulative percentage passing, ``passing(d)`` in %, for sieve sizes ``d`` in mm.

How a sieve table is read between sieves is part of the curve (``interpolation``):

* ``"linear"``: passing is linear in the sieve size d between two table rows (the paper's reading);
* ``"log"``: passing is linear in log(d) (the usual reading of a grading chart drawn on a log axis).

Below the smallest sieve of a table the curve is undefined unless a ``tail`` model is given (Fuller or Bolomey),
which is then scaled to meet the table at its smallest sieve: ``P(d) = P(d0) * M(d) / M(d0)``.
"""

from __future__ import annotations

import math
from typing import Optional, Sequence, Tuple, Union

import numpy as np

ArrayLike = Union[float, Sequence[float], np.ndarray]

__all__ = ["GradingError", "Grading", "Fuller", "Bolomey", "SieveTable"]


class GradingError(ValueError):
    """A grading curve that cannot be used (one line, naming the problem); ``err.key`` is the mix key it is about
    (``"grading.sieves"``, ``"grading.dmax"``, ...), as for :class:`~freecad.mesopack.core.mix.MixError`."""

    def __init__(self, message, key=None):
        super().__init__(message)
        self.key = key

    def __reduce__(self):
        return (type(self), (str(self), self.key))


class Grading:
    """Base class: a cumulative passing curve in % against sieve size in mm."""

    kind = "base"
    interpolation = "linear"

    def passing(self, d: ArrayLike) -> Union[float, np.ndarray]:
        """Cumulative percentage passing.

        Parameters
        ----------
        d : float or (n,) array_like
            Sieve sizes in mm.

        Returns
        -------
        float or (n,) ndarray
            Passing in %, in [0, 100]; NaN where the curve is undefined (see :meth:`domain`). A scalar ``d`` gives
            a float (Fuller and Bolomey: a 0-d array).
        """
        raise NotImplementedError

    def domain(self) -> Tuple[float, float]:
        """The sieve sizes between which the curve is defined.

        Returns
        -------
        (dlow, dhigh) : tuple of float
            mm; ``dhigh`` is ``inf`` for a table that reaches 100 %.
        """
        raise NotImplementedError

    def sample_points(self, dmin: float, dmax: float, extra: Sequence[float] = ()) -> list:
        """The curve at dmin, dmax, ``extra`` and its own nodes in between (what a mesostructure file stores).

        Parameters
        ----------
        dmin, dmax : float
            The simulated size range, mm.
        extra : sequence of float
            More sieves to include (e.g. the class sieves), mm.

        Returns
        -------
        list of [sieve mm, passing %]
            Sorted by sieve, sieves distinct.
        """
        pts = {float(dmin), float(dmax)}
        pts.update(float(x) for x in extra)
        pts.update(x for x in self.nodes() if dmin <= x <= dmax)
        s = np.array(sorted(pts))
        return [[float(a), float(b)] for a, b in zip(s, np.atleast_1d(self.passing(s)))]

    def nodes(self) -> list:
        """The curve's own breakpoints in mm (a table's sieves; none for Fuller and Bolomey)."""
        return []


def _check_positive(name, value):
    if not (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
            and value > 0):
        raise GradingError(f"{name} must be a positive number of mm, got {value!r}", key=name)
    return float(value)


class Fuller(Grading):
    """Fuller's curve, Eq. (1): P = 100 sqrt(d / Dmax).

    Parameters
    ----------
    dmax : float
        Dmax in mm, positive and finite.

    Raises
    ------
    GradingError
        For a Dmax that is not a positive finite number.

    Examples
    --------
    >>> float(Fuller(16.0).passing(4.0))
    50.0
    """

    kind = "fuller"

    def __init__(self, dmax: float):
        self.dmax = _check_positive("grading.dmax", dmax)

    def passing(self, d: ArrayLike) -> np.ndarray:
        d = np.asarray(d, dtype=float)
        return 100.0 * np.sqrt(np.clip(d, 0.0, self.dmax) / self.dmax)

    def domain(self) -> Tuple[float, float]:
        return 0.0, self.dmax


class Bolomey(Grading):
    """Bolomey's curve, Eq. (2): P = A + (100 - A) sqrt(d / Dmax).

    Parameters
    ----------
    dmax : float
        Dmax in mm, positive and finite.
    a : float
        Bolomey's A in %, in [0, 100).

    Raises
    ------
    GradingError
        For a Dmax or an A out of range.

    Examples
    --------
    >>> float(Bolomey(16.0, 10.0).passing(4.0))
    55.0
    """

    kind = "bolomey"

    def __init__(self, dmax: float, a: float):
        self.dmax = _check_positive("grading.dmax", dmax)
        if not (isinstance(a, (int, float)) and not isinstance(a, bool) and 0.0 <= a < 100.0):
            raise GradingError(f"grading.a (Bolomey's A) must be in [0, 100), got {a!r}", key="grading.a")
        self.a = float(a)

    def passing(self, d: ArrayLike) -> np.ndarray:
        d = np.asarray(d, dtype=float)
        return self.a + (100.0 - self.a) * np.sqrt(np.clip(d, 0.0, self.dmax) / self.dmax)

    def domain(self) -> Tuple[float, float]:
        return 0.0, self.dmax


class SieveTable(Grading):
    """A measured sieve table: rows [sieve mm, passing %] in any order.

    Parameters
    ----------
    rows : sequence of (2,) [sieve mm, passing %]
        At least two rows. Sorted by sieve, the passing must be non-decreasing, within [0, 100], and the sieves
        distinct and positive.
    interpolation : {"linear", "log"}
        Passing linear in d or in log d between rows.
    tail : Grading, optional
        The model below the smallest sieve, scaled to meet the table there; without it the curve is undefined
        (NaN) below the table.

    Raises
    ------
    GradingError
        Naming the first bad row or value.

    Examples
    --------
    >>> t = SieveTable([[16, 100], [4, 40], [8, 70]])
    >>> float(t.passing(6.0)), t.domain()
    (55.0, (4.0, inf))
    """

    kind = "sieve"

    def __init__(self, rows: Sequence[Sequence[float]], interpolation: str = "linear",
                 tail: Optional[Grading] = None):
        if interpolation not in ("linear", "log"):
            raise GradingError(f"grading.interpolation must be 'linear' or 'log', got {interpolation!r}",
                               key="grading.interpolation")
        self.interpolation = interpolation
        if not isinstance(rows, (list, tuple)):
            raise GradingError("grading.sieves must be a list of [sieve mm, passing %] pairs", key="grading.sieves")
        for k, row in enumerate(rows):
            if not isinstance(row, (list, tuple)) or any(
                    isinstance(x, bool) or not isinstance(x, (int, float)) for x in row):
                raise GradingError(f"grading.sieves[{k}] must be a pair of numbers [sieve mm, passing %], "
                                   f"got {row!r}", key="grading.sieves")
            if any(isinstance(x, int) and abs(x) > 2 ** 63 for x in row):
                raise GradingError(f"grading.sieves[{k}] holds a number out of range", key="grading.sieves")
        try:
            arr = np.array(rows, dtype=float)
        except (TypeError, ValueError):
            raise GradingError("grading.sieves must be a list of [sieve mm, passing %] pairs",
                               key="grading.sieves") from None
        if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 2:
            raise GradingError("grading.sieves must hold at least two [sieve mm, passing %] pairs",
                               key="grading.sieves")
        if not np.all(np.isfinite(arr)):
            raise GradingError("grading.sieves holds a value that is not a finite number", key="grading.sieves")
        if np.any(arr[:, 0] <= 0):
            bad = arr[arr[:, 0] <= 0][0, 0]
            raise GradingError(f"grading.sieves: sieve sizes must be positive, got {bad:g} mm", key="grading.sieves")
        if np.any((arr[:, 1] < 0) | (arr[:, 1] > 100)):
            bad = arr[(arr[:, 1] < 0) | (arr[:, 1] > 100)][0]
            raise GradingError(f"grading.sieves: passing at {bad[0]:g} mm is {bad[1]:g} %, outside 0-100 %",
                               key="grading.sieves")
        order = np.argsort(arr[:, 0], kind="stable")
        arr = arr[order]
        if np.any(np.diff(arr[:, 0]) == 0):
            dup = arr[1:][np.diff(arr[:, 0]) == 0][0, 0]
            raise GradingError(f"grading.sieves: sieve {dup:g} mm appears twice", key="grading.sieves")
        dec = np.diff(arr[:, 1]) < 0
        if np.any(dec):
            k = int(np.argmax(dec))
            raise GradingError(
                "grading.sieves is not monotonic: passing falls from "
                f"{arr[k, 1]:g} % at {arr[k, 0]:g} mm to {arr[k + 1, 1]:g} % at {arr[k + 1, 0]:g} mm",
                key="grading.sieves")
        self.sieves = arr[:, 0].copy()
        self.values = arr[:, 1].copy()
        self.tail = tail

    def nodes(self) -> list:
        return [float(x) for x in self.sieves]

    def domain(self) -> Tuple[float, float]:
        low = 0.0 if self.tail is not None else float(self.sieves[0])
        high = math.inf if self.values[-1] >= 100.0 else float(self.sieves[-1])
        return low, high

    def passing(self, d: ArrayLike) -> Union[float, np.ndarray]:
        d = np.asarray(d, dtype=float)
        scalar = d.ndim == 0
        d = np.atleast_1d(d)
        s, v = self.sieves, self.values
        if self.interpolation == "log":
            out = np.interp(np.log(np.maximum(d, 1e-300)), np.log(s), v)
        else:
            out = np.interp(d, s, v)
        below = d < s[0]
        if np.any(below):
            if self.tail is None:
                out[below] = np.nan
            else:
                out[below] = v[0] * self.tail.passing(d[below]) / self.tail.passing(s[0])
        above = d > s[-1]
        if np.any(above):
            out[above] = 100.0 if v[-1] >= 100.0 else np.nan
        return float(out[0]) if scalar else out
