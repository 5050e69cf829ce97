#!/usr/bin/env bash
# fc1root.sh [DIR] -- create (idempotently) a Debian root with FreeCAD 1.x: Debian 13 "trixie" (FreeCAD 1.0,
#   the default) or, with FC1_SUITE=forky, Debian testing "forky" (FreeCAD 1.1).
#
#   DIR defaults to /var/cache/mesopack/$FC1_SUITE.  Needs root.
#   When DIR already runs FreeCAD 1.x (freecadcmd prints 1.x) nothing is done.
#   Steps: apt-get install debootstrap (if missing); debootstrap --variant=minbase
#   SUITE DIR <this host's Debian mirror> (with the "sid" script when the host's debootstrap has none for
#   SUITE, as Debian 12's has none for forky); apt-get install the FreeCAD stack inside.
#   /proc, /dev, /dev/pts, /sys are mounted only while commands run inside the root,
#   in a private mount namespace (unshare -m) when possible, and unmounted by a trap.
#
#   calculix-ccx is no longer in trixie: bookworm's calculix-ccx + libspooles2.2 .debs (same
#   mirror) are then unpacked to /opt/calculix-ccx-bookworm, run by /usr/local/bin/ccx.
#   Environment: MIRROR=URL overrides the mirror; FC1_NO_GUI=1 skips the `freecad` GUI
#   package (freecad-python3 alone provides freecadcmd); FC1_FORCE=1 rebuilds DIR.
#   Run commands in the root with tools/fc1run.sh DIR CMD...
set -euo pipefail

SUITE=${FC1_SUITE:-trixie}
DIR=${1:-/var/cache/mesopack/$SUITE}
DIR=$(realpath -m "$DIR")
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)

BASE_PKGS=(freecad-python3 python3-numpy python3-scipy python3-pytest gmsh xvfb xauth)
CCX_PKG=calculix-ccx
# calculix-ccx is not in trixie; then it comes from this suite (see "CalculiX" below)
CCX_FALLBACK_SUITE=bookworm
GUI_PKGS=(freecad)
# what a user's `apt install freecad` brings with its recommends (this root is made without them): the SVG icon
# engine and image plug-in of Qt 6 (FreeCAD 1.1 draws no SVG icon without them) and VTK (FEM 1.1's CalculiX solver
# object and its results need it); a suite without one skips it
GUI_RECOMMENDED=(qt6-svg-plugins python3-vtk9)

log() { printf '[fc1root %s] %s\n' "$(date +%H:%M:%S)" "$*" >&2; }
die() { log "ERROR: $*"; exit 1; }

[ "$(id -u)" = 0 ] || die "must run as root"
case "$DIR" in /|/usr|/usr/*|/etc|/etc/*|/work|/work/main|/work/main/*|/tmp|/root|/home) die "refusing DIR=$DIR";; esac

# --- re-exec in a private mount namespace so no mount can leak to the host --------
# shellcheck source=tools/fc1lib.sh
. "$HERE/fc1lib.sh"
fc1_private_ns "$0" "$@"

# --- helpers -------------------------------------------------------------------------
mount_api() {   # bind the kernel file systems into DIR
    local m
    for m in proc sys dev dev/pts; do
        mkdir -p "$DIR/$m"
        mountpoint -q "$DIR/$m" && continue
        mount --bind "/$m" "$DIR/$m"
        MOUNTED+=("$DIR/$m")
    done
}

mounts_under() {   # list mount points at or below DIR (from /proc/self/mounts)
    awk -v d="$DIR" '$2==d || index($2, d"/")==1 {print $2}' /proc/self/mounts
}

in_root() {   # run a command inside DIR with a clean environment
    chroot "$DIR" /usr/bin/env -i HOME=/root LC_ALL=C.UTF-8 LANG=C.UTF-8 \
        DEBIAN_FRONTEND=noninteractive \
        PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin "$@"
}

works() {   # true when DIR has a usable FreeCAD 1.x
    [ -x "$DIR/usr/bin/freecadcmd" ] || [ -e "$DIR/usr/bin/freecadcmd" ] || return 1
    [ ! -e "$DIR/debootstrap" ] || return 1
    local out
    out=$(in_root freecadcmd -c "import FreeCAD; print('FCVER', '.'.join(FreeCAD.Version()[:3]))" 2>/dev/null) || return 1
    grep -q '^FCVER 1\.' <<<"$out" || return 1
    in_root sh -c 'command -v ccx && command -v gmsh' >/dev/null 2>&1 || return 1
    if [ -z "${FC1_NO_GUI:-}" ]; then   # a root made before a recommended GUI package was added: install it
        local p pol
        for p in "${GUI_RECOMMENDED[@]}"; do
            pol=$(in_root apt-cache policy "$p" 2>/dev/null || true)
            if grep -q 'Candidate: [0-9]' <<<"$pol" && grep -q 'Installed: (none)' <<<"$pol"; then return 1; fi
        done
    fi
    return 0
}

host_mirror() {   # the Debian mirror used by this machine's apt sources
    local f u
    for f in /etc/apt/sources.list /etc/apt/sources.list.d/*.list /etc/apt/sources.list.d/*.sources; do
        [ -f "$f" ] || continue
        case "$f" in
            *.sources) u=$(awk 'tolower($1)=="uris:" {for(i=2;i<=NF;i++) print $i}' "$f") ;;
            *) u=$(awk '$1=="deb" {for(i=2;i<=NF;i++) if ($i ~ /^[a-z+]+:\/\//) {print $i; break}}' "$f") ;;
        esac
        for m in $u; do
            m=${m%/}
            case "$m" in *-security|*debian-security*) continue;; */debian) echo "$m"; return;; esac
        done
    done
    echo http://deb.debian.org/debian
}

