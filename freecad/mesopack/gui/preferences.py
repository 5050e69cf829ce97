"""MesoPack's preference page (Edit > Preferences > MesoPack) and the one function that reads its values.

The values live in ``User parameter:BaseApp/Preferences/Mod/MesoPack`` (FreeCAD's parameter tree, saved in
``user.cfg``). :func:`defaults` reads them, checked, falling back to the built-in value of any that is missing or
invalid; the GUI code takes its defaults from it:

* ``class_colors``: the colours of the aggregate classes, largest class first (:func:`.view.class_colors`);
* ``matrix`` / ``aggregate`` ({"E": MPa, "nu": ...}) and ``mesh_size`` ("coarse" | "default" | "fine"): what the
  *Create FEM analysis* command passes to ``api.make_fem_analysis`` (recorded in the macro with the values, so a
  replay headless makes the same analysis);
* ``auto_repack`` (``AutoRepackMaxInclusions``, read by :func:`.runner.auto_repack_limit`);
* ``min_gap`` (mm): the minimum gap offered for a new mix;
* ``elastic_engine`` (``ElasticEngine``): the solver of the *Elastic analysis* command, "auto" (MesoPack's own:
  PETSc's MUMPS or multigrid, else scipy; the same system and numbers as CalculiX, several times faster) or
  "calculix" (FEM's own solver, the reference); recorded in the macro line;
* ``wrap_fem`` (``WrapFemTools``, read by :mod:`freecad.mesopack.fem.patches`): MesoPack's wrappers of FEM's Gmsh
  tools for MesoPack mesh objects (fast references, the repair and the report); off: FreeCAD's own Gmsh tools,
  unchanged (applied at once, and at every start).

Headless code (``api``, the document objects) never reads preferences: scripts give the same results everywhere.

:func:`register` adds the page (``FreeCADGui.addPreferencePage``); ``view_providers.register`` calls it at
start-up (``InitGui.py`` imports that module), so the page is there before the workbench is first activated.
"""

import FreeCAD

from .qt import QT_TRANSLATE_NOOP, QtGui, QtWidgets, translate

__all__ = ["PARAMS", "defaults", "builtin_defaults", "save", "reset", "PreferencePage", "register",
           "fem_analysis_kwargs", "class_colors", "MATRIX_DEFAULT", "AGGREGATE_DEFAULT"]

PARAMS = "User parameter:BaseApp/Preferences/Mod/MesoPack"
MESH_SIZES = (QT_TRANSLATE_NOOP("MesoPack", "coarse"), QT_TRANSLATE_NOOP("MesoPack", "default"),
              QT_TRANSLATE_NOOP("MesoPack", "fine"))
GROUP = QT_TRANSLATE_NOOP("QObject", "MesoPack")
#: the Elastic analysis command's solvers: (``api.solve_elastic``'s engine, text)
ELASTIC_ENGINES = (("auto", QT_TRANSLATE_NOOP("MesoPack", "MesoPack's solver (PETSc MUMPS or multigrid, else scipy)")),
                   ("calculix", QT_TRANSLATE_NOOP("MesoPack", "CalculiX (FEM's own solver, the reference)")))


#: the FEM layer's material cards (``fem.analysis.DEFAULT_MORTAR`` / ``DEFAULT_AGGREGATE``; a GUI test checks they
#: agree), here so that reading a preference never imports the FEM workbench (1-2 s, inside a run's write phase)
MATRIX_DEFAULT = {"E": 25000.0, "nu": 0.2}
AGGREGATE_DEFAULT = {"E": 60000.0, "nu": 0.25}


def builtin_defaults():
    """The values without any preference set (the FEM layer's material cards, view.CLASS_COLORS, ...)."""
    from . import runner, view
    return {"matrix": dict(MATRIX_DEFAULT), "aggregate": dict(AGGREGATE_DEFAULT),
            "mesh_size": "default", "min_gap": 0.1, "class_colors": list(view.CLASS_COLORS),
            "auto_repack": int(runner.AUTO_REPACK_DEFAULT), "wrap_fem": True, "elastic_engine": "auto"}


def class_colors():
    """The class colours alone (what the view reads after every build: nothing else is read or imported)."""
    from . import view
    return _parse_colors(FreeCAD.ParamGet(PARAMS).GetString("ClassColors", "")) or list(view.CLASS_COLORS)


def _valid_material(e, nu):
    return e > 0 and e < 1e9 and -1.0 < nu < 0.5


