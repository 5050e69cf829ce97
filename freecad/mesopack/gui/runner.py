"""Running a Mesostructure from the GUI: progress and Cancel, and a macro that replays headless.

``run_recorded(obj, progress, cancel, mix=None)`` runs ``obj.Proxy.run(obj, progress, cancel, mix=mix)`` directly
(the new mix and its packing in one transaction), so the GUI gets progress and can cancel. Only when the run
succeeds are the equivalent lines sent through ``Gui.doCommand``::

    obj = FreeCAD.getDocument('Doc').getObject('Mesostructure')
    obj.Proxy.set_mix(obj, {...})
    obj.Proxy.run(obj)

so the Python console and a recorded macro hold exactly what changed the document, and replaying them in
``freecadcmd`` gives the same packing (same mix, same seed). While these recorded lines run in the GUI, the
proxy's ``set_mix``/``run`` are shadowed on the instance by no-ops (the work is already done); the shadowing
is removed right after. A cancelled or failed run records nothing and leaves the document as it was
(``run`` itself undoes its changes, the mix included).

``on_recompute`` is what a Mesostructure's ``execute`` calls in the GUI (registered with the object layer by
``view_providers.register``): an invalid mix is reported in one line (no traceback, nothing rebuilt); a changed
mix is not packed inside the recompute: a small one (at most ``AutoRepackMaxInclusions`` estimated inclusions,
preference, default 300) is re-packed right after it through ``commands.run_with_progress`` (progress, Cancel,
one undo step), a larger one waits for the Re-pack command (its ``Status`` says so, it stays touched).
"""

import FreeCAD
import FreeCADGui as Gui

from ..core.errors import one_line

__all__ = ["run_recorded", "record", "record_done", "one_line", "is_cancel", "obj_ref", "on_recompute",
           "auto_repack_limit", "BUSY"]


def is_cancel(e):
    """True for a cancelled packing, build or mesh (by class, not by name)."""
    from ..core import PackCancelled
    if isinstance(e, PackCancelled):
        return True
    import sys
    gmsh = sys.modules.get("freecad.mesopack.fem.gmsh")  # loaded whenever a mesh can have been cancelled
    return gmsh is not None and isinstance(e, gmsh.MeshCancelled)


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
    """Run ``obj`` with the callbacks, packing ``mix`` (a mix dict, optional) when given; record it when it
    succeeded. The new mix and its packing are written in one transaction (``run(obj, mix=...)``), so one Undo
    brings back the previous mix and its packing.

    Raises what ``run`` raised (``PackCancelled`` on cancel); the document is then as it was."""
    proxy = obj.Proxy
    key = _key(obj)
    if mix is not None and mix == proxy.get_mix(obj) and not proxy.check_mix(obj)[1]:
        mix = None
    BUSY.add(key)
    views = FrozenViews()
    try:
        if mix is not None:
            proxy.run(obj, progress=views.wrap(progress), cancel=cancel, mix=mix)
        else:
            proxy.run(obj, progress=views.wrap(progress), cancel=cancel)
    finally:
        BUSY.discard(key)
        views.thaw()
    record("import FreeCAD")
    record(f"obj = {obj_ref(obj)}")
    if mix is not None:
        if mix_source is None:
            mix_source = repr(mix)
        record_done(obj, f"obj.Proxy.set_mix(obj, {mix_source})", ["set_mix"])
    record_done(obj, "obj.Proxy.run(obj)", ["run", "set_mix"])


class FrozenViews:
    """The 3D views are not repainted while a run writes its results into the document.

    The progress callbacks process events between the outputs (so the event loop keeps running); without this,
    each of them would repaint the whole scene (on Example 5.1, 1.8 M triangles: 1-2 s a frame), once per output.
    ``wrap(progress)`` freezes the views at the first "writing the document objects" message; ``thaw()`` (always
    called, also on error or cancel) lets them repaint once."""

    WRITING = "writing the document objects"

    def __init__(self):
        self.frozen = []
        self._keep = ()

    def wrap(self, progress):
        if progress is None:
            return None

        def wrapped(done, message=""):
            if not self.frozen and str(message).startswith(self.WRITING):
                self.freeze()
            progress(done, message)
        return wrapped

    def freeze(self):
        # only the MDI area and its sub-windows get Python wrappers (a findChildren over every widget would make
        # shiboken wrappers for all of them, and dropping those marks live wrappers of the task panel as deleted)
        from .qt import QtWidgets
        try:
            # (the wrappers of the parents are kept too: dropping one marks the wrappers found through it deleted)
            area = Gui.getMainWindow().findChild(QtWidgets.QMdiArea)
            subs = list(area.subWindowList()) if area is not None else []
            self._keep = (area, subs)
            for sub in subs:
                w = sub.widget()
                if w is not None and w.metaObject().className() == "Gui::View3DInventor" and w.updatesEnabled():
                    w.setUpdatesEnabled(False)
                    self.frozen.append(w)
        except Exception as e:  # noqa: BLE001 - never let the view break a run
            FreeCAD.Console.PrintLog(f"MesoPack: views not frozen: {e}\n")

    def thaw(self):
        for w in self.frozen:
            try:
                w.setUpdatesEnabled(True)
                w.update()
            except RuntimeError as e:  # (the view was closed meanwhile)
                FreeCAD.Console.PrintLog(f"MesoPack: view not thawed: {e}\n")
        self.frozen = []
        self._keep = ()


