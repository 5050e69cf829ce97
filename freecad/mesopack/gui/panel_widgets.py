"""Widgets of the task panel (``task_panel.MesostructureTaskPanel``): quantity fields, tables that paste
spreadsheet text, read-only tables, forms that wrap in a narrow dock, the tabs that fit the task view, and the
results view of a run.

``FittingTabs``: the tabs of the mix are as tall as the task view leaves below the status box, so Run, Cancel,
the progress and the messages stay in view while the tables scroll inside their tab.
"""

import math
import weakref

import FreeCAD
import FreeCADGui as Gui

from .model import achieved_grading, parse_table_text
from .plot import GradingPlot, Series
from .qt import QtCore, QtGui, QtWidgets, is_alive, translate

__all__ = ["quantity_box", "qvalue", "set_qvalue", "PasteTable", "readonly_table", "fill_readonly", "form_layout",
           "FittingTabs", "ResultsWidget", "dense_target", "dense_raw"]


def tr(text):
    return translate(text)


def quantity_box(value=0.0, unit="mm", minimum=0.0, maximum=1e6):
    w = Gui.UiLoader().createWidget("Gui::QuantitySpinBox")
    w.setProperty("unit", unit)
    w.setProperty("minimum", minimum)
    w.setProperty("maximum", maximum)
    w.setProperty("rawValue", float(value))
    return w


def qvalue(w):
    """The value of a Gui::QuantitySpinBox in mm (internal length unit)."""
    v = w.property("rawValue")
    try:
        return float(v)
    except (TypeError, ValueError):
        return float(FreeCAD.Units.Quantity(w.text()).Value)


def set_qvalue(w, v):
    w.setProperty("rawValue", float(v))


class PasteTable(QtWidgets.QTableWidget):
    """A table that pastes spreadsheet text (Ctrl+V) into its cells, adding rows as needed."""

    pasted = QtCore.Signal()

    def __init__(self, ncols, headers, editable_cols=None, parent=None):
        super().__init__(0, ncols, parent)
        self.setHorizontalHeaderLabels(headers)
        self.editable_cols = set(range(ncols)) if editable_cols is None else set(editable_cols)
        self.verticalHeader().setDefaultSectionSize(self.fontMetrics().height() + 6)
        self.horizontalHeader().setSectionResizeMode(QtWidgets.QHeaderView.Stretch)
        self.setSelectionBehavior(QtWidgets.QAbstractItemView.SelectItems)

    def keyPressEvent(self, event):  # noqa: N802 - Qt
        if event.matches(QtGui.QKeySequence.Paste):
            self.paste_text(QtWidgets.QApplication.clipboard().text())
            return
        super().keyPressEvent(event)

    def paste_text(self, text):
        ncols = len(self.editable_cols)
        rows = parse_table_text(text, ncols)
        if not rows:
            return 0
        # from the current row on (overwriting, adding rows as needed); from the top when no row is current
        start = self.currentRow() if 0 <= self.currentRow() < self.rowCount() else 0
        cols = sorted(self.editable_cols)
        self.blockSignals(True)
        for k, r in enumerate(rows):
            i = start + k
            if i >= self.rowCount():
                self.insertRow(i)
            for c, text_ in zip(cols, r):
                self.setItem(i, c, QtWidgets.QTableWidgetItem(text_))
        self.blockSignals(False)
        self.pasted.emit()
        return len(rows)

    def set_rows(self, rows, cols=None):
        cols = sorted(self.editable_cols) if cols is None else cols
        self.blockSignals(True)
        self.setRowCount(len(rows))
        for i, r in enumerate(rows):
            for c, text_ in zip(cols, r):
                self.setItem(i, c, QtWidgets.QTableWidgetItem(str(text_)))
        self.blockSignals(False)

    def rows(self):
        cols = sorted(self.editable_cols)
        out = []
        for i in range(self.rowCount()):
            out.append([(self.item(i, c).text() if self.item(i, c) else "") for c in cols])
        return out

    def set_readonly(self, i, c, text):
        it = QtWidgets.QTableWidgetItem(text)
        it.setFlags(it.flags() & ~QtCore.Qt.ItemIsEditable)
        it.setForeground(QtGui.QBrush(QtGui.QColor(90, 90, 90)))
        self.setItem(i, c, it)


def readonly_table(headers):
    t = QtWidgets.QTableWidget(0, len(headers))
    t.setHorizontalHeaderLabels(headers)
    t.setEditTriggers(QtWidgets.QAbstractItemView.NoEditTriggers)
    t.verticalHeader().setVisible(False)
    t.verticalHeader().setDefaultSectionSize(t.fontMetrics().height() + 6)
    t.horizontalHeader().setSectionResizeMode(QtWidgets.QHeaderView.ResizeToContents)
    t.horizontalHeader().setStretchLastSection(True)
    return t


def fill_readonly(t, rows):
    t.setRowCount(len(rows))
    for i, r in enumerate(rows):
        for j, text in enumerate(r):
            it = QtWidgets.QTableWidgetItem(text)
            it.setTextAlignment(QtCore.Qt.AlignRight | QtCore.Qt.AlignVCenter)
            t.setItem(i, j, it)
    h = t.horizontalHeader().height() + sum(t.rowHeight(i) for i in range(len(rows))) + 4
    h += t.horizontalScrollBar().sizeHint().height()  # room for the scroll bar of a table wider than the panel
    t.setMinimumHeight(min(h, 260))
    t.setMaximumHeight(max(min(h, 260), 60))


def form_layout(parent=None):
    """A form that puts a field under its label when the panel is too narrow for both on one line."""
    f = QtWidgets.QFormLayout(parent) if parent is not None else QtWidgets.QFormLayout()
    f.setRowWrapPolicy(QtWidgets.QFormLayout.WrapLongRows)
    f.setFieldGrowthPolicy(QtWidgets.QFormLayout.AllNonFixedFieldsGrow)
    return f


