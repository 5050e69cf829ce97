"""Qt names for FreeCAD 0.20 and 1.x: the ``PySide`` shim of 0.20 has no ``QtWidgets`` (widgets live in
``PySide.QtGui`` there); 1.x has both. FreeCAD 1.1 runs PySide6 (Qt 6): ``QAction`` lives in ``QtGui``, and
enum flags are Python enums that ``int()`` refuses (:func:`flags`)."""

from PySide import QtCore, QtGui

try:
    from PySide import QtWidgets
except ImportError:  # FreeCAD 0.20
    QtWidgets = QtGui

#: QAction: QtWidgets in Qt 5 (PySide2), QtGui in Qt 6 (PySide6)
QAction = getattr(QtGui, "QAction", None) or QtWidgets.QAction


def flags(*values):
    """The values or-ed together, as FreeCAD takes them from Python: an int with PySide2, the flag itself with
    PySide6 (whose enums ``int()`` refuses), e.g. a task panel's ``getStandardButtons``."""
    out = values[0]
    for v in values[1:]:
        out = out | v
    try:
        return int(out)
    except TypeError:
        return out


def translate(text, context="MesoPack"):
    """Translate ``text`` in the "MesoPack" context (FreeCAD's translation machinery)."""
    try:
        import FreeCAD
        return FreeCAD.Qt.translate(context, text)
    except Exception:  # noqa: BLE001
        return QtCore.QCoreApplication.translate(context, text)


def QT_TRANSLATE_NOOP(context, text):  # noqa: N802 - the name lupdate looks for
    return text


try:
    import shiboken2 as _shiboken
except ImportError:  # FreeCAD 1.x with PySide6
    try:
        import shiboken6 as _shiboken
    except ImportError:
        _shiboken = None


def is_alive(widget):
    """False when the C++ side of ``widget`` is gone (or its wrapper is stale)."""
    if widget is None:
        return False
    if _shiboken is not None and not _shiboken.isValid(widget):
        return False
    try:
        widget.objectName()
    except RuntimeError:
        return False
    return True
