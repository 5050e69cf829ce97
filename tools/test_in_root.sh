#!/usr/bin/env bash
# test_in_root.sh SUITE ROOT [PARTS] -- MesoPack's tests in a Debian root with another FreeCAD (made, once, by
# tools/fc1root.sh; commands run inside it by tools/fc1run.sh).
#
#   SUITE  trixie (FreeCAD 1.0) | forky (FreeCAD 1.1)
#   ROOT   the root's folder (made when missing)
#   PARTS  what to run, comma-separated (default: core,app,gui): core = tests/core and the core's doctests
#          (this root's Python and numpy), app = tests/app, gui = tests/gui/run.sh (a FreeCAD window under Xvfb)
#   Environment: MESOPACK_OUT (artefacts; default out/<SUITE>).
set -euo pipefail
SUITE=$1; ROOT=$2; PARTS=${3:-core,app,gui}
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
REPO=$(cd "$HERE/.." && pwd)
OUT=${MESOPACK_OUT:-$REPO/out/$SUITE}
cd "$REPO"
FC1_SUITE=$SUITE bash "$HERE/fc1root.sh" "$ROOT"
V=$("$HERE/fc1run.sh" "$ROOT" freecadcmd -c "import FreeCAD; print('FCVER', '.'.join(FreeCAD.Version()[:3]))" 2>/dev/null \
    | sed -n 's/^FCVER //p' | tail -n 1)
PY=$("$HERE/fc1run.sh" "$ROOT" python3 -c "import sys, numpy; print(sys.version.split()[0], 'numpy', numpy.__version__)")
run() { "$HERE/fc1run.sh" "$ROOT" env PYTHONDONTWRITEBYTECODE=1 "$@"; }
# a pytest folder of its own (/tmp is shared with the host and the other root: test_roots.sh runs two at once)
TMPB=/tmp/mesopack-pytest-$SUITE
status=0
for part in ${PARTS//,/ }; do
    t0=$(date +%s)
    case "$part" in
        core)
            echo "== FreeCAD $V ($SUITE root $ROOT; Python $PY): core tests and the core's doctests"
            run python3 -m pytest -q -p no:cacheprovider --basetemp="$TMPB" -W ignore::DeprecationWarning tests/core \
                || status=1
            run PATH_TO_FREECAD_LIBDIR=/usr/lib/freecad-python3/lib \
                python3 -m pytest -q -p no:cacheprovider --doctest-modules freecad/mesopack/core || status=1 ;;
        app)
            echo "== FreeCAD $V ($SUITE root): app tests"
            run python3 -m pytest -q -p no:cacheprovider --basetemp="$TMPB" -W ignore::DeprecationWarning tests/app \
                || status=1 ;;
        gui)
            echo "== FreeCAD $V ($SUITE root): GUI tests (FreeCAD window under Xvfb, in the same root)"
            if [ -x "$ROOT/usr/bin/freecad" ] && [ -x "$ROOT/usr/bin/xvfb-run" ]; then
                run MESOPACK_OUT="$OUT" tests/gui/run.sh || status=1
            else
                echo "FAIL: the $SUITE root has no freecad GUI or xvfb-run (remake it: FC1_FORCE=1 FC1_SUITE=$SUITE tools/fc1root.sh $ROOT)"
                status=1
            fi ;;
        *) echo "test_in_root.sh: unknown part '$part' (core, app, gui)" >&2; exit 2 ;;
    esac
    echo "-- FreeCAD $V $part: $(( $(date +%s) - t0 )) s"
done
exit $status
