#!/usr/bin/env bash
# MesoPack GUI tests in a real FreeCAD window under Xvfb.
#   tests/gui/run.sh            all tests (model tests with pytest, then the GUI session, then the macro replay)
#   MESOPACK_GUI_ONLY=test_fuller_run,test_save_macro tests/gui/run.sh
# Artefacts: out/screenshots/*.png, out/gui_results.json, out/gui_tests.log, out/report_view.txt,
#            out/gui_macro.py (the commands recorded from the GUI, replayed headless by replay_macro.py).
# Exits non-zero on any failure.
set -uo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
PYTHON="${PYTHON:-/usr/bin/python3}"
FREECAD="${FREECAD:-freecad}"
FREECADCMD="${FREECADCMD:-freecadcmd}"
OUT="${MESOPACK_OUT:-$ROOT/out}"
mkdir -p "$OUT/screenshots"
rm -f "$OUT/gui_results.json" "$OUT/gui_macro.py" "$OUT/gui_replay_ok" "$OUT"/screenshots/*.png
status=0

echo "== GUI model tests (pytest, no FreeCAD)"
"$PYTHON" -m pytest -q -p no:cacheprovider "$HERE"/test_model*.py || status=1

for tool in "$FREECAD" "$FREECADCMD" xvfb-run; do
  command -v "$tool" >/dev/null 2>&1 || { echo "FAIL: $tool not found (make deps installs freecad, xvfb, xauth)"; exit 1; }
done

# A private HOME, prepared as a user's first start leaves it (tests/gui/prepare_home.py: the FreeCAD under test
# makes its own user folders, so 1.1 finds no "previous version" to migrate, and its first-start page is marked
# answered), with this checkout linked into that version's user Mod folder.
FCHOME="$(mktemp -d /tmp/mesopack-gui-home.XXXXXX)"
trap 'rm -rf "$FCHOME"' EXIT
HOME="$FCHOME" MESOPACK_PREPARE_OUT="$FCHOME/appdata.txt" timeout 120 "$FREECADCMD" "$HERE/prepare_home.py" \
  >"$OUT/gui_prepare_stdout.txt" 2>&1
APPDATA="$(head -n 1 "$FCHOME/appdata.txt" 2>/dev/null)"
if [ -z "$APPDATA" ] || [ ! -d "$APPDATA/Mod" ]; then
  echo "FAIL: could not prepare a FreeCAD user folder (see $OUT/gui_prepare_stdout.txt)"; exit 1
fi
ln -s "$ROOT" "$APPDATA/Mod/MesoPack"
echo "FreeCAD user folder: $APPDATA (MesoPack linked into its Mod folder)"

echo "== GUI session (FreeCAD under Xvfb)"
export QTWEBENGINE_CHROMIUM_FLAGS="${QTWEBENGINE_CHROMIUM_FLAGS:---no-sandbox}"
export PYTHONDONTWRITEBYTECODE=1
t0=$(date +%s)
HOME="$FCHOME" MESOPACK_OUT="$OUT" MESOPACK_TESTS="$HERE" \
  timeout "${MESOPACK_GUI_TIMEOUT:-600}" xvfb-run -a -s "-screen 0 1600x1100x24" \
  "$FREECAD" "$HERE/gui_tests.py" >"$OUT/gui_freecad_stdout.txt" 2>&1
rc=$?
echo "FreeCAD exited with $rc after $(( $(date +%s) - t0 )) s"
if [ -f "$OUT/gui_tests.log" ]; then grep -E "^test_|passed|failed" "$OUT/gui_tests.log"; fi
if [ ! -f "$OUT/gui_results.json" ]; then
  echo "FAIL: no results (FreeCAD crashed or timed out); see $OUT/gui_freecad_stdout.txt"; status=1
elif [ $rc -ne 0 ]; then
  echo "FAIL: some GUI tests failed; details in $OUT/gui_tests.log"; status=1
fi
if grep -q "Traceback" "$OUT/gui_freecad_stdout.txt" 2>/dev/null; then
  echo "FAIL: a traceback was printed by FreeCAD (see $OUT/gui_freecad_stdout.txt)"; status=1
fi

if [ -f "$OUT/gui_macro.py" ] && [ -z "${MESOPACK_GUI_ONLY:-}" ]; then
  echo "== replaying the recorded macro in freecadcmd"
  HOME="$FCHOME" MESOPACK_OUT="$OUT" MESOPACK_ROOT="$ROOT" \
    timeout 600 "$FREECADCMD" "$HERE/replay_macro.py" >"$OUT/gui_replay_stdout.txt" 2>&1
  if [ -f "$OUT/gui_replay_ok" ]; then echo "macro replay: ok"; else
    echo "FAIL: the recorded macro did not replay headless; see $OUT/gui_replay_stdout.txt"; tail -5 "$OUT/gui_replay_stdout.txt"; status=1; fi
fi

echo "screenshots: $OUT/screenshots/"
[ $status -eq 0 ] && echo "GUI tests: all passed" || echo "GUI tests: FAILED"
exit $status
