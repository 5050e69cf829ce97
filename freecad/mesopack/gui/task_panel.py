"""Task panel to create and edit a Mesostructure.

``MesostructureTaskPanel(obj=None, doc=None)``: with an object it shows the object's mix (``obj.Proxy.get_mix``);
without one it starts from a small default mix and creates the object when the user runs or accepts.

The values live in a :class:`~freecad.mesopack.gui.model.PanelModel`; every edit copies the widgets into the model
and validates it (``mix_from_dict``): invalid table cells are marked red with the reason as tooltip, invalid
fields are marked (a red frame; spin boxes and combo boxes a red background, which keeps their arrows) with the
reason as tooltip until the value is fixed, the reason is shown in the status box and OK / Run are disabled.

Layout (it fits the default Combo View, 264 px wide): two task boxes. "Run and status" on top holds the message,
Run / Cancel run, the progress bar and the result summary; "Mix" below holds Open mix... / Save mix... (TOML
files as in ``examples/``, read with ``core.load_mix``: ``load_mix_file``, ``save_mix_file``) and tabs (Specimen,
Grading, Shapes, Results), each scrolling inside itself, as tall as the task view leaves
(``panel_widgets.FittingTabs``), so the status box stays in view while the user works in the tables; wide tables
scroll horizontally inside themselves. The fields are locked while a run uses them; the progress bar never goes
back during a run; after a run one line in the Report view gives the fraction reached against the target, the
inclusions and the time. The widgets themselves are in ``panel_widgets``.

Document changes are recorded through ``Gui.doCommand`` as a macro that replays in ``freecadcmd``:
``make_mesostructure(...)``, ``obj.Proxy.set_mix(obj, mix)``, ``obj.Proxy.run(obj)``. A run itself goes through
:func:`.runner.run_recorded`: it calls ``obj.Proxy.run(obj, progress=..., cancel=..., mix=...)`` directly with the
panel's callbacks (which keep the GUI alive with ``processEvents``), in one transaction, and records the
``set_mix``/``run`` lines only after it succeeded (with those methods made no-ops while ``Gui.doCommand`` echoes
them, so nothing runs twice). Cancel or an error leaves the document as it was before Run (a new object is
removed, an edited object keeps its previous mix and packing).
"""

import os
import time
import weakref

import FreeCAD
import FreeCADGui as Gui

from ..core.errors import one_line as _one_line
from . import model as panel_model
from .model import ALL_CLASSES, PanelModel, parse_table_text
from .panel_widgets import (FittingTabs, PasteTable, ResultsWidget, dense_raw, dense_target, fill_readonly,
                            form_layout, quantity_box, qvalue, readonly_table, set_qvalue)
from .plot import GradingPlot, Series
from .qt import QtCore, QtGui, QtWidgets, flags, is_alive, translate

__all__ = ["MesostructureTaskPanel", "ResultsWidget", "mix_to_source"]

INVALID_BG = QtGui.QColor(255, 200, 200)
FIELD_ERROR_STYLE = "border: 2px solid #d03030;"
#: spin boxes and combo boxes are marked by a red background only: a border in a style sheet makes Qt draw the
#: whole box itself, and its spin-box arrows and combo-box arrow are then lost (seen under Fusion, FreeCAD's
#: default); a style for the inner QLineEdit alone showed nothing on a QDoubleSpinBox
SPIN_ERROR_STYLE = "QAbstractSpinBox { background-color: #ffc8c8; }"
COMBO_ERROR_STYLE = "QComboBox { background-color: #ffc8c8; }"


def _error_style(w):
    """The style sheet that marks the field ``w`` as invalid."""
    if w.inherits("QAbstractSpinBox"):
        return SPIN_ERROR_STYLE
    if w.inherits("QComboBox"):
        return COMBO_ERROR_STYLE
    return FIELD_ERROR_STYLE


def tr(text):
    return translate(text)


def mix_to_source(d):
    """A mix dict as Python source for the macro (plain literals: dicts, lists, floats, ints, bools, str)."""
    return repr(_plain(d))


def _plain(x):
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, bool) or x is None or isinstance(x, str):
        return x
    if isinstance(x, int):
        return int(x)
    try:
        return float(x)
    except (TypeError, ValueError):
        return str(x)


def _new_model():
    """The panel model of a new mix: the built-in mix with the minimum gap of the preferences
    (Edit > Preferences > MesoPack)."""
    m = PanelModel()
    try:
        from . import preferences
        m.values["min_gap"] = float(preferences.defaults()["min_gap"])
    except Exception as e:  # noqa: BLE001 - the built-in value then
        FreeCAD.Console.PrintLog(f"MesoPack: preferences not read: {e}\n")
    return m


