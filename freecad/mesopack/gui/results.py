"""The results of an elastic analysis in a window: E and nu, the 6x6 stiffness with its isotropic fit, the
volume averages per phase and load case, a plot of E against the aggregate fraction between the
Hashin-Shtrikman bounds, with Mori-Tanaka for spheres, and the distributions of the von Mises and the first
principal stress per phase (and size class) with their percentiles and peaks; a button colours the FEM result
object of the chosen load case by von Mises stress in the 3D view (FEM's own colouring).

Non-modal: the user keeps working while it is open. ``show_results(res)`` opens one for a result dict of
``api.solve_elastic``, ``open_json(path)`` for the JSON file it wrote (``elastic_<bc>.json``).
"""

import json
import math
import os

from .plot import Series, draw_legend, draw_series
from .qt import QtCore, QtGui, QtWidgets, translate

__all__ = ["ElasticResultsDialog", "BoundsPlot", "HistogramPlot", "bound_curves", "show_results", "open_json",
           "result_text", "results_in"]
#: colours of the phases in the histograms (matrix first)
PHASE_COLOURS = ((120, 120, 120), (200, 60, 40), (40, 110, 200), (20, 150, 60), (200, 140, 20), (140, 60, 170))

#: Voigt order of the 6x6 stiffness and of the averaged tensors
COMPONENTS = ("xx", "yy", "zz", "yz", "xz", "xy")
#: names of the load cases of KUBC and PBC (column k of C: unit strain component k)
CASES = tuple("e_" + c for c in COMPONENTS)


def tr(text):
    return translate(text)


def bound_curves(res, n=41):
    """The curves of the plot, from the materials of ``res``: {name: [(fraction, E MPa)]} for the
    Hashin-Shtrikman lower and upper bounds, Mori-Tanaka (spheres) and Voigt/Reuss, on ``n`` fractions from 0
    to max(0.8, the result's fraction); None when ``res`` has no two materials."""
    from ..core.micromech import bulk_shear, hashin_shtrikman, mori_tanaka, voigt_reuss

    mats = res.get("materials") or {}
    if "matrix" not in mats or "aggregates" not in mats:
        return None
    em, num = float(mats["matrix"]["E"]), float(mats["matrix"]["nu"])
    ea, nua = float(mats["aggregates"]["E"]), float(mats["aggregates"]["nu"])
    top = max(0.8, float(res.get("fraction") or 0.0))
    fs = [top * i / (n - 1) for i in range(n)]
    km, gm = bulk_shear(em, num)
    ka, ga = bulk_shear(ea, nua)
    out = {"hs_lower": [], "hs_upper": [], "mori_tanaka": [], "voigt": [], "reuss": []}
    for f in fs:
        hs = hashin_shtrikman(km, gm, ka, ga, f)
        vr = voigt_reuss(km, gm, ka, ga, f)
        out["hs_lower"].append((f, float(hs["E_lower"])))
        out["hs_upper"].append((f, float(hs["E_upper"])))
        out["mori_tanaka"].append((f, float(mori_tanaka(em, num, ea, nua, f)["E"])))
        out["voigt"].append((f, float(vr["E_voigt"])))
        out["reuss"].append((f, float(vr["E_reuss"])))
    return out