# ------------------------------------------------------------------------------------------------------------
# A recompute in the GUI (property editor, Refresh) of a Mesostructure whose mix changed or is invalid: the object
# layer calls ``on_recompute`` (registered by view_providers.register) instead of packing in the GUI thread.

#: (document name, object name) of the Mesostructures being run now
BUSY = set()
_PENDING = set()

#: a changed mix estimated to hold at most this many inclusions is re-packed right after the recompute, through
#: the same run as the Re-pack command (progress, Cancel, one undo step); a larger one waits for Re-pack.
#: (Measured: the 60 mm Fuller test mix, about 250, re-packs in 2.7 s; Example 5.1, about 2,400, in 117 s.)
AUTO_REPACK_DEFAULT = 300


def auto_repack_limit():
    """The preference ``AutoRepackMaxInclusions`` (default :data:`AUTO_REPACK_DEFAULT`; 0: never), read and
    checked by :func:`.preferences.defaults` like every other MesoPack preference."""
    from .preferences import defaults
    return int(defaults()["auto_repack"])


def _key(obj):
    return (obj.Document.Name, obj.Name)


def _object(key):
    try:
        doc = FreeCAD.getDocument(key[0])
    except Exception:  # noqa: BLE001 - closed
        return None
    return doc.getObject(key[1]) if doc is not None else None


def _dialog_open():
    d = Gui.Control.activeDialog()
    return bool(d) and d is not False


def _keep_touched(key):
    """Touch the object once the recompute that is running has finished (it stays marked for recompute)."""
    from .qt import QtCore

    def touch():
        obj = _object(key)
        if obj is not None and key not in BUSY:
            try:
                obj.touch()
            except Exception:  # noqa: BLE001
                pass
    QtCore.QTimer.singleShot(0, touch)


#: an invalid value typed into the property editor is reported when it has stood this long (ms): the editor sets
#: the property at each keystroke, and the "0" of "0.25" is not the user's value
EDIT_SETTLE_MS = 1200
_EDITED = {}


def _edited(key, err, msg):
    """A mix property was set to an invalid value: report it if nothing changed it within EDIT_SETTLE_MS."""
    token = object()
    _EDITED[key] = token

    def settled():
        if _EDITED.get(key) is not token:
            return  # a later edit: its own timer decides
        del _EDITED[key]
        obj = _object(key)
        try:
            now = obj.Proxy.check_mix(obj)[1] if obj is not None else None
        except Exception:  # noqa: BLE001
            return
        if now == err:
            FreeCAD.Console.PrintError(f"MesoPack: {msg}\n")

    from .qt import QtCore
    QtCore.QTimer.singleShot(EDIT_SETTLE_MS, settled)
    return "later"


def on_recompute(kind, obj, info):
    """``execute`` of a Mesostructure in the GUI: ``kind`` "invalid" (``info``: the one-line message) or "stale"
    (``info``: the estimated number of inclusions). Returns the Status text ("" would mean: pack here, as
    headless; never returned). ``kind`` "edited" (``info``: (error, message)): a mix property set to an invalid
    value, reported when it has stood EDIT_SETTLE_MS (:func:`_edited`)."""
    key = _key(obj)
    if kind == "edited":
        return _edited(key, *info)
    if kind == "invalid":
        FreeCAD.Console.PrintError(f"MesoPack: {info}\n")
        _keep_touched(key)
        return "invalid"
    n = int(info)
    if key in BUSY:  # (the run itself recomputes once its result is written: then the mix is current)
        return "Re-packing..."
    limit = auto_repack_limit()
    _keep_touched(key)
    what = f"the mix of {obj.Label} changed" if obj.Packing else f"{obj.Label} is not packed yet"
    if n <= limit and not _dialog_open():
        if key not in _PENDING:
            _PENDING.add(key)
            from .qt import QtCore
            QtCore.QTimer.singleShot(0, lambda: _auto_repack(key))
            FreeCAD.Console.PrintMessage(
                f"MesoPack: {what} (about {n:,} inclusions): re-packing it with progress and Cancel (one undo "
                f"step)\n")
        return "Re-pack needed: re-packing..."
    why = "a task dialog is open" if n <= limit else f"about {n:,} inclusions, more than {limit:,}"
    FreeCAD.Console.PrintWarning(
        f"MesoPack: {what} ({why}): the recompute did not pack it; run MesoPack > Re-pack (progress and Cancel) "
        f"or double-click it to edit and run the mix\n")
    return f"Re-pack needed: {what} ({why}); use Re-pack"


def _auto_repack(key):
    """Re-pack a small Mesostructure whose mix changed, as the Re-pack command does (if it still needs it)."""
    _PENDING.discard(key)
    obj = _object(key)
    if obj is None or key in BUSY or _dialog_open():
        return
    proxy = obj.Proxy
    try:
        if proxy.check_mix(obj)[1] or not proxy.is_stale(obj):
            return
    except Exception:  # noqa: BLE001
        return
    from .commands import run_with_progress
    if not run_with_progress(obj, title=translate("Re-packing (the mix changed)...")):
        try:  # cancelled or failed: the document is as it was, the object still needs it
            if _object(key) is not None and proxy.is_stale(obj):
                obj.Status = "Re-pack needed: the last re-pack did not finish; use Re-pack"
                obj.touch()
        except Exception:  # noqa: BLE001
            pass


def translate(text):
    from .qt import translate as _tr
    return _tr(text)
