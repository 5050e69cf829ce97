#!/usr/bin/env bash
# test_roots.sh -- MesoPack's tests on FreeCAD 1.0 (Debian trixie root) and 1.1 (Debian forky root), as `make test`
# runs them: both roots made (once; reused after), then the core and app tests of the two versions side by side
# (one process each: the machine's two cores), then the GUI tests one version after the other (alone: they time
# the GUI's event loop). Each part's output is printed whole once it ends.
#
#   Environment: FC1ROOT, FC11ROOT (the roots), SKIP_FC1 / SKIP_FC11 (skip a version), OUT (artefacts; out/fc1 and
#   out/fc11 below it), ROOTS_SERIAL=1 (the core and app tests one version after the other).
set -uo pipefail
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
REPO=$(cd "$HERE/.." && pwd)
cd "$REPO"
FC1ROOT=${FC1ROOT:-/var/cache/mesopack/trixie}
FC11ROOT=${FC11ROOT:-/var/cache/mesopack/forky}
OUT=${OUT:-out}
case "$OUT" in /*) ;; *) OUT="$REPO/$OUT";; esac
LOGS=$(mktemp -d /tmp/mesopack-roots.XXXXXX)
trap 'rm -rf "$LOGS"' EXIT

VERSIONS=()
[ -n "${SKIP_FC1:-}" ] && echo "FreeCAD 1.0 tests skipped (SKIP_FC1)" || VERSIONS+=("trixie $FC1ROOT fc1")
[ -n "${SKIP_FC11:-}" ] && echo "FreeCAD 1.1 tests skipped (SKIP_FC11)" || VERSIONS+=("forky $FC11ROOT fc11")
[ ${#VERSIONS[@]} -gt 0 ] || exit 0

status=0
for v in "${VERSIONS[@]}"; do
    read -r suite root _ <<<"$v"
    t0=$(date +%s)
    FC1_SUITE=$suite bash "$HERE/fc1root.sh" "$root" || { echo "FAIL: could not make the $suite root $root"; exit 1; }
    echo "-- $suite root ready: $(( $(date +%s) - t0 )) s"
done

t0=$(date +%s)
pids=()
for v in "${VERSIONS[@]}"; do
    read -r suite root tag <<<"$v"
    if [ -n "${ROOTS_SERIAL:-}" ]; then
        MESOPACK_OUT="$OUT/$tag" bash "$HERE/test_in_root.sh" "$suite" "$root" core,app || status=1
    else
        MESOPACK_OUT="$OUT/$tag" bash "$HERE/test_in_root.sh" "$suite" "$root" core,app >"$LOGS/$tag.log" 2>&1 &
        pids+=("$!:$tag")
    fi
done
for p in "${pids[@]}"; do
    pid=${p%%:*}; tag=${p#*:}
    wait "$pid" || status=1
    echo "==================== $tag: core and app tests ===================="
    cat "$LOGS/$tag.log"
done
echo "-- core and app tests in the roots: $(( $(date +%s) - t0 )) s"

for v in "${VERSIONS[@]}"; do
    read -r suite root tag <<<"$v"
    MESOPACK_OUT="$OUT/$tag" bash "$HERE/test_in_root.sh" "$suite" "$root" gui || status=1
done
[ $status -eq 0 ] && echo "tests in the roots: all passed" || echo "tests in the roots: FAILED"
exit $status