def result_text(res, label=""):
    """The result as plain text (what Copy puts on the clipboard)."""
    lines = [f"{label or res.get('mesostructure', '')} ({res.get('bc', '')}): E = {res['E']:,.1f} MPa, "
             f"nu = {res['nu']:.4f}, aggregate fraction {res.get('fraction', float('nan')):.4f}, "
             f"{res.get('elements', 0):,} elements"]
    fit = res.get("isotropic") or {}
    if res.get("C"):
        lines.append("C (MPa, Voigt order " + " ".join(COMPONENTS) + "):")
        lines += ["  " + " ".join(f"{v:11.1f}" for v in row) for row in res["C"]]
        if fit:
            lines.append(f"isotropic fit: E = {fit['E']:,.1f} MPa, nu = {fit['nu']:.4f}, K = {fit['K']:,.1f}, "
                         f"G = {fit['G']:,.1f} MPa, anisotropy {fit.get('anisotropy', float('nan')):.4f}")
    for name, steps in (res.get("phases") or {}).items():
        for k, st in enumerate(steps):
            case = CASES[k] if len(steps) == 6 else "uniaxial"
            lines.append(f"{name} [{case}] volume {st['volume']:,.1f} mm3; stress "
                         + " ".join(f"{v:.4g}" for v in st["stress"]) + "; strain "
                         + " ".join(f"{v:.4g}" for v in st["strain"]))
    for k, case in enumerate(res.get("statistics") or []):
        for name, d in (case.get("von_mises") or {}).items():
            if d.get("mean") is None:
                continue
            label_case = CASES[k] if len(res["statistics"]) == 6 else "uniaxial"
            lines.append(f"{name} [{label_case}] von Mises MPa: mean {d['mean']:.4g}, p50 {d['p50']:.4g}, "
                         f"p99 {d['p99']:.4g}, max {d['max']:.4g} at "
                         + ", ".join(f"{x:.1f}" for x in d.get("peak_at") or []))
    if res.get("results"):
        lines.append("FEM result objects: " + ", ".join(res["results"]))
    lines.append("times (s): " + ", ".join(f"{k} {v:.1f}" for k, v in (res.get("times") or {}).items()))
    if res.get("json"):
        lines.append(f"file: {res['json']}")
    return "\n".join(lines)


