# fc1lib.sh -- sourced by fc1root.sh and fc1run.sh: a private mount namespace, and every mount undone on exit.

# fc1_private_ns SCRIPT ARGS...: re-execute SCRIPT ARGS in a private mount namespace (unshare -m) when the
# system allows it, so that no mount leaks to the host; FC1_IN_NS marks the second run. Returns when it cannot.
fc1_private_ns() {
    if [ -z "${FC1_IN_NS:-}" ] && command -v unshare >/dev/null 2>&1 \
       && unshare -m --propagation private true 2>/dev/null; then
        export FC1_IN_NS=1
        exec unshare -m --propagation private bash "$@"
    fi
}

# Mounts made by the caller go into MOUNTED; umount_all undoes them in reverse order (also on exit and signals).
MOUNTED=()
umount_all() {
    local i
    for ((i=${#MOUNTED[@]}-1; i>=0; i--)); do
        umount "${MOUNTED[i]}" 2>/dev/null || umount -l "${MOUNTED[i]}" 2>/dev/null || true
    done
    MOUNTED=()
}
trap umount_all EXIT
trap 'exit 130' INT TERM