def _parse_colors(text):
    """["#rrggbb", ...] from a comma/space separated list; None when any is not a colour or the list is empty."""
    items = [t for t in str(text).replace(";", ",").replace(" ", ",").split(",") if t]
    out = []
    for t in items:
        c = QtGui.QColor(t)
        if not c.isValid():
            return None
        out.append(c.name())
    return out or None


def defaults():
    """The preference values, checked (a missing or invalid one: its built-in value). See the module docstring."""
    p = FreeCAD.ParamGet(PARAMS)
    b = builtin_defaults()
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in b.items()}
    for key, prefix in (("matrix", "Matrix"), ("aggregate", "Aggregate")):
        e = p.GetFloat(prefix + "E", b[key]["E"])
        nu = p.GetFloat(prefix + "Nu", b[key]["nu"])
        if _valid_material(e, nu):
            out[key] = {"E": float(e), "nu": float(nu)}
    size = p.GetString("MeshSize", b["mesh_size"])
    if size in MESH_SIZES:
        out["mesh_size"] = size
    gap = p.GetFloat("MinGap", b["min_gap"])
    if 0.0 <= gap < 1e3:
        out["min_gap"] = float(gap)
    colors = _parse_colors(p.GetString("ClassColors", ""))
    if colors:
        out["class_colors"] = colors
    n = p.GetInt("AutoRepackMaxInclusions", b["auto_repack"])
    if n >= 0:
        out["auto_repack"] = int(n)
    out["wrap_fem"] = bool(p.GetBool("WrapFemTools", b["wrap_fem"]))
    engine = p.GetString("ElasticEngine", b["elastic_engine"])
    if engine in dict(ELASTIC_ENGINES):
        out["elastic_engine"] = engine
    return out


def save(values):
    """Store ``values`` (keys as :func:`defaults` returns; missing keys are left as they are). Raises ValueError
    naming the first invalid value (nothing is stored then)."""
    p = FreeCAD.ParamGet(PARAMS)
    todo = []
    for key, prefix in ((QT_TRANSLATE_NOOP("MesoPack", "matrix"), "Matrix"),
                        (QT_TRANSLATE_NOOP("MesoPack", "aggregate"), "Aggregate")):
        if key in values:
            e, nu = float(values[key]["E"]), float(values[key]["nu"])
            if not _valid_material(e, nu):
                raise ValueError(translate("{what} material: E must be > 0 MPa and -1 < nu < 0.5").format(
                    what=translate(key)))
            todo += [(p.SetFloat, prefix + "E", e), (p.SetFloat, prefix + "Nu", nu)]
    if "mesh_size" in values:
        if values["mesh_size"] not in MESH_SIZES:
            raise ValueError(translate("mesh size must be coarse, default or fine"))
        todo.append((p.SetString, "MeshSize", str(values["mesh_size"])))
    if "min_gap" in values:
        gap = float(values["min_gap"])
        if not 0.0 <= gap < 1e3:
            raise ValueError(translate("the minimum gap must be at least 0 mm"))
        todo.append((p.SetFloat, "MinGap", gap))
    if "class_colors" in values:
        cols = values["class_colors"]
        cols = _parse_colors(cols if isinstance(cols, str) else ",".join(cols))
        if not cols:
            raise ValueError(translate("class colours: a comma-separated list of colours (#rrggbb or names)"))
        todo.append((p.SetString, "ClassColors", ",".join(cols)))
    if "auto_repack" in values:
        n = int(values["auto_repack"])
        if n < 0:
            raise ValueError(translate("the automatic re-pack limit must be at least 0"))
        todo.append((p.SetInt, "AutoRepackMaxInclusions", n))
    if "wrap_fem" in values:
        todo.append((p.SetBool, "WrapFemTools", bool(values["wrap_fem"])))
    if "elastic_engine" in values:
        if values["elastic_engine"] not in dict(ELASTIC_ENGINES):
            raise ValueError(translate("the elastic solver must be auto or calculix"))
        todo.append((p.SetString, "ElasticEngine", str(values["elastic_engine"])))
    for setter, name, value in todo:
        setter(name, value)
    if "wrap_fem" in values:
        _apply_wrap_fem()


def _apply_wrap_fem():
    """Put FEM's Gmsh tools' wrappers in place or take them out, as the preference now says."""
    import sys
    if "femmesh.gmshtools" not in sys.modules:
        return  # FEM's import puts them in place or not (the preference is read then)
    from ..fem import patches
    if patches.enabled():
        patches.install()
    else:
        patches.uninstall()