class BoundsPlot(QtWidgets.QWidget):
    """E (GPa) against the aggregate fraction: the bound curves as lines, the result as a marker."""

    def __init__(self, parent=None):
        super().__init__(parent)
        self.series = []
        self.band = None
        self.message = ""
        self.setMinimumSize(240, 200)
        self.setSizePolicy(QtWidgets.QSizePolicy.Expanding, QtWidgets.QSizePolicy.Expanding)

    def sizeHint(self):  # noqa: N802 - Qt
        return QtCore.QSize(420, 280)

    def set_result(self, res):
        curves = bound_curves(res)
        self.series, self.band, self.message = [], None, ""
        if curves is None:
            self.message = tr("no materials in the result: no bounds to draw")
        else:
            gpa = {k: [(f, e / 1000.0) for f, e in v] for k, v in curves.items()}
            self.band = (gpa["hs_lower"], gpa["hs_upper"])
            self.series = [
                Series(tr("Voigt / Reuss"), gpa["voigt"], QtGui.QColor(150, 150, 150), "dash", 1.0),
                Series("", gpa["reuss"], QtGui.QColor(150, 150, 150), "dash", 1.0),
                Series(tr("Hashin-Shtrikman bounds"), gpa["hs_upper"], QtGui.QColor(40, 110, 200), "line", 1.5),
                Series("", gpa["hs_lower"], QtGui.QColor(40, 110, 200), "line", 1.5),
                Series(tr("Mori-Tanaka (spheres)"), gpa["mori_tanaka"], QtGui.QColor(20, 150, 60), "dash", 1.5),
            ]
        if res.get("fraction") is not None and res.get("E"):
            label = f"{res.get('bc', '')}: {res['E'] / 1000.0:.2f} GPa"
            self.series.append(Series(label, [(float(res["fraction"]), res["E"] / 1000.0)],
                                      QtGui.QColor(210, 40, 40), "markers", 2.0))
        self.update()

    def _ranges(self):
        pts = [q for s in self.series for q in s.points]
        if not pts:
            return (0.0, 1.0), (0.0, 1.0)
        xs, ys = [x for x, _ in pts], [y for _, y in pts]
        y0, y1 = min(ys), max(ys)
        pad = 0.05 * (y1 - y0 or 1.0)
        return (0.0, max(xs) or 1.0), (y0 - pad, y1 + pad)

    def paintEvent(self, _event):  # noqa: N802 - Qt
        p = QtGui.QPainter(self)
        p.setRenderHint(QtGui.QPainter.Antialiasing, True)
        pal = self.palette()
        p.fillRect(self.rect(), pal.color(QtGui.QPalette.Base))
        fm = p.fontMetrics()
        left, right, top, bottom = fm.horizontalAdvance("000.0") + 12, 12, 10, 2 * fm.height() + 10
        w, h = self.width() - left - right, self.height() - top - bottom
        if w < 40 or h < 40:
            p.end()
            return
        text = pal.color(QtGui.QPalette.Text)
        (x0, x1), (y0, y1) = self._ranges()

        def X(v):  # noqa: N802
            return left + (v - x0) / (x1 - x0) * w

        def Y(v):  # noqa: N802
            return top + (1.0 - (v - y0) / (y1 - y0)) * h

        if self.band:
            lo, hi = self.band
            poly = QtGui.QPolygonF([QtCore.QPointF(X(x), Y(y)) for x, y in hi]
                                   + [QtCore.QPointF(X(x), Y(y)) for x, y in reversed(lo)])
            p.setPen(QtCore.Qt.NoPen)
            p.setBrush(QtGui.QColor(40, 110, 200, 40))
            p.drawPolygon(poly)
            p.setBrush(QtCore.Qt.NoBrush)
        step = _nice_step((y1 - y0) / 5.0)
        p.setPen(QtGui.QPen(QtGui.QColor(200, 200, 200), 1, QtCore.Qt.DotLine))
        ticks = [step * k for k in range(int(math.ceil(y0 / step)), int(math.floor(y1 / step)) + 1)]
        for v in ticks:
            p.drawLine(QtCore.QPointF(left, Y(v)), QtCore.QPointF(left + w, Y(v)))
        p.setPen(QtGui.QPen(text, 1))
        p.drawRect(QtCore.QRectF(left, top, w, h))
        for v in ticks:
            p.drawText(QtCore.QRectF(0, Y(v) - fm.height() / 2, left - 4, fm.height()),
                       QtCore.Qt.AlignRight | QtCore.Qt.AlignVCenter, f"{v:g}")
        xstep = _nice_step((x1 - x0) / 5.0)
        k = 0
        while k * xstep <= x1 + 1e-12:
            x = X(k * xstep)
            p.drawLine(QtCore.QPointF(x, top + h), QtCore.QPointF(x, top + h + 4))
            lab = f"{k * xstep:g}"
            p.drawText(QtCore.QPointF(x - fm.horizontalAdvance(lab) / 2, top + h + 4 + fm.ascent()), lab)
            k += 1
        p.drawText(QtCore.QRectF(left, top + h + fm.height() + 6, w, fm.height() + 2), QtCore.Qt.AlignCenter,
                   tr("aggregate volume fraction; E [GPa]"))
        if self.message:
            p.drawText(QtCore.QRectF(left + 8, top + 8, w - 16, h - 16),
                       QtCore.Qt.AlignCenter | QtCore.Qt.TextWordWrap, self.message)
        p.setClipRect(QtCore.QRectF(left, top - 6, w + 6, h + 12))
        draw_series(p, self.series, X, Y, radius=4.0)
        p.setClipping(False)
        draw_legend(p, self.series, left, top + 6, text)
        p.end()


