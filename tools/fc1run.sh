#!/usr/bin/env bash
# fc1run.sh DIR CMD...  -- run CMD inside the FreeCAD 1.0 root made by tools/fc1root.sh.
#
#   The MesoPack checkout (this script's parent folder, normally /work/main) is
#   bind-mounted at the same path inside the root, and so is /tmp; /proc, /sys, /dev and
#   /dev/pts are bound too.  All mounts live in a private mount namespace (unshare -m)
#   when possible and are unmounted by a trap on exit.  Inside: HOME=/root, a clean
#   environment (DISPLAY, QT_QPA_PLATFORM, TERM, CI, PYTEST_ADDOPTS and MESOPACK_* are
#   passed on), and /root/.local/share/FreeCAD/Mod/MesoPack -> the checkout, because
#   FreeCAD 1.0 loads addon code (freecad.mesopack) only from Mod folders.
#   The working directory is kept when it is inside the checkout or /tmp, else /root.
#   The exit code is CMD's.  Without CMD an interactive bash is started.
#
#   Examples:
#     tools/fc1run.sh /var/cache/mesopack/trixie freecadcmd -c "import FreeCAD; print(FreeCAD.Version())"
#     tools/fc1run.sh /var/cache/mesopack/trixie python3 -m pytest -q tests
set -euo pipefail

[ $# -ge 1 ] || { echo "usage: $0 DIR [CMD...]" >&2; exit 2; }
DIR=$(realpath -m "$1"); shift
[ $# -ge 1 ] || set -- bash -l
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
REPO=${MESOPACK_SRC:-$(cd "$HERE/.." && pwd)}

[ "$(id -u)" = 0 ] || { echo "fc1run: must run as root" >&2; exit 2; }
[ -x "$DIR/usr/bin/env" ] || { echo "fc1run: $DIR is not a root; make it with tools/fc1root.sh $DIR" >&2; exit 2; }

# shellcheck source=tools/fc1lib.sh
. "$HERE/fc1lib.sh"
fc1_private_ns "${BASH_SOURCE[0]}" "$DIR" "$@"

bind() {   # bind host path $1 at $DIR$1
    mkdir -p "$DIR$1"
    mountpoint -q "$DIR$1" && return 0
    mount --bind "$1" "$DIR$1"
    MOUNTED+=("$DIR$1")
}
for m in /proc /sys /dev /dev/pts /tmp "$REPO"; do bind "$m"; done

# MesoPack as a FreeCAD addon in the root's user Mod folder
MODDIR="$DIR/root/.local/share/FreeCAD/Mod"
mkdir -p "$MODDIR"
# in the private namespace the Mod folder is a private tmpfs: runs from different checkouts at the same time
# (a CI rehearsal beside a worktree's tests) do not re-point each other's link
if [ -n "${FC1_IN_NS:-}" ] && mount -t tmpfs -o size=1m mesopack-mod "$MODDIR" 2>/dev/null; then
    MOUNTED+=("$MODDIR")
fi
link_into() {   # link the checkout as MesoPack into the Mod folder $1
    mkdir -p "$1"
    if [ "$(readlink "$1/MesoPack" 2>/dev/null)" != "$REPO" ]; then
        rm -rf "$1/MesoPack"
        ln -s "$REPO" "$1/MesoPack"
    fi
}
link_into "$MODDIR"
# FreeCAD 1.1 keeps its user data in a folder per version (~/.local/share/FreeCAD/v1-1) once it has made one: the
# checkout is linked into each such folder's Mod too (the tests themselves run with a private user folder)
for v in "$DIR"/root/.local/share/FreeCAD/v[0-9]*-[0-9]*; do
    if [ -d "$v" ]; then link_into "$v/Mod"; fi
done

WD=/root
case "$PWD/" in "$REPO"/*|/tmp/*) WD=$PWD;; esac

ENVV=(HOME=/root LANG=C.UTF-8 LC_ALL=C.UTF-8 USER=root LOGNAME=root
      PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin)
for v in DISPLAY QT_QPA_PLATFORM TERM CI PYTEST_ADDOPTS $(compgen -e | grep '^MESOPACK_' || true); do
    [ -n "${!v+x}" ] && ENVV+=("$v=${!v}")
done

set +e
chroot "$DIR" /usr/bin/env -i "${ENVV[@]}" /bin/sh -c 'cd "$1" && shift && exec "$@"' fc1run "$WD" "$@"
rc=$?
set -e
exit $rc
