"""``python3 -m freecad.mesopack`` entry point.

SIGINT and SIGTERM get one line and exit 130 / 143 from the moment this module runs (before it, during Python's
own start-up, about 0.1 s here, Python's defaults apply): while the modules load (numpy and scipy take a second
or more on a busy machine) a handler installed here answers at once; nothing has been written yet.
(Python's own KeyboardInterrupt may be raised inside an import and swallowed by a library's bare ``except``, and
SIGTERM kills without a word until ``cli.main`` installs its handler.) ``cli.main`` then takes over both.
"""

import os
import signal
import sys


def _early_exit(signum, frame):
    word, code = ("interrupted", 130) if signum == signal.SIGINT else ("terminated", 143)
    os.write(2, f"mesopack: {word} while starting; nothing written\n".encode())
    os._exit(code)


_EARLY = {}
for _sig in (signal.SIGINT, signal.SIGTERM):
    try:
        if signal.getsignal(_sig) is not signal.SIG_IGN:  # an ignored signal stays ignored (nohup, background)
            _EARLY[_sig] = signal.signal(_sig, _early_exit)
    except (ValueError, OSError):  # not the main thread
        pass

from . import core  # noqa: E402,F401 - numpy and scipy load under the early handler (cli imports them lazily:
#                       a KeyboardInterrupt inside numpy's import came out as an ImportError traceback)
from .cli import main  # noqa: E402 - after the handlers, on purpose

if __name__ == "__main__":
    if signal.SIGINT in _EARLY:  # KeyboardInterrupt again: cli.main reports it (SIGTERM: main installs its own)
        signal.signal(signal.SIGINT, _EARLY[signal.SIGINT])
    sys.exit(main())
