#!/usr/bin/env python3
"""Run a script under ``freecadcmd`` and exit non-zero when the script raised.

    python3 tests/fc_run.py SCRIPT [ARGS...]

``freecadcmd`` exits 0 even when its script raises, so the script is run through a small wrapper that executes
it with ``runpy`` (``__name__ == "__main__"``, ``sys.argv = [SCRIPT, ARGS...]``) inside try/except and writes a
marker file: ``ok`` on success, the traceback otherwise. This runner checks the marker and exits 0 (ok), 1 (the
script raised; the traceback is printed) or 2 (freecadcmd died or never ran the wrapper).
Environment: FREECADCMD (default ``freecadcmd``), FC_RUN_TIMEOUT (s, default 3600). The script's environment
is passed on (e.g. MESOPACK_OUT).
"""

import os
import subprocess
import sys
import tempfile

WRAPPER = r'''
import os, sys, runpy, traceback
_marker = {marker!r}
_script = {script!r}
sys.argv = [_script] + {args!r}
_root = {root!r}
if _root not in sys.path:
    sys.path.insert(0, _root)
try:
    runpy.run_path(_script, run_name="__main__")
except SystemExit as _e:
    _code = _e.code if isinstance(_e.code, int) else (0 if _e.code is None else 1)
    with open(_marker, "w") as _f:
        _f.write("ok\n" if _code == 0 else "SystemExit(%r)\n" % (_e.code,))
except BaseException:
    with open(_marker, "w") as _f:
        _f.write(traceback.format_exc())
else:
    with open(_marker, "w") as _f:
        _f.write("ok\n")
'''


def main(argv):
    if len(argv) < 2:
        print(__doc__)
        return 2
    script = os.path.abspath(argv[1])
    if not os.path.exists(script):
        print(f"fc_run: no such script: {script}", file=sys.stderr)
        return 2
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    fd, marker = tempfile.mkstemp(prefix="fc_run_", suffix=".marker")
    os.close(fd)
    os.unlink(marker)
    fd, wrapper = tempfile.mkstemp(prefix="fc_run_", suffix=".py")
    with os.fdopen(fd, "w") as f:
        f.write(WRAPPER.format(marker=marker, script=script, args=list(argv[2:]), root=root))
    cmd = [os.environ.get("FREECADCMD", "freecadcmd"), wrapper]
    try:
        proc = subprocess.run(cmd, timeout=float(os.environ.get("FC_RUN_TIMEOUT", "3600")))
        if not os.path.exists(marker):
            print(f"fc_run: freecadcmd exited with {proc.returncode} without finishing {script}", file=sys.stderr)
            return 2
        with open(marker) as f:
            text = f.read()
        if text.strip() == "ok":
            return 0
        print(f"fc_run: {script} failed:\n{text}", file=sys.stderr)
        return 1
    except subprocess.TimeoutExpired:
        print(f"fc_run: {script} timed out", file=sys.stderr)
        return 2
    finally:
        for p in (marker, wrapper):
            if os.path.exists(p):
                os.unlink(p)


if __name__ == "__main__":
    sys.exit(main(sys.argv))
