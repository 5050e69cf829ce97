"""Running a Mesostructure from the GUI: progress and Cancel, and a macro that replays headless.

``run_recorded(obj, progress, cancel, mix=None)`` applies ``mix`` (``obj.Proxy.set_mix``) and runs
``obj.Proxy.run(obj, progress, cancel)`` directly, so the GUI gets progress and can cancel. Only when the run
succeeds are the equivalent lines sent through ``Gui.doCommand``::

    obj = FreeCAD.getDocument('Doc').getObject('Mesostructure')
    obj.Proxy.set_mix(obj, {...})
    obj.Proxy.run(obj)

so the Python console and a recorded macro hold exactly what changed the document, and replaying them in
``freecadcmd`` gives the same packing (same mix, same seed). While these recorded lines run in the GUI, the
proxy's ``set_mix``/``run`` are shadowed on the instance by no-ops (the work is already done); the shadowing
is removed right after. A cancelled or failed run records nothing and leaves the document as it was
(``run`` itself undoes its changes; a mix set here is put back).
"""

import FreeCAD
import FreeCADGui as Gui

__all__ = ["run_recorded", "record", "record_done", "one_line", "obj_ref"]


def one_line(e):
    s = str(e).strip().splitlines()
    return s[0] if s else type(e).__name__


def obj_ref(obj):
    return f"FreeCAD.getDocument({obj.Document.Name!r}).getObject({obj.Name!r})"


def record(line):
    """Run ``line`` through Gui.doCommand (recorded in the macro and echoed in the Python console)."""
    Gui.doCommand(line)


def record_done(obj, line, methods):
    """Record ``line`` through Gui.doCommand while ``obj.Proxy.<method>`` for each of ``methods`` is a no-op."""
    proxy = obj.Proxy
    for m in methods:
        setattr(proxy, m, _noop)
    try:
        Gui.doCommand(line)
    finally:
        for m in methods:
            try:
                delattr(proxy, m)
            except AttributeError:
                pass


def _noop(*_args, **_kwargs):
    return None


def run_recorded(obj, progress=None, cancel=None, mix=None, mix_source=None):
    """Set ``mix`` (a mix dict, optional) and run ``obj`` with the callbacks; record it when it succeeded.

    Raises what ``run`` raised (``PackCancelled`` on cancel) after restoring the previous mix."""
    proxy = obj.Proxy
    old_mix = None
    was_touched = "Touched" in obj.State
    if mix is not None:
        old_mix = proxy.get_mix(obj)
        if old_mix == mix:
            old_mix = mix = None
        else:
            proxy.set_mix(obj, mix)
    try:
        proxy.run(obj, progress=progress, cancel=cancel)
    except BaseException:
        if old_mix is not None:
            try:
                proxy.set_mix(obj, old_mix)
                if not was_touched:
                    obj.purgeTouched()
            except Exception as e:  # noqa: BLE001
                FreeCAD.Console.PrintError(f"MesoPack: could not put the previous mix back: {one_line(e)}\n")
        raise
    record("import FreeCAD")
    record(f"obj = {obj_ref(obj)}")
    if mix is not None:
        if mix_source is None:
            mix_source = repr(mix)
        record_done(obj, f"obj.Proxy.set_mix(obj, {mix_source})", ["set_mix"])
    record_done(obj, "obj.Proxy.run(obj)", ["run", "set_mix"])