class FittingTabs(QtWidgets.QTabWidget):
    """The tabs of the mix: as tall as the task view leaves below the status box (so Run, Cancel, the progress
    and the messages stay in view while the tables scroll inside their tab), at least ``minimumHeight``."""

    BOTTOM = 14  # below the tabs: the task box's and the task panel's bottom margins

    def __init__(self, panel):
        super().__init__()
        self._panel = weakref.ref(panel)
        self._view = None
        self._last_avail = None

    def _task_view(self):
        """The scroll area of the task view (the first QScrollArea above the tabs), or None."""
        w = self.parentWidget()
        while w is not None:
            if w.inherits("QScrollArea"):
                return w
            w = w.parentWidget()
        return None

    def showEvent(self, event):  # noqa: N802 - Qt
        super().showEvent(event)
        view = self._task_view()
        if view is not None and self._view is None:
            self._view = view
            view.viewport().installEventFilter(self)
            panel = self._panel()
            if panel is not None:
                panel.w_run.installEventFilter(self)  # the status box grows with a long message
            self.updateGeometry()

    def eventFilter(self, obj, event):  # noqa: N802 - Qt
        if event.type() == QtCore.QEvent.Resize:
            self.updateGeometry()
            # once more after the layout moved the tabs (the status box above them grew or shrank)
            QtCore.QTimer.singleShot(0, self._refit)
        return False

    def _refit(self):
        try:
            if is_alive(self) and self._available_height() != self._last_avail:
                self.updateGeometry()
        except RuntimeError:
            pass

    def sizeHint(self):  # noqa: N802 - Qt
        hint = super().sizeHint()
        avail = self._last_avail = self._available_height()
        if avail is not None:
            hint.setHeight(max(self.minimumHeight(), avail))
        return hint

    def _available_height(self):
        """The task view's viewport height below the top of the tabs (None when not shown in a task view)."""
        view = self._view
        try:
            if view is None or not is_alive(view) or view.widget() is None:
                return None
            top = self.mapTo(view.widget(), QtCore.QPoint(0, 0)).y()
            return view.viewport().height() - top - self.BOTTOM
        except RuntimeError:
            return None


class ResultsWidget(QtWidgets.QWidget):
    """After a run: the achieved grading curve against the target (the paper's Fig. 9), the achieved fraction,
    the per-class counts and volume errors."""

    def __init__(self, parent=None):
        super().__init__(parent)
        lay = QtWidgets.QVBoxLayout(self)
        lay.setContentsMargins(0, 0, 0, 0)
        self.summary = QtWidgets.QLabel()
        self.summary.setWordWrap(True)
        self.summary.setObjectName("results_summary")
        self.plot = GradingPlot()
        self.plot.setObjectName("results_plot")
        self.table = readonly_table([tr("D_i [mm]"), tr("target n"), tr("n"), tr("target V [mm³]"),
                                      tr("V [mm³]"), tr("error V [%]")])
        self.table.setObjectName("results_table")
        self.summary.setSizePolicy(QtWidgets.QSizePolicy.Preferred, QtWidgets.QSizePolicy.Maximum)
        lay.addWidget(self.summary)
        lay.addWidget(self.plot, 1)
        lay.addWidget(self.table)
        self.data = None

    def show_result(self, mix, meso):
        g = achieved_grading(mix, meso)
        self.data = g
        text = tr("Achieved fraction: {fraction:.4f} (target {target:.4f}), {count} aggregates; grading error: max "
                  "{max_error:.2f} %, mean {mean_error:.2f} %").format(
                      fraction=g["fraction"], target=g["target_fraction"], count=g["count"],
                      max_error=g["max_error"], mean_error=g["mean_error"])
        if not g["reached"]:
            text += " " + tr("Target NOT reached: {missing} inclusions not placed.").format(missing=g["missing"])
        if g["bulk_fraction"] is not None:
            text += " " + tr("Bulk fraction (Dmax or more from every wall): {bulk:.4f}.").format(
                bulk=g["bulk_fraction"])
        self.summary.setText(text)
        target_pts = dense_target(mix)
        self.plot.set_data(
            [Series(tr("target"), target_pts, "#1f5fbf", "line"),
             Series(tr("target at sieves"), list(zip(g["sieves"], g["target"])), "#1f5fbf", "markers", 1.0),
             Series(tr("simulated"), list(zip(g["sieves"], g["achieved"])), "#d03030", "line+markers")],
            ticks=g["sieves"], title=tr("Grading: simulated against target (renormalised to the range)"))
        rows = [[f"{c['sieve']:g}", str(c["target_count"]), str(c["count"]), f"{c['target_volume']:.0f}",
                 f"{c['volume']:.0f}", f"{c['volume_error_pct']:+.1f}"] for c in g["classes"]]
        fill_readonly(self.table, rows)
        return g


def dense_target(mix, n=60):
    lo, hi = mix.dmin, mix.dmax
    xs = [lo * (hi / lo) ** (k / (n - 1)) for k in range(n)]
    ys = mix.target_passing(xs)
    return list(zip(xs, [float(y) for y in ys]))


def dense_raw(mix, n=80):
    low, high = mix.grading.domain()
    lo = max(low, mix.dmin / 2.0) if low > 0 else mix.dmin / 2.0
    hi = min(high, mix.dmax * 1.3) if math.isfinite(high) else mix.dmax * 1.3
    xs = [lo * (hi / lo) ** (k / (n - 1)) for k in range(n)]
    ys = mix.grading.passing(xs)
    return list(zip(xs, [float(y) for y in ys]))