class HistogramPlot(QtWidgets.QWidget):
    """Volume share of each phase per stress bin (one step line per phase, shared bins), the 99th percentiles
    as dashed ticks."""

    def __init__(self, parent=None):
        super().__init__(parent)
        self.dist = {}
        self.title = ""
        self.setMinimumSize(240, 180)
        self.setSizePolicy(QtWidgets.QSizePolicy.Expanding, QtWidgets.QSizePolicy.Expanding)

    def sizeHint(self):  # noqa: N802 - Qt
        return QtCore.QSize(420, 260)

    def set_distributions(self, dist, title=""):
        self.dist = {k: v for k, v in (dist or {}).items() if v.get("histogram")}
        self.title = title
        self.update()

    def paintEvent(self, _event):  # noqa: N802 - Qt
        p = QtGui.QPainter(self)
        p.setRenderHint(QtGui.QPainter.Antialiasing, True)
        pal = self.palette()
        p.fillRect(self.rect(), pal.color(QtGui.QPalette.Base))
        text = pal.color(QtGui.QPalette.Text)
        fm = p.fontMetrics()
        left, right, top, bottom = fm.horizontalAdvance("00.00") + 12, 12, 10, 2 * fm.height() + 10
        w, h = self.width() - left - right, self.height() - top - bottom
        if w < 40 or h < 40 or not self.dist:
            p.end()
            return
        edges = next(iter(self.dist.values()))["histogram"]["edges"]
        x0, x1 = edges[0], edges[-1]
        y1 = max(max(v["histogram"]["share"]) for v in self.dist.values()) * 100.0 or 1.0

        def X(v):  # noqa: N802
            return left + (v - x0) / ((x1 - x0) or 1.0) * w

        def Y(v):  # noqa: N802
            return top + (1.0 - v / y1) * h
        p.setPen(QtGui.QPen(text, 1))
        p.drawRect(QtCore.QRectF(left, top, w, h))
        for v in (0.0, y1 / 2, y1):
            p.drawText(QtCore.QRectF(0, Y(v) - fm.height() / 2, left - 4, fm.height()),
                       QtCore.Qt.AlignRight | QtCore.Qt.AlignVCenter, f"{v:.3g}")
        xstep = _nice_step((x1 - x0) / 5.0)
        k = math.ceil(x0 / xstep)
        while k * xstep <= x1 + 1e-12:
            x = X(k * xstep)
            p.drawLine(QtCore.QPointF(x, top + h), QtCore.QPointF(x, top + h + 4))
            lab = f"{k * xstep:g}"
            p.drawText(QtCore.QPointF(x - fm.horizontalAdvance(lab) / 2, top + h + 4 + fm.ascent()), lab)
            k += 1
        p.drawText(QtCore.QRectF(left, top + h + fm.height() + 6, w, fm.height() + 2), QtCore.Qt.AlignCenter,
                   tr("{quantity} [MPa]; volume share per bin [%]").format(quantity=self.title))
        ly = top + 6
        for n, (name, d) in enumerate(self.dist.items()):
            colour = QtGui.QColor(*PHASE_COLOURS[n % len(PHASE_COLOURS)])
            share = d["histogram"]["share"]
            e = d["histogram"]["edges"]
            pts = [QtCore.QPointF(X(e[0]), Y(0.0))]
            for i, sh in enumerate(share):
                pts += [QtCore.QPointF(X(e[i]), Y(sh * 100.0)), QtCore.QPointF(X(e[i + 1]), Y(sh * 100.0))]
            pts.append(QtCore.QPointF(X(e[-1]), Y(0.0)))
            p.setPen(QtGui.QPen(colour, 1.5))
            p.drawPolyline(QtGui.QPolygonF(pts))
            if d.get("p99") is not None:
                p.setPen(QtGui.QPen(colour, 1.0, QtCore.Qt.DashLine))
                p.drawLine(QtCore.QPointF(X(d["p99"]), top), QtCore.QPointF(X(d["p99"]), top + h))
            p.setPen(QtGui.QPen(colour, 2.0))
            p.drawLine(QtCore.QPointF(left + w - 130, ly + fm.height() / 2), QtCore.QPointF(left + w - 112,
                                                                                          ly + fm.height() / 2))
            p.setPen(QtGui.QPen(text, 1))
            p.drawText(QtCore.QPointF(left + w - 106, ly + fm.ascent()), fm.elidedText(name, QtCore.Qt.ElideRight,
                                                                                       100))
            ly += fm.height()
        p.end()