now() { date +%s; }
T0=$(now)
declare -A TIMES=()
report_times() {
    local k
    for k in debootstrap apt-update install-base install-ccx install-gui total; do
        [ -n "${TIMES[$k]:-}" ] && printf '  %-13s %4ss\n' "$k" "${TIMES[$k]}" >&2
    done
    return 0
}

# --- already there? --------------------------------------------------------------------
if [ -z "${FC1_FORCE:-}" ] && [ -d "$DIR" ]; then
    mount_api
    if works; then
        v=$(in_root freecadcmd -c "import FreeCAD; print('.'.join(FreeCAD.Version()[:3]))" 2>/dev/null | tail -1)
        umount_all
        log "OK: $DIR already has FreeCAD $v (set FC1_FORCE=1 to rebuild)"
        exit 0
    fi
    umount_all
fi

# --- debootstrap -------------------------------------------------------------------------
if ! command -v debootstrap >/dev/null 2>&1; then
    log "installing debootstrap on the host"
    apt-get install -y debootstrap || { apt-get update && apt-get install -y debootstrap; }
fi

MIRROR=${MIRROR:-$(host_mirror)}
if [ -n "${FC1_FORCE:-}" ] || [ -e "$DIR/debootstrap" ] || [ ! -x "$DIR/usr/bin/apt-get" ]; then
    if [ -e "$DIR" ]; then
        [ -z "$(mounts_under)" ] || die "mounts below $DIR, refusing to delete it: $(mounts_under | tr '\n' ' ')"
        log "removing incomplete/old root $DIR"
        rm -rf --one-file-system "$DIR"
    fi
    mkdir -p "$(dirname "$DIR")"
    log "debootstrap --variant=minbase $SUITE $DIR $MIRROR"
    t=$(now)
    SCRIPT=()
    [ -e "/usr/share/debootstrap/scripts/$SUITE" ] || SCRIPT=(/usr/share/debootstrap/scripts/sid)
    debootstrap --variant=minbase "$SUITE" "$DIR" "$MIRROR" "${SCRIPT[@]}"
    TIMES[debootstrap]=$(( $(now) - t ))
    log "debootstrap took ${TIMES[debootstrap]}s"
fi

# --- packages inside -----------------------------------------------------------------------
printf 'deb %s %s main\n' "$MIRROR" "$SUITE" > "$DIR/etc/apt/sources.list"
cp -L /etc/resolv.conf "$DIR/etc/resolv.conf" 2>/dev/null || true
printf '#!/bin/sh\nexit 101\n' > "$DIR/usr/sbin/policy-rc.d"; chmod 755 "$DIR/usr/sbin/policy-rc.d"
mount_api

t=$(now)
# a testing suite's Release file on a mirror snapshot can be past its Valid-Until date
in_root apt-get -o Acquire::Check-Valid-Until=false update
TIMES[apt-update]=$(( $(now) - t ))

t=$(now)
log "installing: ${BASE_PKGS[*]}"
in_root apt-get install -y --no-install-recommends "${BASE_PKGS[@]}"
TIMES[install-base]=$(( $(now) - t ))
log "base install took ${TIMES[install-base]}s"

GUI=no
if [ -z "${FC1_NO_GUI:-}" ]; then
    t=$(now)
    log "installing GUI package: ${GUI_PKGS[*]}"
    EXTRA=()
    for p in "${GUI_RECOMMENDED[@]}"; do
        POLICY=$(in_root apt-cache policy "$p" 2>/dev/null || true)
        if grep -q 'Candidate: [0-9]' <<<"$POLICY"; then EXTRA+=("$p"); fi
    done
    if in_root apt-get install -y --no-install-recommends "${GUI_PKGS[@]}" "${EXTRA[@]}"; then
        GUI=yes
    else
        log "WARNING: GUI package '${GUI_PKGS[*]}' failed; keeping freecad-python3 only"
    fi
    TIMES[install-gui]=$(( $(now) - t ))
