"""STEP export from the GUI with progress and Cancel: OCCT's STEP writer runs in a child ``freecadcmd``.

``api.export(obj, "x.step")`` is one blocking OCCT call (Example 5.1: 12.7 s with the GUI frozen, quiet machine).
Here the GUI writes the FEM compound as BREP (a fraction of a second: OCCT's own text format), a child ``freecadcmd``
reads it and writes the STEP file next to the target (``<path>.part``, which the GUI renames), and the GUI polls
it with a progress dialog (elapsed time against an estimate from the face count) and Cancel (the child's process
group is killed, nothing is left). On success the ``api.export(obj, path)`` line is recorded (with
``api.export`` shadowed meanwhile), so a macro replays it headless; on cancel or failure nothing is recorded and
the target is untouched.
"""

import os
import shutil
import signal
import subprocess
import tempfile
import time

import FreeCAD

__all__ = ["step_with_progress", "freecadcmd", "SECONDS_PER_FACE"]

#: the STEP writer's time per face, for the progress bar: Example 5.1 (19,158 faces) took 12.3 s in the child on a
#: quiet machine (bench/bench_gui.py), 22 s on 2 loaded cores
SECONDS_PER_FACE = 0.8e-3

# the paths are written into the script: freecadcmd opens every further argument as a document to import (the
# finished STEP file included, which took minutes to read back)
_CHILD = r'''
import os, sys, traceback
src, part, done = {paths!r}
try:
    import Part
    s = Part.Shape()
    s.read(src)
    s.exportStep(part)
    open(done, "w").write("ok\n")
except Exception:
    open(done + ".err", "w").write(traceback.format_exc())
# out at once: freecadcmd's own shutdown would free the shapes and write user.cfg over the GUI's parameters
sys.stdout.flush()
sys.stderr.flush()
os._exit(0)
'''


def freecadcmd():
    """The ``freecadcmd`` of this FreeCAD (next to its binary), else the first on PATH."""
    home = FreeCAD.getHomePath()
    # (Debian's FreeCAD 1.1 has its binaries in <home>/bin as freecad-python3 and freecadcmd-python3)
    for name in ("freecadcmd", "FreeCADCmd", "freecadcmd-python3", "freecadcmd-daily", "FreeCADCmd.exe",
                 "freecadcmd.exe"):
        p = os.path.join(home, "bin", name)
        if os.path.isfile(p) and os.access(p, os.X_OK):
            return p
    for name in ("freecadcmd", "FreeCADCmd"):
        p = shutil.which(name)
        if p:
            return p
    return None


def step_with_progress(obj, path):
    """Export the FEM compound of the Mesostructure ``obj`` to ``path`` (.step/.stp) with progress and Cancel.

    Returns True when written (and recorded), False on cancel or failure (one line in the Report view; the
    target is as it was), None when there is no ``freecadcmd`` to run the writer in (nothing done: the caller
    exports in process, as for the other formats)."""
    from freecad.mesopack import api

    from . import commands, runner
    from .qt import QtWidgets
    tr = commands.tr
    exe = freecadcmd()
    if exe is None:  # no child to run it in: the caller's blocking call
        FreeCAD.Console.PrintWarning("MesoPack: no freecadcmd found: the STEP export blocks the window\n")
        return None
    t_start = time.monotonic()
    shape = api.shapes(obj)["fem"]
    n_faces = len(shape.Faces)
    estimate = max(1.0, SECONDS_PER_FACE * n_faces)
    head = tr("Exporting {label} to STEP ({faces} faces)").format(label=obj.Label, faces=f"{n_faces:,}")
    dlg, state, progress, cancel = commands._progress_dialog(head, tr("MesoPack: Export"), step_with_progress,
                                                             prefix=head + "\n")
    dlg.setObjectName("MesoPackExportProgress")
    dlg.show()
    QtWidgets.QApplication.processEvents()
    tmp = tempfile.mkdtemp(prefix="mesopack-step-")
    target = os.path.abspath(path)
    os.makedirs(os.path.dirname(target), exist_ok=True)
    part = target + ".part"
    done = os.path.join(tmp, "done")
    proc = None
    try:
        progress(0.01, tr("writing the solids (BREP) for the STEP writer"))
        src = os.path.join(tmp, "fem.brep")
        shape.exportBrep(src)
        script = os.path.join(tmp, "step.py")
        with open(script, "w") as f:
            f.write(_CHILD.format(paths=(src, part, done)))
        with open(os.path.join(tmp, "freecadcmd.log"), "w") as log:
            proc = subprocess.Popen([exe, script], stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                    start_new_session=hasattr(os, "killpg"), cwd=tmp)
        t0 = time.monotonic()
        while proc.poll() is None:
            el = time.monotonic() - t0
            progress(0.02 + 0.96 * min(0.99, el / (estimate + 3.0)),
                     tr("STEP writer: {elapsed} s of about {estimate} s").format(elapsed=f"{el:.0f}",
                                                                                  estimate=f"{estimate + 3.0:.0f}"))
            if cancel():
                _kill(proc)
                FreeCAD.Console.PrintMessage("MesoPack: " + tr("STEP export cancelled; nothing was written.") + "\n")
                return False
            time.sleep(0.05)
        if not os.path.exists(done) or not os.path.isfile(part):
            err = ""
            for p in (done + ".err", os.path.join(tmp, "freecadcmd.log")):
                if os.path.exists(p):
                    with open(p) as f:
                        lines = [ln for ln in f.read().splitlines() if ln.strip()]
                    if lines:
                        err = lines[-1]
                        break
            commands._message(tr("MesoPack"), tr("Export failed: {reason}").format(
                reason=err or tr("freecadcmd exited with {code}").format(code=proc.returncode)))
            return False
        os.replace(part, target)  # here, not in the child: a Cancel up to this point leaves the target as it was
    except BaseException as e:
        if proc is not None and proc.poll() is None:
            _kill(proc)
        commands._message(tr("MesoPack"), tr("Export failed: {reason}").format(reason=commands._one_line(e)))
        if isinstance(e, (KeyboardInterrupt, SystemExit)):
            raise
        return False
    finally:
        dlg.close()
        dlg.deleteLater()
        if os.path.exists(part):
            try:
                os.remove(part)
            except OSError:
                pass
        shutil.rmtree(tmp, ignore_errors=True)
    commands._late_cancel(state, tr("Cancel came too late: the STEP file was written."))
    commands._record_done(api, "export", f"api.export({runner.obj_ref(obj)}, {path!r})", path)
    FreeCAD.Console.PrintMessage("MesoPack: " + tr("{label}: STEP written in {seconds} s: {path}").format(
        label=obj.Label, seconds=f"{time.monotonic() - t_start:.1f}", path=path) + "\n")
    return True


step_with_progress.hook = None  # tests: called from the progress callback with (done, message, state)


def _kill(proc):
    """End the child and its process group (POSIX; on Windows, where there are no process groups, the child)."""
    killpg = getattr(os, "killpg", None)
    for sig in (signal.SIGTERM, getattr(signal, "SIGKILL", signal.SIGTERM)):
        try:
            if killpg is not None:
                killpg(proc.pid, sig)
            else:
                proc.kill()
        except OSError:  # gone already
            pass
        try:
            proc.wait(5)
            return
        except subprocess.TimeoutExpired:
            continue
    proc.wait()
