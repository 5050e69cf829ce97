"""How MesoPack shows an error to a user in one line (the CLI, the Report view, the task panel)."""

from __future__ import annotations

__all__ = ["one_line"]


def one_line(e: BaseException) -> str:
    """The first non-empty line of ``str(e)``, or the exception's class name when it has no message.

    >>> one_line(ValueError("packing.min_gap must be >= 0\\n(details)"))
    'packing.min_gap must be >= 0'
    >>> one_line(KeyboardInterrupt())
    'KeyboardInterrupt'
    """
    s = str(e).strip().splitlines()
    return s[0].strip() if s else type(e).__name__