def _nice_step(raw):
    if raw <= 0 or not math.isfinite(raw):
        return 1.0
    e = 10 ** math.floor(math.log10(raw))
    for m in (1, 2, 2.5, 5, 10):
        if raw <= m * e:
            return m * e
    return 10 * e


def _item(text, align=QtCore.Qt.AlignRight | QtCore.Qt.AlignVCenter):
    it = QtWidgets.QTableWidgetItem(text)
    it.setFlags(QtCore.Qt.ItemIsSelectable | QtCore.Qt.ItemIsEnabled)
    it.setTextAlignment(int(align))
    return it


class ElasticResultsDialog(QtWidgets.QDialog):
    """The result of one elastic analysis: summary, plot, stiffness, phase averages; Copy, Open folder."""

    def __init__(self, res, label="", parent=None):
        super().__init__(parent)
        self.res = res
        self.setObjectName("MesoPackElasticResults")
        self.setAttribute(QtCore.Qt.WA_DeleteOnClose, True)
        self.setWindowTitle(tr("MesoPack: Elastic results - {label}").format(label=label) if label
                            else tr("MesoPack: Elastic results"))
        lay = QtWidgets.QVBoxLayout(self)
        self.summary = QtWidgets.QLabel(self._summary(label))
        self.summary.setObjectName("summary")
        self.summary.setWordWrap(True)
        self.summary.setTextInteractionFlags(QtCore.Qt.TextSelectableByMouse)
        lay.addWidget(self.summary)
        self.tabs = QtWidgets.QTabWidget()
        self.plot = BoundsPlot()
        self.plot.setObjectName("plot")
        self.plot.set_result(res)
        self.plot.setToolTip(tr("E against the aggregate fraction: the result (red) between the Hashin-Shtrikman "
                                "bounds (blue band) of the two materials, with Mori-Tanaka for spheres (green) "
                                "and the Voigt/Reuss bounds (grey)"))
        self.tabs.addTab(self.plot, tr("Plot"))
        self.stiffness = self._stiffness_table()
        if self.stiffness is not None:
            self.tabs.addTab(self.stiffness, tr("Stiffness"))
        self.phases, self.case = self._phase_widgets()
        if self.phases is not None:
            box = QtWidgets.QWidget()
            v = QtWidgets.QVBoxLayout(box)
            v.setContentsMargins(0, 0, 0, 0)
            if self.case is not None:
                v.addWidget(self.case)
            v.addWidget(self.phases)
            self.tabs.addTab(box, tr("Phases"))
        self.stresses = self._stress_widgets()
        if self.stresses is not None:
            self.tabs.addTab(self.stresses, tr("Stresses"))
        lay.addWidget(self.tabs, 1)
        buttons = QtWidgets.QDialogButtonBox(QtWidgets.QDialogButtonBox.Close)
        self.copy_button = buttons.addButton(tr("Copy"), QtWidgets.QDialogButtonBox.ActionRole)
        self.copy_button.setToolTip(tr("Copy the result as text to the clipboard"))
        self.copy_button.clicked.connect(self.copy)
        self.folder_button = buttons.addButton(tr("Open folder"), QtWidgets.QDialogButtonBox.ActionRole)
        self.folder_button.setToolTip(tr("Open the working folder (CalculiX input, results, the JSON file)"))
        self.folder_button.setEnabled(bool(res.get("work_dir")) and os.path.isdir(res.get("work_dir", "")))
        self.folder_button.clicked.connect(self.open_folder)
        buttons.rejected.connect(self.close)
        lay.addWidget(buttons)
        self.resize(560, 520)

    def _summary(self, label):
        r = self.res
        head = {"uniaxial": tr("apparent (uniaxial)"), "kubc": tr("apparent (KUBC)"),
                "pbc": tr("effective (PBC)")}.get(r.get("bc"), r.get("bc", ""))
        text = (f"<b>{label or r.get('mesostructure', '')}</b>, {head}: <b>E = {r['E']:,.0f} MPa</b>, "
                f"<b>&nu; = {r['nu']:.4f}</b><br>")
        text += tr("aggregate fraction of the mesh {fraction}, {n} elements").format(
            fraction=f"{r.get('fraction', float('nan')):.4f}", n=f"{r.get('elements', 0):,}")
        curves = bound_curves(r)
        if curves is not None and r.get("fraction") is not None:
            from ..core.micromech import bulk_shear, hashin_shtrikman, mori_tanaka
            m = r["materials"]
            km, gm = bulk_shear(m["matrix"]["E"], m["matrix"]["nu"])
            ka, ga = bulk_shear(m["aggregates"]["E"], m["aggregates"]["nu"])
            hs = hashin_shtrikman(km, gm, ka, ga, r["fraction"])
            mt = mori_tanaka(m["matrix"]["E"], m["matrix"]["nu"], m["aggregates"]["E"], m["aggregates"]["nu"],
                             r["fraction"])["E"]
            text += "<br>" + tr("Hashin-Shtrikman bounds {lower} - {upper} MPa, Mori-Tanaka (spheres) {mt} MPa "
                                "({deviation} %)").format(lower=f"{hs['E_lower']:,.0f}", upper=f"{hs['E_upper']:,.0f}",
                                                          mt=f"{mt:,.0f}", deviation=f"{(r['E'] / mt - 1) * 100:+.2f}")
        t = r.get("times") or {}
        if t:
            text += "<br>" + tr("times") + ": " + ", ".join(f"{k} {v:.1f} s" for k, v in t.items())
        for w in r.get("warnings", []):
            text += f"<br><i>{w}</i>"
        return text

    def _stiffness_table(self):
        C = self.res.get("C")
        if not C:
            return None
        t = QtWidgets.QTableWidget(6, 6)
        t.setObjectName("stiffness")
        t.setHorizontalHeaderLabels(list(COMPONENTS))
        t.setVerticalHeaderLabels(list(COMPONENTS))
        for i in range(6):
            for j in range(6):
                t.setItem(i, j, _item(f"{C[i][j]:,.0f}"))
        t.resizeColumnsToContents()
        t.setToolTip(tr("Stiffness C in MPa (Voigt order, engineering shear strains): column k is the stress "
                        "of the load case with unit strain component k"))
        fit = self.res.get("isotropic") or {}
        if not fit:
            return t
        w = QtWidgets.QWidget()
        v = QtWidgets.QVBoxLayout(w)
        v.setContentsMargins(0, 0, 0, 0)
        v.addWidget(t)
        lab = QtWidgets.QLabel(tr("Isotropic fit: E = {E} MPa, nu = {nu}, K = {K} MPa, G = {G} MPa, anisotropy "
                                  "{anisotropy}").format(E=f"{fit['E']:,.0f}", nu=f"{fit['nu']:.4f}",
                                                         K=f"{fit['K']:,.0f}", G=f"{fit['G']:,.0f}",
                                                         anisotropy=f"{fit.get('anisotropy', float('nan')):.4f}"))
        lab.setObjectName("fit")
        lab.setWordWrap(True)
        v.addWidget(lab)
        w.table = t
        return w

    def _phase_widgets(self):
        phases = self.res.get("phases") or {}
        if not phases:
            return None, None
        n = max(len(s) for s in phases.values())
        t = QtWidgets.QTableWidget(len(phases), 13)
        t.setObjectName("phases")
        t.setHorizontalHeaderLabels([tr("volume mm3")] + [f"s_{c}" for c in COMPONENTS]
                                    + [f"e_{c}" for c in COMPONENTS])
        t.setVerticalHeaderLabels(list(phases))
        t.setToolTip(tr("Volume averages per phase (integration points weighted by their volume): stress in MPa, "
                        "strain (tensor components)"))
        case = None
        if n > 1:
            case = QtWidgets.QComboBox()
            case.setObjectName("case")
            case.addItems([tr("load case {case}").format(case=c) for c in CASES[:n]])
            case.setToolTip(tr("The load case whose averages the table shows"))
            case.currentIndexChanged.connect(lambda k: self._fill_phases(t, phases, k))
        self._fill_phases(t, phases, 0)
        return t, case

    @staticmethod
    def _fill_phases(t, phases, k):
        for row, steps in enumerate(phases.values()):
            st = steps[min(k, len(steps) - 1)]
            t.setItem(row, 0, _item(f"{st['volume']:,.1f}"))
            for j in range(6):
                t.setItem(row, 1 + j, _item(f"{st['stress'][j]:.4g}"))
                t.setItem(row, 7 + j, _item(f"{st['strain'][j]:.4g}"))
        t.resizeColumnsToContents()

    def _stress_widgets(self):
        """The Stresses tab: load case and quantity, the histogram, a table of the percentiles and peaks per
        phase, and the button that colours the load case's FEM result object by von Mises stress."""
        stats = self.res.get("statistics") or []
        if not stats:
            return None
        w = QtWidgets.QWidget()
        v = QtWidgets.QVBoxLayout(w)
        v.setContentsMargins(0, 0, 0, 0)
        row = QtWidgets.QHBoxLayout()
        self.stress_case = QtWidgets.QComboBox()
        self.stress_case.setObjectName("stress_case")
        names = CASES if len(stats) == 6 else (tr("uniaxial"),)
        self.stress_case.addItems([tr("load case {case}").format(case=c) for c in names[:len(stats)]])
        self.stress_kind = QtWidgets.QComboBox()
        self.stress_kind.setObjectName("stress_kind")
        self.stress_kind.addItem(tr("von Mises stress"), "von_mises")
        self.stress_kind.addItem(tr("first principal stress"), "principal_max")
        row.addWidget(self.stress_case)
        row.addWidget(self.stress_kind)
        v.addLayout(row)
        self.histogram = HistogramPlot()
        self.histogram.setObjectName("histogram")
        self.histogram.setToolTip(tr("Volume share of each phase per stress bin (element averages of the "
                                     "integration-point stresses); dashed: the 99th percentile"))
        v.addWidget(self.histogram, 1)
        self.stress_table = QtWidgets.QTableWidget(0, 6)
        self.stress_table.setObjectName("stress_table")
        self.stress_table.setHorizontalHeaderLabels([tr("mean"), "p50", "p90", "p99", tr("max"), tr("peak at (mm)")])
        self.stress_table.setToolTip(tr("Volume-weighted percentiles per phase, MPa; the peak element's centre and "
                                        "its normalised radius r/R in the nearest aggregate (1: on its surface)"))
        v.addWidget(self.stress_table)
        self.colour_button = QtWidgets.QPushButton(tr("Colour the mesh by von Mises stress"))
        self.colour_button.setObjectName("colour_button")
        self.colour_button.setToolTip(tr("Show the load case's FEM result object in the 3D view, coloured by von "
                                         "Mises stress (FEM's result colouring; FEM's result task panel offers "
                                         "the other fields)"))
        self.colour_button.setEnabled(bool(self.res.get("results")))
        self.colour_button.clicked.connect(self.colour_mesh)
        v.addWidget(self.colour_button)
        self.stress_case.currentIndexChanged.connect(self._fill_stresses)
        self.stress_kind.currentIndexChanged.connect(self._fill_stresses)
        self._fill_stresses()
        return w

    def _fill_stresses(self, *_args):
        stats = self.res.get("statistics") or []
        k = max(self.stress_case.currentIndex(), 0)
        kind = self.stress_kind.currentData() or "von_mises"
        dist = stats[min(k, len(stats) - 1)].get(kind) or {}
        dist = {n: dist[n] for n in sorted(dist, key=lambda n: (n != "matrix", n))}  # the matrix first, in grey
        # the histogram: the phases; the table: the phases and the size classes ("aggregates 16 mm")
        self.histogram.set_distributions({n: d for n, d in dist.items() if not n.startswith("aggregates ")},
                                         self.stress_kind.currentText())
        t = self.stress_table
        t.setRowCount(len(dist))
        t.setVerticalHeaderLabels(list(dist))
        for r, d in enumerate(dist.values()):
            for c, key in enumerate(("mean", "p50", "p90", "p99", "max")):
                t.setItem(r, c, _item("" if d.get(key) is None else f"{d[key]:.4g}"))
            at = d.get("peak_at")
            text = ", ".join(f"{x:.1f}" for x in at) if at else ""
            if at and d.get("peak_rho") is not None:
                text += f" (r/R {d['peak_rho']:.2f})"
            t.setItem(r, 5, _item(text))
        t.resizeColumnsToContents()

    def result_object(self, k=None):
        """The FEM result object of load case ``k`` (default: the one chosen) in its document, or None: in the
        active document first (a document and its reopened copy hold result objects of the same names)."""
        names = self.res.get("results") or []
        if not names:
            return None
        if k is None:
            k = max(self.stress_case.currentIndex(), 0) if hasattr(self, "stress_case") else 0
        import FreeCAD
        docs = list(FreeCAD.listDocuments().values())
        active = FreeCAD.ActiveDocument
        if active is not None:
            docs = [active] + [d for d in docs if d.Name != active.Name]
        for d in docs:
            o = d.getObject(names[min(k, len(names) - 1)])
            if o is not None and o.isDerivedFrom("Fem::FemResultObject"):
                return o
        return None

    def colour_mesh(self):
        """Colour the result mesh of the chosen load case by von Mises stress (FEM's ``show_result``)."""
        import FreeCAD
        o = self.result_object()
        if o is None or o.Mesh is None:
            FreeCAD.Console.PrintWarning("MesoPack: the result object of this load case is not in an open "
                                         "document\n")
            return False
        from femresult import resulttools
        for other in o.Document.Objects:  # the other meshes and the solids (which would hide the colours)
            if other is o.Mesh or getattr(other, "ViewObject", None) is None:
                continue
            if other.isDerivedFrom("Fem::FemMeshObject") or other.isDerivedFrom("Part::Feature"):
                other.ViewObject.Visibility = False
        o.Mesh.ViewObject.Visibility = True
        resulttools.show_result(o, "Sabs")
        return True

    def copy(self):
        QtWidgets.QApplication.clipboard().setText(result_text(self.res))

    def open_folder(self):
        QtGui.QDesktopServices.openUrl(QtCore.QUrl.fromLocalFile(self.res["work_dir"]))


