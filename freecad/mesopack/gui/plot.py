"""A small grading-curve chart drawn with QPainter: log sieve axis, passing 0-100 %, sieve ticks.

No matplotlib: its Qt backend may not match FreeCAD's PySide build, and this is all the panel needs.
"""

import math

from .qt import QtCore, QtGui, QtWidgets, translate

__all__ = ["GradingPlot", "Series", "draw_series", "draw_legend"]


class Series:
    """One curve: ``points`` [(d mm, passing %)], ``color`` (QColor or name), ``style`` "line" | "dash" |
    "markers" | "line+markers", ``label`` for the legend."""

    def __init__(self, label, points, color, style="line", width=2.0):
        self.label = label
        self.points = [(float(d), float(p)) for d, p in points if d > 0 and math.isfinite(p)]
        self.color = QtGui.QColor(color)
        self.style = style
        self.width = width


def _pen(s):
    pen = QtGui.QPen(s.color, s.width)
    if s.style == "dash":
        pen.setStyle(QtCore.Qt.DashLine)
    return pen


def draw_series(p, series, X, Y, radius=3.0):
    """Draw each :class:`Series` with painter ``p``: lines (``line``, ``dash``) and/or filled dots
    (``markers``) of ``radius``; ``X``/``Y`` map data to widget coordinates."""
    for s in series:
        pts = [QtCore.QPointF(X(x), Y(y)) for x, y in s.points]
        if not pts:
            continue
        if s.style in ("line", "dash", "line+markers"):
            p.setPen(_pen(s))
            p.drawPolyline(QtGui.QPolygonF(pts))
        if s.style in ("markers", "line+markers"):
            p.setPen(QtGui.QPen(s.color, 1.5))
            p.setBrush(QtGui.QBrush(s.color))
            for q in pts:
                p.drawEllipse(q, radius, radius)
            p.setBrush(QtCore.Qt.NoBrush)


def draw_legend(p, series, left, y, text_color):
    """The labelled series, one per line from ``y`` down at ``left`` + 8: a line (or a dot) and the label."""
    fm = p.fontMetrics()
    for s in series:
        if not s.label:
            continue
        mid = y + fm.height() / 2
        if s.style == "markers":
            p.setPen(QtGui.QPen(s.color, 1.5))
            p.setBrush(QtGui.QBrush(s.color))
            p.drawEllipse(QtCore.QPointF(left + 18, mid), 4.0, 4.0)
            p.setBrush(QtCore.Qt.NoBrush)
        else:
            p.setPen(_pen(s))
            p.drawLine(QtCore.QPointF(left + 8, mid), QtCore.QPointF(left + 28, mid))
        p.setPen(text_color)
        p.drawText(QtCore.QPointF(left + 32, y + fm.ascent()), s.label)
        y += fm.height() + 2