def reset():
    """Remove every MesoPack preference (back to the built-in values)."""
    p = FreeCAD.ParamGet(PARAMS)
    for rm, name in ((p.RemFloat, "MatrixE"), (p.RemFloat, "MatrixNu"), (p.RemFloat, "AggregateE"),
                     (p.RemFloat, "AggregateNu"), (p.RemString, "MeshSize"), (p.RemFloat, "MinGap"),
                     (p.RemString, "ClassColors"), (p.RemInt, "AutoRepackMaxInclusions"),
                     (p.RemBool, "WrapFemTools"), (p.RemString, "ElasticEngine")):
        rm(name)


# ------------------------------------------------------------------------------------------------ the page
def _spin(lo, hi, decimals, step, suffix, tip):
    w = QtWidgets.QDoubleSpinBox()
    w.setRange(lo, hi)
    w.setDecimals(decimals)
    w.setSingleStep(step)
    if suffix:
        w.setSuffix(suffix)
    w.setToolTip(tip)
    w.setWhatsThis(tip)
    return w


class PreferencePage:
    """The page FreeCAD shows under Edit > Preferences > MesoPack (``form``, ``loadSettings``, ``saveSettings``)."""

    def __init__(self, parent=None):
        f = QtWidgets.QWidget(parent)
        f.setObjectName("MesoPackPreferences")
        f.setWindowTitle(translate("General"))
        lay = QtWidgets.QVBoxLayout(f)
        mat = QtWidgets.QGroupBox(translate("Materials of a new FEM analysis"))
        g = QtWidgets.QFormLayout(mat)
        self.matrix_e = _spin(1.0, 1e7, 0, 1000.0, " MPa", translate("Young's modulus of the matrix (mortar)"))
        self.matrix_nu = _spin(-0.99, 0.49, 3, 0.01, "", translate("Poisson's ratio of the matrix (mortar)"))
        self.agg_e = _spin(1.0, 1e7, 0, 1000.0, " MPa", translate("Young's modulus of the aggregates"))
        self.agg_nu = _spin(-0.99, 0.49, 3, 0.01, "", translate("Poisson's ratio of the aggregates"))
        g.addRow(translate("Matrix E"), self.matrix_e)
        g.addRow(translate("Matrix nu"), self.matrix_nu)
        g.addRow(translate("Aggregate E"), self.agg_e)
        g.addRow(translate("Aggregate nu"), self.agg_nu)
        lay.addWidget(mat)
        pk = QtWidgets.QGroupBox(translate("Mesh and packing"))
        g = QtWidgets.QFormLayout(pk)
        self.mesh_size = QtWidgets.QComboBox()
        for s in MESH_SIZES:
            self.mesh_size.addItem(translate(s), s)
        tip = translate("Mesh size setting of a new FEM analysis: coarse (6 elements per 2 pi of curvature), "
                        "default (10) or fine (16)")
        self.mesh_size.setToolTip(tip)
        self.mesh_size.setWhatsThis(tip)
        self.min_gap = _spin(0.0, 100.0, 3, 0.05, " mm", translate("Minimum gap between aggregates offered for a "
                                                                   "new mix"))
        self.auto_repack = QtWidgets.QSpinBox()
        self.auto_repack.setRange(0, 10_000_000)
        tip = translate("A mix changed in the property editor is re-packed right after the recompute when it "
                        "holds at most this many inclusions (0: never); a larger one waits for Re-pack")
        self.auto_repack.setToolTip(tip)
        self.auto_repack.setWhatsThis(tip)
        g.addRow(translate("Mesh size"), self.mesh_size)
        g.addRow(translate("Minimum gap"), self.min_gap)
        g.addRow(translate("Automatic re-pack up to"), self.auto_repack)
        self.wrap_fem = QtWidgets.QCheckBox(translate("MesoPack meshes through FEM's own Gmsh tools"))
        tip = translate("FEM's Gmsh task panel and GmshTools resolve the references of a MesoPack mesh in linear "
                        "time, repair its curved elements and report its quality (MesoPack wraps five methods of "
                        "FEM's GmshTools, for MesoPack meshes only). Off: FEM's own tools, unchanged")
        self.wrap_fem.setToolTip(tip)
        self.wrap_fem.setWhatsThis(tip)
        g.addRow(self.wrap_fem)
        self.engine = QtWidgets.QComboBox()
        self.engine.setObjectName("MesoPackElasticEngine")
        for key, text in ELASTIC_ENGINES:
            self.engine.addItem(translate(text), key)
        tip = translate("The solver of the Elastic analysis command. MesoPack's solves the system CalculiX solves "
                        "(the same elements and constraints, the same numbers) in memory, several times faster; "
                        "CalculiX is FEM's own solver. Both make FEM result objects")
        self.engine.setToolTip(tip)
        self.engine.setWhatsThis(tip)
        g.addRow(translate("Elastic solver"), self.engine)
        lay.addWidget(pk)
        col = QtWidgets.QGroupBox(translate("Colours of the aggregate classes (largest class first)"))
        g = QtWidgets.QVBoxLayout(col)
        self.colors = QtWidgets.QLineEdit()
        tip = translate("Comma-separated colours (#rrggbb or names), one per class from the largest; they repeat "
                        "when there are more classes")
        self.colors.setToolTip(tip)
        self.colors.setWhatsThis(tip)
        self.swatches = QtWidgets.QLabel()
        self.message = QtWidgets.QLabel()
        self.message.setWordWrap(True)
        self.message.setStyleSheet("color: #b00020")
        g.addWidget(self.colors)
        g.addWidget(self.swatches)
        g.addWidget(self.message)
        lay.addWidget(col)
        lay.addStretch(1)
        self.colors.textChanged.connect(self._preview)
        self.form = f

    def _preview(self, text=None):
        cols = _parse_colors(self.colors.text())
        if cols is None:
            self.message.setText(translate("Not a list of colours: the colours stay as they were."))
            self.swatches.setText("")
            return
        self.message.setText("")
        self.swatches.setText(" ".join(f'<span style="background:{c}">&nbsp;&nbsp;&nbsp;&nbsp;</span>' for c in cols))

    def values(self):
        return {"matrix": {"E": self.matrix_e.value(), "nu": self.matrix_nu.value()},
                "aggregate": {"E": self.agg_e.value(), "nu": self.agg_nu.value()},
                "mesh_size": self.mesh_size.currentData() or MESH_SIZES[self.mesh_size.currentIndex()],
                "min_gap": self.min_gap.value(), "auto_repack": self.auto_repack.value(),
                "class_colors": self.colors.text(), "wrap_fem": self.wrap_fem.isChecked(),
                "elastic_engine": self.engine.currentData() or ELASTIC_ENGINES[self.engine.currentIndex()][0]}

    def loadSettings(self):  # noqa: N802 - FreeCAD API
        d = defaults()
        self.matrix_e.setValue(d["matrix"]["E"])
        self.matrix_nu.setValue(d["matrix"]["nu"])
        self.agg_e.setValue(d["aggregate"]["E"])
        self.agg_nu.setValue(d["aggregate"]["nu"])
        self.mesh_size.setCurrentIndex(MESH_SIZES.index(d["mesh_size"]))
        self.min_gap.setValue(d["min_gap"])
        self.auto_repack.setValue(d["auto_repack"])
        self.wrap_fem.setChecked(d["wrap_fem"])
        self.engine.setCurrentIndex([k for k, _t in ELASTIC_ENGINES].index(d["elastic_engine"]))
        self.colors.setText(", ".join(d["class_colors"]))
        self._preview()

    def saveSettings(self):  # noqa: N802 - FreeCAD API
        v = self.values()
        if _parse_colors(v["class_colors"]) is None:  # the rest is stored, the colours stay
            v.pop("class_colors")
            FreeCAD.Console.PrintWarning("MesoPack: " + translate("the class colours are not a list of colours; "
                                                                  "they were not changed") + "\n")
        try:
            save(v)
        except ValueError as e:
            FreeCAD.Console.PrintError(f"MesoPack: {translate('preferences not saved:')} {e}\n")


_REGISTERED = []


def register():
    """Add the page to Edit > Preferences (once)."""
    if _REGISTERED or not FreeCAD.GuiUp:
        return
    import FreeCADGui as Gui
    from .paths import ICONS
    Gui.addIconPath(ICONS)  # the group's icon: preferences-mesopack.svg (FreeCAD looks up "preferences-<group>")
    Gui.addPreferencePage(PreferencePage, GROUP)
    _REGISTERED.append(True)


def fem_analysis_kwargs():
    """The keywords the Create FEM analysis command passes to ``api.make_fem_analysis`` (from :func:`defaults`)."""
    d = defaults()

    def card(m):
        return {"YoungsModulus": f"{m['E']:g} MPa", "PoissonRatio": f"{m['nu']:g}"}
    return {"size": d["mesh_size"], "mortar": card(d["matrix"]), "aggregate": card(d["aggregate"])}