def show_results(res, label="", parent=None):
    """Open (non-modal) the results window for ``res``; returns it."""
    if parent is None:
        try:
            import FreeCADGui
            parent = FreeCADGui.getMainWindow()
        except Exception:  # noqa: BLE001 - outside FreeCAD's GUI
            parent = None
    dlg = ElasticResultsDialog(res, label, parent)
    dlg.show()
    return dlg


def results_in(doc_or_obj):
    """The result dict stored in a MesoPack FEM result object (its ``Summary``), or that of the newest MesoPack
    result object of a document; None when there is none."""
    objs = [doc_or_obj] if hasattr(doc_or_obj, "isDerivedFrom") else list(getattr(doc_or_obj, "Objects", []))
    objs = [o for o in objs if o.isDerivedFrom("Fem::FemResultObject") and getattr(o, "Summary", "")]
    if not objs:
        return None
    return json.loads(objs[-1].Summary)


def open_json(path, parent=None):
    """Open the results window for a result file ``elastic_<bc>.json`` written by ``api.solve_elastic``."""
    with open(path) as f:
        res = json.load(f)
    for key in ("E", "nu"):
        if key not in res:
            raise ValueError(f"{path}: not an elastic result (no {key!r})")
    return show_results(res, res.get("mesostructure", ""), parent)
