"""Progress for a log: one line per stage, and within a stage at most one line every few seconds.

The ``progress(done, message)`` callbacks of MesoPack's long calls (``api.generate``, ``api.mesh``,
``api.solve_elastic``, ``pack``) are called many times a second with messages such as "checking and reading the
mesh (66 s)". A terminal shows them in one live line (the CLI's bar); a log file, a macro's Report view or a CI
log wants a line when the stage changes and otherwise one every ``every`` seconds. Pure Python.
"""

from __future__ import annotations

import re
import time

__all__ = ["ProgressLog", "stage_of"]

_COUNTERS = re.compile(r"\([^)]*\)|[-+]?\d[\d,]*(\.\d+)?\s*(%|s\b|of\b)?")


def stage_of(message):
    """The stage a progress message names: the message without its counters (numbers, times, parentheses)."""
    return " ".join(_COUNTERS.sub(" ", str(message or "")).split())


class ProgressLog:
    """A ``progress(done, message)`` callback that writes ``write(line)`` when the stage changes
    (:func:`stage_of`), at most every ``every`` seconds within a stage, and once at the end (``done`` >= 1).
    ``clock``: the time source (tests). ``lines`` counts what was written."""

    def __init__(self, write=print, every=5.0, clock=time.monotonic, prefix=""):
        self.write = write
        self.every = float(every)
        self.clock = clock
        self.prefix = prefix
        self.stage = None
        self.last = None
        self.lines = 0
        self.finished = False

    def __call__(self, done, message=""):
        now = self.clock()
        stage = stage_of(message)
        done = float(done)
        end = done >= 1.0 and not self.finished
        if stage == self.stage and not end and self.last is not None and now - self.last < self.every:
            return
        self.stage, self.last = stage, now
        self.finished = self.finished or done >= 1.0
        self.lines += 1
        self.write(f"{self.prefix}{100 * done:5.1f} %  {message}")