class MesostructureTaskPanel:
    """Create (``obj=None``) or edit a Mesostructure. ``self.form`` is the list of task boxes."""

    #: weak references to the panels made so far (tests reach the panel that a command or double-click opened)
    opened = []

    def __init__(self, obj=None, doc=None):
        MesostructureTaskPanel.opened = [r for r in MesostructureTaskPanel.opened if r() is not None]
        MesostructureTaskPanel.opened.append(weakref.ref(self))
        self.obj = obj
        self.doc = obj.Document if obj is not None else (doc or FreeCAD.ActiveDocument)
        if self.doc is None:
            Gui.doCommand("FreeCAD.newDocument()")
            self.doc = FreeCAD.ActiveDocument
        self.model = _new_model()
        #: why the panel does not show the object's properties (they are not a valid mix), "" when it does
        self.invalid_note = ""
        if obj is not None:
            self.model = self._model_of(obj)
        self.result = None
        self.running = False
        self._cancel_requested = False
        self._last_events = 0.0
        self._updating = False
        self._ran_values = None
        self.last_error = ""
        self._build()
        self._load_model()
        self.revalidate()
        if obj is not None:
            self._show_existing_result()

    def _model_of(self, obj):
        """The panel model of ``obj``'s mix; when its properties are not a valid mix (e.g. broken JSON typed in
        the property editor), of the last valid mix (``MixJSON``), and ``invalid_note`` says so."""
        proxy = obj.Proxy
        d, err = proxy.check_mix(obj) if hasattr(proxy, "check_mix") else (proxy.get_mix(obj), "")
        if err:
            last = proxy.last_valid_mix(obj) if hasattr(proxy, "last_valid_mix") else None
            if last is not None:
                d = last
                self.invalid_note = tr("The mix properties of {label} are not valid ({reason}). The panel shows "
                                       "the last valid mix; OK applies it.").format(label=obj.Label, reason=err)
            else:
                self.invalid_note = tr("The mix properties of {label} are not valid ({reason}) and there is no "
                                       "valid mix to show: the panel starts from the default mix.").format(
                                           label=obj.Label, reason=err)
            FreeCAD.Console.PrintWarning(f"MesoPack: {self.invalid_note}\n")
            if last is None:
                return _new_model()
        try:
            return PanelModel.from_mix_dict(d)
        except Exception as e:  # noqa: BLE001 - show the panel with defaults and say why
            self.invalid_note = tr("Cannot show the mix of {label} ({reason}): the panel starts from the default "
                                   "mix.").format(label=obj.Label, reason=_one_line(e))
            FreeCAD.Console.PrintWarning(f"MesoPack: {self.invalid_note}\n")
            return _new_model()

    # ------------------------------------------------------------------ building the widgets
    def _build(self):
        """The widgets: the specimen, grading and shapes pages, the run and status box, the results, the tabs;
        then their widths, tooltips and signals. ``self.form`` is the list of task boxes (run and status, mix)."""
        self.fields = {}
        self._build_specimen()
        self._build_grading()
        self._build_shapes()
        self._build_run()
        self._build_results()
        self._size_fields()
        self._build_tabs()
        self.form = [self.w_run, self.w_mix]
        self._set_tooltips()
        self._connect_signals()

    def _build_specimen(self):
        """The Specimen page: box size, boundary, fraction, gaps, N_max, dislocation, densify, seed."""
        self.w_specimen = QtWidgets.QWidget()
        self.w_specimen.setObjectName("MesoPackSpecimen")
        self.w_specimen.setWindowTitle(tr("Specimen and packing"))
        f = form_layout(self.w_specimen)
        self.size_labels = {}
        for k, label in (("size_x", tr("Length (x)")), ("size_y", tr("Width (y)")), ("size_z", tr("Height (z)"))):
            w = quantity_box(60.0, minimum=0.0)
            w.setToolTip(tr("Edge length of the specimen box"))
            self.fields[k] = w
            self.size_labels[k] = QtWidgets.QLabel(label)
            f.addRow(self.size_labels[k], w)
        self.fields["boundary"] = QtWidgets.QComboBox()
        self.fields["boundary"].addItem(tr("Inclusions inside the box"), "inside")
        self.fields["boundary"].addItem(tr("Periodic"), "periodic")
        # a cast cylinder standing on z: the length field is its diameter, the height field its height
        self.fields["boundary"].addItem(tr("Cast cylinder"), "cylinder")
        f.addRow(tr("Boundary"), self.fields["boundary"])
        vf = QtWidgets.QDoubleSpinBox()
        vf.setRange(0.0, 1.0)
        vf.setDecimals(3)
        vf.setSingleStep(0.01)
        vf.setToolTip(tr("Target volume fraction of the aggregates in the simulated size range"))
        self.fields["volume_fraction"] = vf
        f.addRow(tr("Aggregate fraction"), vf)
        self.fields["min_gap"] = quantity_box(0.1)
        self.fields["min_gap"].setToolTip(tr("Smallest distance between two aggregate surfaces"))
        f.addRow(tr("Min gap"), self.fields["min_gap"])
        self.fields["wall_gap"] = quantity_box(0.1)
        self.fields["wall_gap"].setToolTip(tr("Smallest distance between an aggregate and the box faces"))
        f.addRow(tr("Wall gap"), self.fields["wall_gap"])
        nm = QtWidgets.QSpinBox()
        nm.setRange(1, 10 ** 7)
        nm.setToolTip(tr("Attempts to place one inclusion before it is given up (N_max)"))
        self.fields["n_max"] = nm
        f.addRow(tr("N_max"), nm)
        self.fields["dislocation"] = QtWidgets.QCheckBox(tr("Dislocation"))
        self.fields["dislocation"].setToolTip(tr("Move an inclusion that does not fit to a free place nearby "
                                                 "(the paper's dislocation procedure)"))
        f.addRow("", self.fields["dislocation"])
        self.fields["densify"] = QtWidgets.QCheckBox(tr("Densify"))
        self.fields["densify"].setToolTip(tr("Refill the gaps after the first pass"))
        f.addRow("", self.fields["densify"])
        sd = QtWidgets.QSpinBox()
        sd.setRange(0, 2 ** 31 - 1)
        sd.setToolTip(tr("Random seed: the same mix and seed give the same packing"))
        self.fields["seed"] = sd
        f.addRow(tr("Seed"), sd)

    def _build_grading(self):
        """The Grading page: the curve, the sieve table with its buttons and tail, the simulated range and
        classes, the target plot and the class table."""
        self.w_grading = QtWidgets.QWidget()
        self.w_grading.setObjectName("MesoPackGrading")
        self.w_grading.setWindowTitle(tr("Grading"))
        gl = QtWidgets.QVBoxLayout(self.w_grading)
        gf = form_layout()
        gl.addLayout(gf)
        gt = QtWidgets.QComboBox()
        gt.addItem(tr("Fuller"), "fuller")
        gt.addItem(tr("Bolomey"), "bolomey")
        gt.addItem(tr("Sieve table"), "sieve")
        self.fields["grading_type"] = gt
        gf.addRow(tr("Curve"), gt)
        self.fields["dmax"] = quantity_box(16.0)
        self.fields["dmax"].setToolTip(tr("Dmax of the curve (Fuller / Bolomey)"))
        self.lbl_dmax = QtWidgets.QLabel(tr("Dmax of the curve"))
        gf.addRow(self.lbl_dmax, self.fields["dmax"])
        a = QtWidgets.QDoubleSpinBox()
        a.setRange(0.0, 99.9)
        a.setDecimals(2)
        a.setToolTip(tr("Bolomey's coefficient A (%)"))
        self.fields["a"] = a
        self.lbl_a = QtWidgets.QLabel(tr("Bolomey A"))
        gf.addRow(self.lbl_a, a)

        gl.addWidget(self._build_sieve_box())
        gl.addLayout(self._build_range())
        self.plot = GradingPlot()
        self.plot.setObjectName("target_plot")
        gl.addWidget(self.plot)
        self.class_table = readonly_table([tr("D_i [mm]"), tr("to [mm]"), tr("passing [%]"), tr("V_i [%]"),
                                            tr("V [mm³]"), tr("n")])
        self.class_table.setObjectName("class_table")
        gl.addWidget(self.class_table)

    def _build_sieve_box(self):
        """The sieve table, its buttons, the interpolation and the tail below the smallest sieve (shown for a
        sieve grading)."""
        self.sieve_box = QtWidgets.QWidget()
        sl = QtWidgets.QVBoxLayout(self.sieve_box)
        sl.setContentsMargins(0, 0, 0, 0)
        self.sieve_table = PasteTable(2, [tr("Sieve [mm]"), tr("Passing [%]")])
        self.sieve_table.setObjectName("sieve_table")
        self.sieve_table.setMinimumHeight(150)
        sl.addWidget(self.sieve_table)
        bl = QtWidgets.QGridLayout()
        self.btn_sieve_add = QtWidgets.QPushButton(tr("Add row"))
        self.btn_sieve_del = QtWidgets.QPushButton(tr("Remove row"))
        self.btn_sieve_paste = QtWidgets.QPushButton(tr("Paste"))
        self.btn_sieve_paste.setToolTip(tr("Paste rows copied from a spreadsheet (sieve, passing); Ctrl+V in "
                                           "the table does the same"))
        self.btn_sieve_csv = QtWidgets.QPushButton(tr("Import CSV..."))
        for k, b in enumerate((self.btn_sieve_add, self.btn_sieve_del, self.btn_sieve_paste, self.btn_sieve_csv)):
            bl.addWidget(b, k // 2, k % 2)
        sl.addLayout(bl)
        sf = form_layout()
        interp = QtWidgets.QComboBox()
        interp.addItem(tr("linear in d"), "linear")
        interp.addItem(tr("linear in log d"), "log")
        self.fields["interpolation"] = interp
        sf.addRow(tr("Between sieves"), interp)
        tt = QtWidgets.QComboBox()
        tt.addItem(tr("none"), "")
        tt.setToolTip(tr("How the curve goes on below the smallest sieve: not at all, or a Fuller / Bolomey "
                         "curve scaled to meet the table there"))
        tt.addItem(tr("Fuller"), "fuller")
        tt.addItem(tr("Bolomey"), "bolomey")
        self.fields["tail_type"] = tt
        sf.addRow(tr("Below the smallest sieve"), tt)
        self.fields["tail_dmax"] = quantity_box(22.4)
        sf.addRow(tr("Tail Dmax"), self.fields["tail_dmax"])
        ta = QtWidgets.QDoubleSpinBox()
        ta.setRange(0.0, 99.9)
        self.fields["tail_a"] = ta
        sf.addRow(tr("Tail A"), ta)
        sl.addLayout(sf)
        return self.sieve_box

    def _build_range(self):
        """The simulated range (dmin, up to) and the class diameters with Fill."""
        rf = form_layout()
        self.fields["dmin"] = quantity_box(8.0)
        self.fields["range_max"] = quantity_box(16.0)
        rf.addRow(tr("Simulated from (dmin)"), self.fields["dmin"])
        rf.addRow(tr("Simulated up to"), self.fields["range_max"])
        cl = QtWidgets.QHBoxLayout()
        self.fields["classes"] = QtWidgets.QLineEdit()
        self.fields["classes"].setToolTip(tr("Nominal diameters D_i in mm, separated by commas; the smallest is "
                                             "dmin; class D_i holds the volume between D_i and the next sieve"))
        self.class_step = quantity_box(2.0, minimum=0.01)
        self.class_step.setToolTip(tr("Step for Fill"))
        self.btn_fill = QtWidgets.QPushButton(tr("Fill"))
        self.btn_fill.setToolTip(tr("Classes from dmin in steps"))
        rf.addRow(tr("Classes D_i [mm]"), self.fields["classes"])
        cl.addWidget(self.class_step, 1)
        cl.addWidget(self.btn_fill)
        rf.addRow(tr("Fill in steps of"), cl)
        return rf

    def _build_shapes(self):
        """The Shapes page: the prototypes table (the paper's Table 2) and its buttons."""
        self.w_shapes = QtWidgets.QWidget()
        self.w_shapes.setObjectName("MesoPackShapes")
        self.w_shapes.setWindowTitle(tr("Shapes"))
        hl = QtWidgets.QVBoxLayout(self.w_shapes)
        hint = QtWidgets.QLabel(tr("Per class D_i (or 'all'), prototypes with axis ratios L : I : E and their "
                                   "volume shares γ (Table 2 of the paper)."))
        hint.setWordWrap(True)
        hl.addWidget(hint)
        self.shape_table = PasteTable(8, [tr("D_i"), "L", "I", "E", tr("share γ"), tr("2l [mm]"),
                                      tr("V_a,i [%]"), tr("n")], editable_cols=range(5))
        self.shape_table.setObjectName("shape_table")
        self.shape_table.horizontalHeader().setSectionResizeMode(QtWidgets.QHeaderView.ResizeToContents)
        self.shape_table.horizontalHeader().setStretchLastSection(True)
        tips = [tr("Class D_i in mm, or 'all' for every class without rows of its own"),
                tr("Longest axis L (ratio)"), tr("Intermediate axis I (ratio)"), tr("Shortest axis E (ratio)"),
                tr("Share γ of the class volume filled by this prototype (the shares of a class sum to 1)"),
                tr("Axes 2l_x × 2l_y × 2l_z in mm (2l_x = D_i)"),
                tr("V_a,i: the prototype's share of the simulated aggregate volume, in %"),
                tr("Expected number of inclusions of this prototype")]
        for j, tip in enumerate(tips):
            self.shape_table.horizontalHeaderItem(j).setToolTip(tip)
        self.shape_table.setMinimumHeight(220)
        hl.addWidget(self.shape_table)
        bl = QtWidgets.QGridLayout()
        self.btn_shape_add = QtWidgets.QPushButton(tr("Add prototype"))
        self.btn_shape_del = QtWidgets.QPushButton(tr("Remove"))
        self.btn_shape_paste = QtWidgets.QPushButton(tr("Paste"))
        for k, b in enumerate((self.btn_shape_add, self.btn_shape_del, self.btn_shape_paste)):
            bl.addWidget(b, k // 2, k % 2)
        hl.addLayout(bl)

    def _build_run(self):
        """The Run and status box: the message, Run / Cancel run, the progress bar and the result summary."""
        self.w_run = QtWidgets.QWidget()
        self.w_run.setObjectName("MesoPackRun")
        self.w_run.setWindowTitle(tr("Run and status"))
        rl = QtWidgets.QVBoxLayout(self.w_run)
        rl.setSpacing(4)
        self.status = QtWidgets.QLabel()
        self.status.setObjectName("status")
        self.status.setWordWrap(True)
        self.status.setTextInteractionFlags(QtCore.Qt.TextSelectableByMouse)
        self.warn = QtWidgets.QLabel()
        self.warn.setWordWrap(True)
        self.warn.setStyleSheet("color: #a06000;")
        rl.addWidget(self.status)
        rl.addWidget(self.warn)
        br = QtWidgets.QHBoxLayout()
        self.btn_run = QtWidgets.QPushButton(tr("Run"))
        self.btn_run.setToolTip(tr("Pack the aggregates and build the solids"))
        self.btn_cancel = QtWidgets.QPushButton(tr("Cancel run"))
        self.btn_cancel.setEnabled(False)
        br.addWidget(self.btn_run)
        br.addWidget(self.btn_cancel)
        rl.addLayout(br)
        self.progress = QtWidgets.QProgressBar()
        self.progress.setRange(0, 1000)
        self.progress.setValue(0)
        self.progress_label = QtWidgets.QLabel()
        self.progress_label.setWordWrap(True)
        rl.addWidget(self.progress)
        rl.addWidget(self.progress_label)
        self.summary = QtWidgets.QLabel()
        self.summary.setObjectName("status_summary")
        self.summary.setWordWrap(True)
        self.summary.setTextInteractionFlags(QtCore.Qt.TextSelectableByMouse)
        self.summary.setVisible(False)
        rl.addWidget(self.summary)
        # kept for callers of older versions: errors are shown by ``status``, which is at the top now
        self.status_top = QtWidgets.QLabel()
        self.status_top.setObjectName("status_top")
        self.status_top.setVisible(False)

    def _build_results(self):
        """The Results page (shown after a run; its summary is shown in the status box)."""
        self.results = ResultsWidget()
        self.results.setWindowTitle(tr("The last run: achieved grading against the target, fraction, counts"))
        self.results.setVisible(False)
        self.results.plot.setMinimumSize(180, 150)
        self.results.summary.setVisible(False)  # shown in the status box (``self.summary``)
        self.plot.setMinimumSize(180, 150)

    def _size_fields(self):
        """Minimum widths of the fields, so that they fit a narrow dock (the spin boxes' own hints are far
        too wide)."""
        for w in list(self.fields.values()) + [self.class_step]:
            if isinstance(w, QtWidgets.QAbstractSpinBox) or w.inherits("QAbstractSpinBox"):
                # the hint is as wide as the largest value allowed (1e6 mm, 2^31): far wider than needed; room
                # for "0000.00 mm", the arrows and the expression icon of a Gui::QuantitySpinBox is enough
                w.setMinimumWidth(w.fontMetrics().boundingRect("00000.00 mm").width() + 44)
            if isinstance(w, QtWidgets.QComboBox):
                w.setSizeAdjustPolicy(QtWidgets.QComboBox.AdjustToMinimumContentsLengthWithIcon)
                w.setMinimumContentsLength(8)
        self.class_step.setMinimumWidth(self.class_step.fontMetrics().boundingRect("00.00 mm").width() + 40)

    def _build_tabs(self):
        """The Mix box: one tab per page, each page scrolls inside itself."""
        self.w_mix = QtWidgets.QWidget()
        self.w_mix.setObjectName("MesoPackMix")
        self.w_mix.setWindowTitle(tr("Mix"))
        ml = QtWidgets.QVBoxLayout(self.w_mix)
        ml.setContentsMargins(0, 0, 0, 0)
        fl = QtWidgets.QHBoxLayout()
        self.btn_load_mix = QtWidgets.QPushButton(tr("Open mix..."))
        self.btn_load_mix.setObjectName("load_mix")
        self.btn_save_mix = QtWidgets.QPushButton(tr("Save mix..."))
        self.btn_save_mix.setObjectName("save_mix")
        fl.addWidget(self.btn_load_mix)
        fl.addWidget(self.btn_save_mix)
        ml.addLayout(fl)
        self.tabs = FittingTabs(self)
        self.tabs.setObjectName("MesoPackTabs")
        self.tabs.setUsesScrollButtons(True)
        self.tabs.setDocumentMode(True)
        self.tab_pages = {}
        for key, w, title in (("specimen", self.w_specimen, tr("Specimen")), ("grading", self.w_grading,
                              tr("Grading")), ("shapes", self.w_shapes, tr("Shapes")),
                              ("results", self.results, tr("Results"))):
            sa = QtWidgets.QScrollArea()
            sa.setObjectName(f"MesoPackPage_{key}")
            sa.setWidgetResizable(True)
            sa.setFrameShape(QtWidgets.QFrame.NoFrame)
            sa.setHorizontalScrollBarPolicy(QtCore.Qt.ScrollBarAsNeeded)
            sa.setWidget(w)
            self.tab_pages[key] = sa
            self.tabs.addTab(sa, title)
            self.tabs.setTabToolTip(self.tabs.count() - 1, w.windowTitle())
        self.tabs.setTabEnabled(self.tabs.indexOf(self.tab_pages["results"]), False)
        self.tabs.setMinimumHeight(260)
        ml.addWidget(self.tabs)

    def _set_tooltips(self):
        """Tooltips of the fields and buttons that have none yet; kept to restore after an error."""
        tips = {"boundary": tr("Inside: every aggregate lies wholly inside the box. Periodic: aggregates cut by a "
                               "face come back on the opposite face. Cast cylinder: a cylinder of the diameter "
                               "and height given above, standing on z, every aggregate inside"),
                "grading_type": tr("The grading curve: Fuller, Bolomey or a sieve table"),
                "interpolation": tr("How the passing is interpolated between two sieves of the table"),
                "tail_dmax": tr("Dmax of the curve below the smallest sieve"),
                "tail_a": tr("Bolomey's coefficient A (%) of the curve below the smallest sieve"),
                "dmin": tr("Smallest diameter simulated (dmin); finer material belongs to the matrix"),
                "range_max": tr("Largest diameter simulated")}
        for k, tip in tips.items():
            if not self.fields[k].toolTip():
                self.fields[k].setToolTip(tip)
        self.btn_cancel.setToolTip(tr("Stop the run; the document stays as it was before Run"))
        self.btn_sieve_add.setToolTip(tr("Add an empty row to the sieve table"))
        self.btn_sieve_del.setToolTip(tr("Remove the selected rows (the last row when none is selected)"))
        self.btn_sieve_csv.setToolTip(tr("Read the sieve table from a CSV file (sieve, passing)"))
        self.btn_shape_add.setToolTip(tr("Add a prototype row for all classes"))
        self.btn_shape_del.setToolTip(tr("Remove the selected rows (the last row when none is selected)"))
        self.btn_shape_paste.setToolTip(tr("Paste rows copied from a spreadsheet (D_i, L, I, E, share); Ctrl+V "
                                           "in the table does the same"))
        self.progress.setToolTip(tr("Progress of the run"))
        self.btn_load_mix.setToolTip(tr("Read a mix file (TOML, as in the examples folder) into the panel; the "
                                        "document changes only when you run or press OK"))
        self.btn_save_mix.setToolTip(tr("Write the mix shown in the panel to a TOML file that the panel, "
                                        "api.generate and the command line read back"))
        self.sieve_table.setToolTip(tr("Sieve sizes in mm and the passing in % (one row per sieve); paste rows "
                                       "from a spreadsheet with Ctrl+V"))
        self.shape_table.setToolTip(tr("Prototypes per class: class D_i (or 'all'), axis ratios L, I, E and the "
                                       "share of the class volume; the last three columns are computed"))
        self.class_table.setToolTip(tr("The classes of the target curve: range, passing, volume share, volume "
                                       "and expected number of inclusions"))
        self.results.table.setToolTip(tr("Per class: the expected and packed number of inclusions and volume"))
        self._tips = {k: w.toolTip() for k, w in self.fields.items()}
        self._save_tip = self.btn_save_mix.toolTip()
        # What's This (Help > What's This?, Shift+F1): the help text of every widget with a tooltip. It stays when
        # an error replaces a field's tooltip for a while
        for form in self.form:
            for w in [form] + form.findChildren(QtWidgets.QWidget):
                if w.toolTip() and not w.whatsThis():
                    w.setWhatsThis(w.toolTip())

    def _connect_signals(self):
        """Every edit revalidates; the buttons."""
        for w in self.fields.values():
            if isinstance(w, QtWidgets.QComboBox):
                w.currentIndexChanged.connect(self._changed)
            elif isinstance(w, QtWidgets.QCheckBox):
                w.toggled.connect(self._changed)
            elif isinstance(w, QtWidgets.QLineEdit):
                w.textChanged.connect(self._changed)
            elif isinstance(w, (QtWidgets.QSpinBox, QtWidgets.QDoubleSpinBox)):
                w.valueChanged.connect(self._changed)
            else:  # Gui::QuantitySpinBox
                w.editingFinished.connect(self._changed)
                le = w.findChild(QtWidgets.QLineEdit)
                if le is not None:
                    le.textChanged.connect(self._changed)
        self.sieve_table.itemChanged.connect(self._changed)
        self.sieve_table.pasted.connect(self._changed)
        self.shape_table.itemChanged.connect(self._changed)
        self.shape_table.pasted.connect(self._changed)
        self.btn_sieve_add.clicked.connect(lambda: self._add_row(self.sieve_table, ["", ""]))
        self.btn_sieve_del.clicked.connect(lambda: self._del_row(self.sieve_table))
        self.btn_sieve_paste.clicked.connect(
            lambda: self.sieve_table.paste_text(QtWidgets.QApplication.clipboard().text()))
        self.btn_sieve_csv.clicked.connect(self._import_csv_dialog)
        self.btn_shape_add.clicked.connect(lambda: self._add_row(self.shape_table, [ALL_CLASSES, "1", "1", "1", "1"]))
        self.btn_shape_del.clicked.connect(lambda: self._del_row(self.shape_table))
        self.btn_shape_paste.clicked.connect(
            lambda: self.shape_table.paste_text(QtWidgets.QApplication.clipboard().text()))
        self.btn_fill.clicked.connect(self._fill_classes)
        self.btn_run.clicked.connect(self._run_clicked)
        self.btn_load_mix.clicked.connect(self._load_mix_dialog)
        self.btn_save_mix.clicked.connect(self._save_mix_dialog)
        self.btn_cancel.clicked.connect(self.request_cancel)

    # ------------------------------------------------------------------ model <-> widgets
    def _load_model(self):
        self._updating = True
        try:
            v = self.model.values
            for k, w in self.fields.items():
                val = v[k]
                if isinstance(w, QtWidgets.QComboBox):
                    i = w.findData(val)
                    w.setCurrentIndex(max(0, i))
                elif isinstance(w, QtWidgets.QCheckBox):
                    w.setChecked(bool(val))
                elif isinstance(w, QtWidgets.QLineEdit):
                    w.setText(str(val))
                elif isinstance(w, QtWidgets.QSpinBox):
                    w.setValue(int(val))
                elif isinstance(w, QtWidgets.QDoubleSpinBox):
                    w.setValue(float(val))
                else:
                    set_qvalue(w, val)
            self.sieve_table.set_rows(self.model.sieves)
            self.shape_table.set_rows(self.model.shapes)
        finally:
            self._updating = False
        self._update_visibility()

    def _read_widgets(self):
        v = self.model.values
        for k, w in self.fields.items():
            if isinstance(w, QtWidgets.QComboBox):
                v[k] = w.currentData()
            elif isinstance(w, QtWidgets.QCheckBox):
                v[k] = w.isChecked()
            elif isinstance(w, QtWidgets.QLineEdit):
                v[k] = w.text()
            elif isinstance(w, (QtWidgets.QSpinBox, QtWidgets.QDoubleSpinBox)):
                v[k] = w.value()
            else:
                v[k] = qvalue(w)
        self.model.sieves = self.sieve_table.rows()
        self.model.shapes = self.shape_table.rows()

    def set_values(self, **values):
        """Set scalar fields programmatically (as if typed), e.g. ``set_values(volume_fraction=0.25)``."""
        for k, val in values.items():
            if k not in self.fields:
                raise KeyError(k)
            self.model.values[k] = val
        self._read_tables_only()
        self._load_model()
        self.revalidate()

    def set_sieves(self, rows):
        self._read_widgets()
        self.model.sieves = [[str(c) for c in r] for r in rows]
        self._load_model()
        self.revalidate()

    def set_shapes(self, rows):
        self._read_widgets()
        self.model.shapes = [[str(c) for c in r] for r in rows]
        self._load_model()
        self.revalidate()

    def set_mix_dict(self, d):
        self.model = PanelModel.from_mix_dict(d)
        self._load_model()
        self.revalidate()

    @classmethod
    def shown(cls):
        """The panel currently shown in the task view (None when there is none)."""
        for r in reversed(cls.opened):
            p = r()
            try:
                if p is not None and is_alive(p.w_run) and p.w_run.isVisible():
                    return p
            except RuntimeError:
                continue
        return None

    def _read_tables_only(self):
        self.model.sieves = self.sieve_table.rows()
        self.model.shapes = self.shape_table.rows()

    def _update_visibility(self):
        cyl = self.fields["boundary"].currentData() == "cylinder"
        self.size_labels["size_x"].setText(tr("Diameter") if cyl else tr("Length (x)"))
        self.size_labels["size_z"].setText(tr("Height") if cyl else tr("Height (z)"))
        self.fields["size_y"].setEnabled(not cyl)  # (a cylinder's width is its diameter)
        t = self.fields["grading_type"].currentData()
        self.fields["dmax"].setVisible(t in ("fuller", "bolomey"))
        self.lbl_dmax.setVisible(t in ("fuller", "bolomey"))
        self.fields["a"].setVisible(t == "bolomey")
        self.lbl_a.setVisible(t == "bolomey")
        self.sieve_box.setVisible(t == "sieve")
        tail = self.fields["tail_type"].currentData()
        self.fields["tail_dmax"].setEnabled(tail in ("fuller", "bolomey"))
        self.fields["tail_a"].setEnabled(tail == "bolomey")

    def _changed(self, *_args):
        if self._updating:
            return
        self._update_visibility()
        self.revalidate()

    def _add_row(self, table, cells):
        table.blockSignals(True)
        i = table.rowCount()
        table.insertRow(i)
        for c, text in enumerate(cells):
            table.setItem(i, c, QtWidgets.QTableWidgetItem(text))
        table.blockSignals(False)
        self.revalidate()

    def _del_row(self, table):
        rows = sorted({ix.row() for ix in table.selectedIndexes()} or
                      ({table.currentRow()} if table.currentRow() >= 0 else set()), reverse=True)
        if not rows and table.rowCount():
            rows = [table.rowCount() - 1]
        for r in rows:
            table.removeRow(r)
        self.revalidate()

    def _fill_classes(self):
        self._read_widgets()
        self.model.fill_classes(qvalue(self.class_step))
        self._load_model()
        self.revalidate()

    def import_csv(self, path):
        """Read a sieve table from a CSV file (sieve, passing); returns the number of rows or raises OSError."""
        with open(path, "r", encoding="utf-8-sig") as f:
            rows = parse_table_text(f.read(), 2)
        if not rows:
            self._set_status(tr("No rows of numbers found in {file}.").format(file=os.path.basename(path)),
                             error=True)
            return 0
        self.fields["grading_type"].setCurrentIndex(self.fields["grading_type"].findData("sieve"))
        self.sieve_table.set_rows(rows)
        self._changed()
        return len(rows)

    def _import_csv_dialog(self):
        path, _filt = QtWidgets.QFileDialog.getOpenFileName(
            None, tr("Import a sieve table"), "", tr("CSV files (*.csv *.txt);;All files (*)"))
        if path:
            try:
                self.import_csv(path)
            except (OSError, UnicodeDecodeError) as e:
                self._set_status(tr("Cannot read {file}: {reason}").format(file=path, reason=e), error=True)

    # ------------------------------------------------------------------ mix files (TOML)
    def load_mix_file(self, path):
        """Show the mix of the TOML file ``path`` in the panel (the document is not changed). Returns True when
        it was read; otherwise the reason is shown in the status box and the panel keeps its values."""
        from freecad.mesopack.core import MixError, load_mix
        try:
            mix = load_mix(path)
        except MixError as e:
            self._set_status(tr("Cannot open the mix file: {reason}").format(reason=_one_line(e)), error=True)
            return False
        self.set_mix_dict(mix.to_dict())
        if self.validation.ok:
            self._set_status(tr("Read the mix of {file}. Press Run to pack, or OK to pack and close.").format(
                file=os.path.basename(path)))
        return True

    def save_mix_file(self, path):
        """Write the panel's mix to ``path`` as TOML (read back by ``core.load_mix``). Returns True when written;
        an invalid mix is not written (the reason is in the status box)."""
        res = self.revalidate()
        if not res.ok:
            self._set_status(tr("The mix is not valid, so it was not saved: {reason}").format(reason=res.message),
                             error=True)
            return False
        d = res.mix.to_dict()
        header = tr("MesoPack mix, saved from the task panel.") + "\n" + \
            tr("Read it with freecad.mesopack.core.load_mix or api.generate, or open it in the task panel.")
        try:
            panel_model.save_mix_toml(d, path, header=header)
        except (OSError, ValueError) as e:
            self._set_status(tr("Cannot save the mix to {file}: {reason}").format(file=path, reason=_one_line(e)),
                             error=True)
            return False
        self._set_status(tr("Saved the mix to {file}.").format(file=os.path.basename(path)))
        return True

    def _mix_file_dir(self):
        fn = getattr(self.doc, "FileName", "") if self.doc is not None else ""
        return os.path.dirname(fn) if fn else ""

    def _load_mix_dialog(self):
        path, _filt = QtWidgets.QFileDialog.getOpenFileName(
            None, tr("Open a mix file"), self._mix_file_dir(), tr("Mix files (*.toml);;All files (*)"))
        if path:
            self.load_mix_file(path)

    def _save_mix_dialog(self):
        if not self.revalidate().ok:
            return
        path, _filt = QtWidgets.QFileDialog.getSaveFileName(
            None, tr("Save the mix"), self._mix_file_dir(), tr("Mix files (*.toml);;All files (*)"))
        if path:
            if not os.path.splitext(path)[1]:
                path += ".toml"
            self.save_mix_file(path)

    # ------------------------------------------------------------------ validation display
    def revalidate(self):
        """Copy the widgets into the model, validate, mark what is wrong. Returns the ValidationResult."""
        self._read_widgets()
        try:
            res = self.model.validate()
        except Exception as e:  # noqa: BLE001 - never a traceback in the report view for a bad value
            res = panel_model.ValidationResult(None, f"{type(e).__name__}: {e}")
        self.validation = res
        self._mark_cells(res)
        marked = self._marked = self._marked_fields(res)
        for k, w in self.fields.items():
            w.setStyleSheet(_error_style(w) if k in marked else "")
            w.setToolTip(res.message if k in marked else self._tips.get(k, ""))
        self.shape_table.setStyleSheet(FIELD_ERROR_STYLE if "shapes" in res.fields else "")
        self.sieve_table.setStyleSheet(FIELD_ERROR_STYLE if "sieves" in res.fields else "")
        if res.ok:
            if self.running:
                hint = ""
            elif self.obj is not None and self._ran_values is None and not self._needs_run():
                hint = tr("Ready. The stored packing is of this mix: OK closes without packing; Run packs again.")
            else:
                hint = tr("Ready. Press Run to pack, or OK to pack and close.")
            self._set_status(hint or tr("Ready."))
        else:
            self._set_status(res.message, error=True)
        warnings = ([self.invalid_note] if self.invalid_note else []) + list(res.warnings)
        self.warn.setText("\n".join(warnings))
        self.warn.setVisible(bool(warnings))
        self._update_preview(res)
        self._update_buttons()
        return res

    def _marked_fields(self, res):
        """The fields to frame for ``res``: only the edge(s) that are too small for "specimen size ... is smaller
        than ...", the classes (not the range) for a class outside the range, both range ends for the range."""
        marked = set(res.fields)
        if "lies outside the size range" in res.message:
            marked.discard("dmin")
            marked.add("classes")
        if "size_x" in marked:
            marked.discard("size_x")
            keys = ("size_x", "size_y", "size_z")
            sizes = {k: float(self.model.values.get(k, 0.0) or 0.0) for k in keys}
            if res.message.startswith("specimen size"):
                lo = min(sizes.values())
                marked |= {k for k in keys if sizes[k] <= lo + 1e-9}
            else:
                marked |= set(keys)
        if "dmin" in marked:
            marked.add("range_max")
        return marked

    def marked_fields(self):
        """The keys of the fields marked invalid now (for tests)."""
        return set(getattr(self, "_marked", ()))

    def _mark_cells(self, res):
        bad = {}
        for c in res.cells:
            bad.setdefault((c.table, c.row, c.col), []).append(c.reason)
        for name, table in (("sieves", self.sieve_table), ("shapes", self.shape_table)):
            table.blockSignals(True)
            for i in range(table.rowCount()):
                for j in sorted(table.editable_cols):
                    it = table.item(i, j)
                    if it is None:
                        it = QtWidgets.QTableWidgetItem("")
                        table.setItem(i, j, it)
                    reasons = bad.get((name, i, j))
                    if reasons:
                        it.setBackground(QtGui.QBrush(INVALID_BG))
                        it.setToolTip("; ".join(dict.fromkeys(reasons)))
                    else:
                        it.setBackground(QtGui.QBrush())
                        it.setToolTip("")
            table.blockSignals(False)

    def invalid_cells(self):
        """{(table, row, col): reason} of the cells marked invalid (for tests)."""
        return {(c.table, c.row, c.col): c.reason for c in self.validation.cells}

    def _set_status(self, text, error=False):
        """The reason shown in the status box at the top of the panel (above Run / Cancel and the progress)."""
        self.status.setText(text)
        self.status.setStyleSheet("color: #c02020; font-weight: bold;" if error else "")
        self.status_top.setText(text if error else "")

    def _set_results_visible(self, visible):
        """Show or hide the Results tab (made current when shown) and the summary in the status box."""
        self.results.setVisible(visible)
        i = self.tabs.indexOf(self.tab_pages["results"])
        self.tabs.setTabEnabled(i, visible)
        if visible:
            self.tabs.setCurrentIndex(i)
            self.summary.setText(self.results.summary.text())
        elif self.tabs.currentIndex() == i:
            self.tabs.setCurrentIndex(0)
        self.summary.setVisible(visible)

    def _set_editable(self, editable):
        """The mix cannot be edited while a run uses it."""
        for w in (self.w_specimen, self.w_grading, self.w_shapes):
            w.setEnabled(editable)

    def _update_preview(self, res):
        mix = res.mix
        counts = True
        if mix is None:
            mix = self.model.grading_preview()
            counts = False
        if mix is None:
            self.plot.set_data([], message=tr("No curve: {reason}").format(reason=res.message))
            fill_readonly(self.class_table, [])
            self._fill_shape_info(None)
            return
        try:
            self.plot.set_data(
                [Series(tr("grading curve"), dense_raw(mix), "#909090", "dash", 1.5),
                 Series(tr("target in the simulated range"), dense_target(mix), "#1f5fbf", "line")],
                ticks=sorted(set(mix.classes) | {mix.dmax}), shade=(mix.dmin, mix.dmax),
                title=tr("Target grading curve"))
            targets = mix.class_targets()
            rows = []
            for t in targets:
                n = sum(p["count"] for p in t["prototypes"])
                rows.append([f"{t['sieve']:g}", f"{t['upper']:g}", f"{float(mix.grading.passing(t['sieve'])):.2f}",
                             f"{100.0 * t['share']:.2f}", f"{t['target_volume']:.0f}", str(n) if counts else "–"])
            fill_readonly(self.class_table, rows)
            self._fill_shape_info(mix if counts else None)
        except Exception as e:  # noqa: BLE001
            self.plot.set_data([], message=str(e))

    def _fill_shape_info(self, mix):
        """The computed columns of the shapes table: 2l_x x 2l_y x 2l_z, V_a,i (% of the aggregate volume) and
        the expected count of each prototype row (summed over the classes an 'all' row applies to)."""
        t = self.shape_table
        t.blockSignals(True)
        try:
            targets = {tg["sieve"]: tg for tg in mix.class_targets()} if mix is not None else {}
            total = sum(tg["target_volume"] for tg in targets.values())
            explicit = set()
            for r in self.model.shapes:
                x = panel_model.parse_number(r[0])
                if x is not None:
                    explicit.add(round(x, 9))
            rows = t.rows()
            for i in range(t.rowCount()):
                for j in (5, 6, 7):
                    t.set_readonly(i, j, "")
                if mix is None or i >= len(rows):
                    continue
                c = panel_model.parse_number(rows[i][0])
                if c is not None:
                    applies = [s for s in targets if abs(s - c) < 1e-9]
                else:
                    applies = [s for s in targets if round(s, 9) not in explicit]
                ratios = sorted([panel_model.parse_number(x) or 0.0 for x in rows[i][1:4]], reverse=True)
                n, va, dims = 0, 0.0, ""
                for s in applies:
                    for p in targets[s]["prototypes"]:
                        if [round(x, 9) for x in p["ratios"]] == [round(x, 9) for x in ratios]:
                            n += p["count"]
                            va += p["target_volume"]
                            dims = "×".join(f"{2 * x:.3g}" for x in p["semi_axes"])
                            break
                if len(applies) > 1 and ratios[0] > 0:
                    dims = "D_i × " + ":".join(f"{x / ratios[0]:.3g}" for x in ratios)
                t.set_readonly(i, 5, dims)
                t.set_readonly(i, 6, f"{100.0 * va / total:.3f}" if total > 0 else "")
                t.set_readonly(i, 7, str(n))
        finally:
            t.blockSignals(False)

    # ------------------------------------------------------------------ OK button of the task dialog
    def _dialog_buttons(self):
        """(ok, cancel) QPushButtons of the task dialog showing this panel, (None, None) when not shown.

        Found as the push buttons of the task panel that are not in our forms (PySide2 in FreeCAD 0.20 gives a
        dead wrapper for the task view's QDialogButtonBox itself, but live ones for its buttons)."""
        ok_texts = {"OK", QtCore.QCoreApplication.translate("QPlatformTheme", "OK"),
                    QtCore.QCoreApplication.translate("QDialogButtonBox", "OK")}
        w = self.w_run
        seen = 0
        chain = []
        while w is not None and seen < 8:
            chain.append(w)
            if w.metaObject().className() in ("Gui::TaskView::TaskView", "Gui::TaskView::TaskPanel"):
                ok = cancel = None
                buttons = []
                for pb in w.findChildren(QtWidgets.QPushButton):
                    try:
                        if any(f.isAncestorOf(pb) for f in self.form):
                            continue  # one of ours
                        buttons.append(pb)
                        if pb.text().replace("&", "") in ok_texts:
                            ok = pb
                    except RuntimeError:
                        continue
                if buttons:
                    if ok is None:
                        ok = buttons[0]
                    cancel = next((b for b in buttons if b is not ok), None)
                    # keep the wrappers of the task panel and its buttons alive: when a parent's wrapper goes
                    # away, shiboken marks the wrappers found through it as deleted
                    self._task_widgets = (chain, buttons)
                    return ok, cancel
            w = w.parentWidget()
            seen += 1
        return None, None

    def _update_buttons(self):
        ok = self.validation.ok and not self.running
        self.btn_run.setEnabled(ok)
        self.btn_cancel.setEnabled(self.running)
        self.btn_save_mix.setEnabled(ok)
        self.btn_save_mix.setToolTip(self._save_tip if ok else self.validation.message or self._save_tip)
        self.btn_load_mix.setEnabled(not self.running)
        b, c = self._dialog_buttons()
        try:
            if b is not None:
                b.setEnabled(ok)
                b.setToolTip("" if ok else self.validation.message)
            if c is not None:
                c.setEnabled(not self.running)
        except RuntimeError:
            pass

    def ok_enabled(self):
        """Whether the task dialog's OK button is enabled (the validation result when not shown)."""
        b, _c = self._dialog_buttons()
        return bool(b.isEnabled()) if b is not None else self.validation.ok

    # ------------------------------------------------------------------ FreeCAD task dialog interface
    def getStandardButtons(self):  # noqa: N802 - FreeCAD
        return flags(QtWidgets.QDialogButtonBox.Ok, QtWidgets.QDialogButtonBox.Cancel)

    def isAllowedAlterDocument(self):  # noqa: N802 - FreeCAD
        return True

    def isAllowedAlterView(self):  # noqa: N802 - FreeCAD
        return True

    def isAllowedAlterSelection(self):  # noqa: N802 - FreeCAD
        return True

    def accept(self):
        """OK: run when the values changed since the last run (or never ran), then close."""
        if self.running:
            return False
        res = self.revalidate()
        if not res.ok:
            return False
        if self._needs_run():
            if not self.run():
                return False
        elif self._mix_differs():
            self._apply_mix_only()
        self._close()
        return True

    def reject(self):
        if self.running:
            self.request_cancel()
            return False
        self._close()
        return True

    def _close(self):
        gdoc = Gui.getDocument(self.doc.Name) if self.doc is not None else None
        try:
            if gdoc is not None and gdoc.getInEdit() is not None:
                gdoc.resetEdit()
        except Exception:  # noqa: BLE001
            pass
        if Gui.Control.activeDialog():
            Gui.Control.closeDialog()

    # ------------------------------------------------------------------ running
    def _needs_run(self):
        if self._ran_values is None:
            if self.obj is None:
                return True
            try:
                if self._packed_mix() == self.validation.mix.to_dict():
                    return False  # the stored packing is of this mix (at most the properties need it back)
                return self.validation.mix.to_dict() != self.obj.Proxy.get_mix(self.obj) or not self._has_result()
            except Exception:  # noqa: BLE001
                return True
        return self.validation.mix.to_dict() != self._ran_values

    def _packed_mix(self):
        """The mix the object's stored packing was made with (None without a packing and its outputs)."""
        import json
        obj = self.obj
        if obj is None or not self._has_result() or not list(getattr(obj, "Group", []) or []):
            return None
        try:
            return json.loads(getattr(obj, "PackedMix", "") or "null")
        except ValueError:
            return None

    def _mix_differs(self):
        if self.obj is None:
            return False
        try:
            d, err = self.obj.Proxy.check_mix(self.obj)
        except Exception:  # noqa: BLE001
            return True
        return bool(err) or d != self.validation.mix.to_dict()

    def _apply_mix_only(self):
        """OK with the mix of the stored packing while the properties say something else (e.g. broken JSON):
        set the properties back to it, one undo step, recorded; no re-pack."""
        from . import runner
        doc, obj = self.doc, self.obj
        doc.openTransaction("MesoPack: set the mix")
        try:
            runner.record("import FreeCAD")
            runner.record(f"obj = {runner.obj_ref(obj)}")
            runner.record(f"obj.Proxy.set_mix(obj, {mix_to_source(self.validation.mix.to_dict())})")
        except Exception as e:  # noqa: BLE001
            doc.abortTransaction()
            FreeCAD.Console.PrintError(f"MesoPack: {runner.one_line(e)}\n")
            return False
        doc.commitTransaction()
        doc.recompute()
        self.invalid_note = ""
        return True

    def _has_result(self):
        return bool(getattr(self.obj, "Packing", "")) if self.obj is not None else False

    def request_cancel(self):
        self._cancel_requested = True
        self.progress_label.setText(tr("Cancelling..."))

    def _progress(self, done, message=""):
        """The run's progress callback. The bar never goes back during a run: the packer reports the
        take-and-place pass against the target volume (it may end at 64-70 % of the run) and then starts the
        compaction lower (at 35 %); the bar waits there instead of dropping back."""
        try:
            value = int(round(1000 * max(0.0, min(1.0, float(done)))))
            if self.running:
                value = max(value, self.progress.value())
            self.progress.setValue(value)
        except (TypeError, ValueError):
            pass
        if message:
            self.progress_label.setText(str(message))
        QtWidgets.QApplication.processEvents()
        if self.cancel_hook is not None:
            self.cancel_hook(done, message)

    def _cancel(self):
        """Polled by the packer: keep the GUI responsive (at most every 50 ms) and report a Cancel click."""
        now = time.monotonic()
        if now - self._last_events > 0.05:
            self._last_events = now
            QtWidgets.QApplication.processEvents()
        return self._cancel_requested

    cancel_hook = None  # tests: called from the progress callback (e.g. to request a cancel mid-run)

    def _run_clicked(self):
        self.run()

    def run(self):
        """Create or update the object and run it (pack + build). Returns True on success.

        On cancel or error the document is left as it was before this call and the reason is shown (one line,
        no traceback)."""
        from . import runner
        res = self.revalidate()
        if not res.ok or self.running:
            return False
        mix_d = res.mix.to_dict()
        doc = self.doc
        before_names = {o.Name for o in doc.Objects}
        created = False
        self.running = True
        self._cancel_requested = False
        self.last_error = ""
        self._update_buttons()
        self.progress.setValue(0)
        self.progress_label.setText(tr("Packing..."))
        self._set_status(tr("Running: the mix is locked until the run ends. Cancel run stops it and leaves the "
                            "document as it was."))
        self.result = None
        self._set_results_visible(False)
        self._set_editable(False)
        t0 = time.monotonic()
        try:
            src = mix_to_source(mix_d)
            if self.obj is None:
                runner.record("import FreeCAD")
                runner.record("from freecad.mesopack.objects.mesostructure import make_mesostructure")
                runner.record(f"mix = {src}")
                runner.record(f"obj = make_mesostructure(FreeCAD.getDocument({doc.Name!r}), mix, "
                              f"'Mesostructure', seed={int(mix_d['packing']['seed'])})")
                import __main__
                self.obj = __main__.obj
                created = True
                runner.run_recorded(self.obj, self._progress, self._cancel)
            else:
                runner.run_recorded(self.obj, self._progress, self._cancel, mix=mix_d, mix_source=src)
        except BaseException as e:  # cancel, MixError, geometry errors: shown, never a traceback
            if created:
                self._remove_created(before_names)
            self.running = False
            self._set_editable(True)
            cancelled = runner.is_cancel(e) or self._cancel_requested
            self.last_error = tr("Cancelled: the document is unchanged.") if cancelled else \
                tr("The run failed, the document is unchanged: {reason}").format(reason=runner.one_line(e))
            self.progress.setValue(0)
            self.progress_label.setText("")
            self._update_buttons()
            self._set_status(self.last_error, error=not cancelled)
            self._show_existing_result()  # the previous result is still the document's
            if not cancelled:
                FreeCAD.Console.PrintError(f"MesoPack: {runner.one_line(e)}\n")
            if isinstance(e, (KeyboardInterrupt, SystemExit)):
                raise
            return False
        self.running = False
        self.invalid_note = ""
        self._set_editable(True)
        self._ran_values = mix_d
        self.progress.setValue(1000)
        self.progress_label.setText(tr("Done."))
        self._update_buttons()
        self._set_status(tr("Done. OK closes the panel; change values and Run again to repack."))
        self._show_existing_result()
        self._report_summary(time.monotonic() - t0)
        try:
            from . import view
            view.style_mesostructure(self.obj)
            if created:
                view.fit_view(doc)
        except Exception as e:  # noqa: BLE001
            FreeCAD.Console.PrintWarning(f"MesoPack: cannot colour the aggregates: {runner.one_line(e)}\n")
        return True

    def _report_summary(self, seconds):
        """One line in the Report view after a run: the fraction reached against the target, the inclusions
        and the time."""
        g = self.result
        if not g or self.obj is None:
            return
        FreeCAD.Console.PrintMessage(
            tr("MesoPack: {label} packed: fraction {fraction:.4f} of the target {target:.4f}, {count} inclusions, "
               "{seconds:.1f} s.").format(label=self.obj.Label, fraction=g["fraction"], target=g["target_fraction"],
                                          count=g["count"], seconds=seconds) + "\n")

    def _remove_created(self, before_names):
        """Remove what this panel created for a run that did not succeed (recorded, so the macro stays true)."""
        from . import runner
        doc = self.doc
        try:
            new = [o.Name for o in doc.Objects if o.Name not in before_names]
            # parents first: removing a parent may remove its children with it
            if self.obj is not None and self.obj.Name in new:
                new.remove(self.obj.Name)
                new.insert(0, self.obj.Name)
            for name in new:
                if doc.getObject(name) is not None:
                    runner.record(f"FreeCAD.getDocument({doc.Name!r}).removeObject({name!r})")
        except Exception as e:  # noqa: BLE001
            FreeCAD.Console.PrintError(f"MesoPack: could not remove the new objects: {runner.one_line(e)}\n")
        self.obj = None

    def _show_existing_result(self):
        if self.obj is None:
            return
        text = getattr(self.obj, "Packing", "") or ""
        if not text:
            return
        try:
            from freecad.mesopack.core import Mesostructure, mix_from_dict
            meso = Mesostructure.from_json(text)
            mix = mix_from_dict(self._packed_mix() or self.obj.Proxy.get_mix(self.obj))
            self.result = self.results.show_result(mix, meso)
            self._set_results_visible(True)
        except Exception as e:  # noqa: BLE001
            self._set_results_visible(False)
            FreeCAD.Console.PrintWarning(f"MesoPack: cannot show the packing result: {_one_line(e)}\n")