class GradingPlot(QtWidgets.QWidget):
    """Cumulative passing against sieve size (log axis). ``set_data(series, ticks, shade, title)``."""

    def __init__(self, parent=None):
        super().__init__(parent)
        self.series = []
        self.ticks = []
        self.shade = None
        self.title = ""
        self.message = ""
        self.setMinimumSize(280, 190)
        self.setSizePolicy(QtWidgets.QSizePolicy.Expanding, QtWidgets.QSizePolicy.Preferred)

    def sizeHint(self):  # noqa: N802 - Qt
        return QtCore.QSize(380, 230)

    def set_data(self, series=(), ticks=(), shade=None, title="", message=""):
        """``ticks``: sieve sizes to mark on the x axis; ``shade``: (dmin, dmax) drawn as the simulated range;
        ``message``: text shown instead of the curves (e.g. why there is no curve)."""
        self.series = list(series)
        self.ticks = sorted({float(t) for t in ticks if t > 0})
        self.shade = shade
        self.title = title
        self.message = message
        self.update()

    # ------------------------------------------------------------------ drawing
    def _xrange(self):
        xs = [d for s in self.series for d, _p in s.points] + list(self.ticks)
        if self.shade:
            xs += [x for x in self.shade if x > 0]
        if not xs:
            return 1.0, 100.0
        lo, hi = min(xs), max(xs)
        if hi <= lo:
            lo, hi = lo / 2.0, hi * 2.0
        pad = (math.log10(hi) - math.log10(lo)) * 0.04
        return 10 ** (math.log10(lo) - pad), 10 ** (math.log10(hi) + pad)

    def paintEvent(self, _event):  # noqa: N802 - Qt
        p = QtGui.QPainter(self)
        p.setRenderHint(QtGui.QPainter.Antialiasing, True)
        pal = self.palette()
        p.fillRect(self.rect(), pal.color(QtGui.QPalette.Base))
        fm = p.fontMetrics()
        left, right = fm.horizontalAdvance("100 %") + 10, 12
        top = fm.height() + 8 if self.title else 10
        bottom = 2 * fm.height() + 10
        w, h = self.width() - left - right, self.height() - top - bottom
        if w < 40 or h < 40:
            p.end()
            return
        text_color = pal.color(QtGui.QPalette.Text)
        x0, x1 = self._xrange()
        lx0, lx1 = math.log10(x0), math.log10(x1)

        def X(d):  # noqa: N802
            return left + (math.log10(max(d, 1e-12)) - lx0) / (lx1 - lx0) * w

        def Y(v):  # noqa: N802
            return top + (1.0 - v / 100.0) * h

        if self.title:
            p.setPen(text_color)
            title = fm.elidedText(self.title, QtCore.Qt.ElideRight, int(w))  # narrow docks: "...", not clipped
            p.drawText(QtCore.QRectF(left, 2, w, fm.height() + 4), QtCore.Qt.AlignCenter, title)
        if self.shade:
            a, b = self.shade
            p.fillRect(QtCore.QRectF(X(a), top, X(b) - X(a), h), QtGui.QColor(255, 220, 120, 70))
        grid = QtGui.QPen(QtGui.QColor(200, 200, 200), 1, QtCore.Qt.DotLine)
        p.setPen(grid)
        for v in range(0, 101, 20):
            p.drawLine(QtCore.QPointF(left, Y(v)), QtCore.QPointF(left + w, Y(v)))
        for t in self.ticks:
            p.drawLine(QtCore.QPointF(X(t), top), QtCore.QPointF(X(t), top + h))
        p.setPen(QtGui.QPen(text_color, 1))
        p.drawRect(QtCore.QRectF(left, top, w, h))
        for v in range(0, 101, 20):
            p.drawText(QtCore.QRectF(0, Y(v) - fm.height() / 2, left - 4, fm.height()),
                       QtCore.Qt.AlignRight | QtCore.Qt.AlignVCenter, f"{v} %")
        last = -1e9
        for t in self.ticks:
            x = X(t)
            label = f"{t:g}"
            tw = fm.horizontalAdvance(label)
            p.drawLine(QtCore.QPointF(x, top + h), QtCore.QPointF(x, top + h + 4))
            if x - tw / 2 > last + 3:
                p.drawText(QtCore.QPointF(x - tw / 2, top + h + 4 + fm.ascent()), label)
                last = x + tw / 2
        axis = translate("sieve size [mm], log scale")
        p.drawText(QtCore.QRectF(left, top + h + fm.height() + 6, w, fm.height() + 2), QtCore.Qt.AlignCenter,
                   axis)
        if self.message:
            p.drawText(QtCore.QRectF(left + 8, top + 8, w - 16, h - 16),
                       QtCore.Qt.AlignCenter | QtCore.Qt.TextWordWrap, self.message)
        p.setClipRect(QtCore.QRectF(left, top - 4, w, h + 8))
        draw_series(p, self.series, X, Y, radius=3.0)
        p.setClipping(False)
        draw_legend(p, self.series, left, top + 6, pal.color(QtGui.QPalette.Text))
        p.end()