fi

# --- CalculiX ------------------------------------------------------------------------------
# trixie has no calculix-ccx (spooles left Debian 13).  Installing bookworm's package with
# apt is not possible: its libspooles2.2 needs bookworm's libopenmpi3, which conflicts with
# trixie's libopenmpi40 that freecad-python3 needs (apt then REMOVES freecad-python3).
# So bookworm's calculix-ccx and libspooles2.2 .debs are fetched with a separate apt state
# (the root's own apt config is untouched), unpacked to /opt/calculix-ccx-<suite>, and
# /usr/local/bin/ccx wraps the binary; the other libraries (libmpi.so.40 included) are
# trixie's.
rm -f "$DIR/etc/apt/sources.list.d/$CCX_FALLBACK_SUITE-ccx.list" "$DIR/etc/apt/preferences.d/$CCX_FALLBACK_SUITE-ccx"
t=$(now)
CCX_FROM=$SUITE
# (the policy read into a variable first: under pipefail, `grep -q` closing the pipe early made apt-cache's
# SIGPIPE fail the test, and forky's own calculix-ccx 2.23 was passed over)
POLICY=$(in_root apt-cache policy "$CCX_PKG" 2>/dev/null || true)
if grep -q 'Candidate: [0-9]' <<<"$POLICY"; then
    rm -f "$DIR/usr/local/bin/ccx"; rm -rf "$DIR/opt/calculix-ccx-$CCX_FALLBACK_SUITE"
    in_root apt-get install -y --no-install-recommends "$CCX_PKG"
elif CCX_FROM=$CCX_FALLBACK_SUITE; OPT=/opt/calculix-ccx-$CCX_FROM
     [ ! -x "$DIR$OPT/usr/bin/ccx" ] || [ ! -x "$DIR/usr/local/bin/ccx" ]; then
    log "$CCX_PKG has no candidate in $SUITE; unpacking $CCX_FROM's $CCX_PKG + libspooles2.2 to $OPT"
    in_root apt-get install -y --no-install-recommends libarpack2t64 libblas3 liblapack3 libgfortran5 libgomp1 libopenmpi40
    A=/var/lib/apt/ccx-$CCX_FROM
    mkdir -p "$DIR$A/lists/partial" "$DIR$A/debs"
    printf 'deb %s %s main\n' "$MIRROR" "$CCX_FROM" > "$DIR$A/sources.list"
    APTO=(-o "Dir::Etc::SourceList=$A/sources.list" -o Dir::Etc::SourceParts=/nonexistent
          -o "Dir::State::Lists=$A/lists" -o "Dir::Cache::pkgcache=" -o "Dir::Cache::srcpkgcache=")
    in_root apt-get "${APTO[@]}" update
    in_root sh -c "cd $A/debs && rm -f ./*.deb && apt-get $(printf '%q ' "${APTO[@]}") download $CCX_PKG libspooles2.2"
    rm -rf "$DIR$OPT"; mkdir -p "$DIR$OPT"
    for deb in "$DIR$A"/debs/*.deb; do in_root dpkg-deb -x "${deb#"$DIR"}" "$OPT"; done
    rm -rf "$DIR$A"
    cat > "$DIR/usr/local/bin/ccx" <<CCX
#!/bin/sh
# CalculiX ccx from Debian $CCX_FROM (not packaged in $SUITE); made by MesoPack tools/fc1root.sh
LD_LIBRARY_PATH=$OPT/usr/lib/x86_64-linux-gnu\${LD_LIBRARY_PATH:+:\$LD_LIBRARY_PATH}
export LD_LIBRARY_PATH
exec $OPT/usr/bin/ccx "\$@"
CCX
    chmod 755 "$DIR/usr/local/bin/ccx"
fi
TIMES[install-ccx]=$(( $(now) - t ))
log "ccx ($CCX_PKG from $CCX_FROM) took ${TIMES[install-ccx]}s"
{ in_root ccx -v </dev/null || true; } | grep -i 'version' || die "ccx does not run in $DIR"
in_root apt-get clean

works || die "FreeCAD 1.x does not run in $DIR"
v=$(in_root freecadcmd -c "import FreeCAD; print('.'.join(FreeCAD.Version()[:3]))" 2>/dev/null | tail -1)
umount_all
TIMES[total]=$(( $(now) - T0 ))
log "OK: FreeCAD $v in $DIR (GUI package: $GUI; $CCX_PKG from $CCX_FROM); size $(du -sh --one-file-system "$DIR" | cut -f1)"
report_times
log "run commands with: $HERE/fc1run.sh $DIR CMD..."
