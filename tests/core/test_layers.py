"""The layer table of docs/DESIGN.md (section "Layers") against the imports of every module under
freecad/mesopack (read with ``ast``: module level and inside functions, relative and absolute, and
``importlib.import_module`` / ``__import__`` with a constant name).

How the table is read:

* every row is one layer; its first cell names the layer's modules in backticks (``freecad/mesopack/core/`` is
  a package, ``freecad/mesopack/cli.py`` a module, a bare ``__main__.py`` is next to the cell's first path);
* the rows go from the bottom up: a module may import its own layer, the layers of earlier rows, and the layers
  its row names in the imports cell (an upward import the table allows explicitly); text in parentheses in that
  cell is a remark and is not read, nor is a name after "never", "no", "not" or "without";
* FreeCAD's own modules named in the table (FreeCAD, Part, Fem, ObjectsFem, FreeCADGui, PySide; shiboken goes
  with PySide) follow the same rule: a module may import one only if its row or an earlier row names it. So no
  module below the gui row imports FreeCADGui or PySide, and core imports nothing of FreeCAD. Other modules
  (the standard library, numpy, scipy, FEM's femtools, ...) are not checked;
* ``freecad/mesopack/__init__.py`` (the version and the addon folder, see the sentence below the table) may be
  imported by every layer.

A module that no row covers fails, except the ones in ``PENDING`` (a row for them is on its way): those are
skipped with a message, and imports of them are not judged until their row is in.
"""

import ast
import os
import re

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DESIGN = os.path.join(ROOT, "docs", "DESIGN.md")
PKG_DIR = "freecad/mesopack"
PKG = "freecad.mesopack"

#: modules that may be missing from the table for now (their row is being written): skipped, not failed
PENDING = set()

#: FreeCAD's modules the table speaks of; an imported top-level module name -> the name the table uses
FREECAD_MODULES = {"FreeCAD": "FreeCAD", "App": "FreeCAD", "Part": "Part", "Fem": "Fem", "ObjectsFem": "ObjectsFem",
                   "FreeCADGui": "FreeCADGui", "Gui": "FreeCADGui", "PySide": "PySide", "PySide2": "PySide",
                   "PySide6": "PySide", "shiboken2": "PySide", "shiboken6": "PySide"}


# ------------------------------------------------------------------------------------------------ the table
class Layer:
    def __init__(self, index, paths, names, allowed_text, line):
        self.index = index      # row number (0 = first row = bottom layer)
        self.paths = paths      # ["freecad/mesopack/core/", "freecad/mesopack/cli.py", ...]
        self.names = names      # short names: {"core"}, {"cli", "__main__"}
        self.allowed_text = allowed_text  # the imports cell, remarks in parentheses removed
        self.line = line        # line of the row in DESIGN.md
        self.tokens = set()     # words of the imports cell (filled by parse_layers)

    @property
    def name(self):
        return sorted(self.names, key=lambda n: (n.startswith("_"), n))[0]

    def covers(self, rel):
        return any(rel == p or (p.endswith("/") and rel.startswith(p)) for p in self.paths)

    def __repr__(self):
        return f"Layer({self.name!r}, row {self.index + 1})"


def _short_name(path):
    p = path.rstrip("/")
    base = p.rsplit("/", 1)[-1]
    return base[:-3] if base.endswith(".py") else base


def _strip_parens(text):
    while True:
        new = re.sub(r"\([^()]*\)", " ", text)
        if new == text:
            return text
        text = new


def parse_layers(text=None):
    """The rows of the table under "## Layers" as a list of Layer, bottom row first."""
    if text is None:
        with open(DESIGN, encoding="utf-8") as f:
            text = f.read()
    lines = text.splitlines()
    try:
        start = next(i for i, ln in enumerate(lines) if re.match(r"^#+\s+Layers\s*$", ln))
    except StopIteration:
        raise AssertionError(f"{DESIGN}: no '## Layers' section") from None
    rows, in_table = [], False
    for i in range(start + 1, len(lines)):
        ln = lines[i].strip()
        if ln.startswith("#"):
            break
        if not ln.startswith("|"):
            if in_table:
                break
            continue
        in_table = True
        cells = [c.strip() for c in ln.strip("|").split("|")]
        if len(cells) < 2 or re.fullmatch(r"[-: ]+", cells[0]) or cells[0].lower() in ("package", "module", "layer"):
            continue
        rows.append((i + 1, cells))
    layers = []
    for lineno, cells in rows:
        items = re.findall(r"`([^`]+)`", cells[0])
        if not items:
            raise AssertionError(f"DESIGN.md:{lineno}: a layer row without a `path`: {cells[0]!r}")
        first = items[0]
        folder = first.rstrip("/").rsplit("/", 1)[0] + "/" if "/" in first.rstrip("/") else PKG_DIR + "/"
        paths = [it if "/" in it.rstrip("/") else folder + it for it in items]
        for p in paths:
            if not p.startswith(PKG_DIR + "/"):
                raise AssertionError(f"DESIGN.md:{lineno}: {p!r} is not under {PKG_DIR}/")
        layers.append(Layer(len(layers), paths, {_short_name(p) for p in paths}, _strip_parens(cells[1]), lineno))
    for layer in layers:
        text = re.sub(r"[`*]", " ", layer.allowed_text)
        text = re.sub(r"\b(never|no|not|without)\s+[A-Za-z_][A-Za-z0-9_./]*", " ", text)  # "never FreeCAD"
        words = re.findall(r"[A-Za-z_][A-Za-z0-9_./]*", text)
        layer.tokens = {_short_name(w[len(PKG_DIR) + 1:]) if w.startswith(PKG_DIR + "/") else w.rstrip(".")
                        for w in words}
    return layers


# ------------------------------------------------------------------------------------------------ the rules
def allowed_layers(layer, layers):
    """Short names of the layers ``layer`` may import."""
    out = set(layer.names)
    for other in layers:
        if other.index < layer.index or other.names & layer.tokens:
            out |= other.names
    return out


def allowed_freecad(layer, layers):
    """FreeCAD modules (as the table names them) that ``layer`` may import."""
    named = set(FREECAD_MODULES.values())
    out = set()
    for other in layers:
        if other.index <= layer.index:
            out |= other.tokens & named
    return out


# ------------------------------------------------------------------------------------------------ the imports
def package_modules():
    """Paths (relative to the checkout, with /) of every .py file under freecad/mesopack."""
    out = []
    for dirpath, dirnames, filenames in os.walk(os.path.join(ROOT, PKG_DIR)):
        dirnames[:] = sorted(d for d in dirnames if d != "__pycache__" and not d.startswith("."))
        for f in sorted(filenames):
            if f.endswith(".py"):
                out.append(os.path.relpath(os.path.join(dirpath, f), ROOT).replace(os.sep, "/"))
    return out


def _module_name(rel):
    parts = rel[:-3].split("/")
    is_pkg = parts[-1] == "__init__"
    if is_pkg:
        parts = parts[:-1]
    return ".".join(parts), is_pkg


def imports_of(rel, source=None):
    """[(line, source text, absolute module name)] of every import in ``rel`` (a path under freecad/mesopack)."""
    if source is None:
        with open(os.path.join(ROOT, rel), encoding="utf-8") as f:
            source = f.read()
    tree = ast.parse(source, filename=rel)
    name, is_pkg = _module_name(rel)
    package = name if is_pkg else name.rsplit(".", 1)[0]
    out = []

    def seg(node):
        return (ast.get_source_segment(source, node) or "").strip().splitlines()[0]

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                out.append((node.lineno, seg(node), a.name))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                if node.level - 1 > len(base) - 1:
                    raise AssertionError(f"{rel}:{node.lineno}: relative import beyond the top package")
                base = base[:len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if node.module is None or mod in (PKG,):
                # "from .. import api": each name may be a module of its own
                for a in node.names:
                    out.append((node.lineno, seg(node), f"{mod}.{a.name}"))
            else:
                out.append((node.lineno, seg(node), mod))
        elif isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant) \
                and isinstance(node.args[0].value, str):
            f = node.func
            fname = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
            if fname in ("import_module", "__import__"):
                target = node.args[0].value
                if target.startswith("."):
                    dots = len(target) - len(target.lstrip("."))
                    base = package.split(".")[:len(package.split(".")) - (dots - 1)]
                    target = ".".join(base + [target.lstrip(".")]) if target.lstrip(".") else ".".join(base)
                out.append((node.lineno, seg(node), target))
    return sorted(out)


def _target_path(module):
    """The file a MesoPack module name ``freecad.mesopack.x.y`` belongs to: the path of its first component
    (``freecad/mesopack/x/`` or ``freecad/mesopack/x.py``), or ``freecad/mesopack/__init__.py`` for the top
    package and names in it that are not modules."""
    rest = module[len(PKG) + 1:].split(".") if module != PKG else []
    if rest and rest[0]:
        if os.path.isdir(os.path.join(ROOT, PKG_DIR, rest[0])):
            return f"{PKG_DIR}/{rest[0]}/"
        if os.path.isfile(os.path.join(ROOT, PKG_DIR, rest[0] + ".py")):
            return f"{PKG_DIR}/{rest[0]}.py"
    return f"{PKG_DIR}/__init__.py"


def layer_of(path, layers):
    for layer in layers:
        if layer.covers(path) or (path.endswith("/") and any(p.startswith(path) for p in layer.paths)):
            return layer
    return None


def violations(rel, layers, source=None):
    """One message per import of ``rel`` that the table does not allow, and the imports not judged."""
    layer = layer_of(rel, layers)
    assert layer is not None, f"{rel} is in no row of the layer table"
    ok_layers = allowed_layers(layer, layers)
    ok_fc = allowed_freecad(layer, layers)
    bad, unjudged = [], []
    for line, text, mod in imports_of(rel, source):
        where = f"{rel}:{line}: `{text}`"
        if mod == PKG or mod.startswith(PKG + "."):
            target = _target_path(mod)
            if target == f"{PKG_DIR}/__init__.py":
                continue  # the top package: the version and the addon folder
            other = layer_of(target, layers)
            if other is None:
                if target in PENDING or target.rstrip("/") + ".py" in PENDING:
                    unjudged.append(f"{where} imports {target} (not in the table yet)")
                    continue
                bad.append(f"{where} imports {target}, which is in no row of the layer table")
            elif not (other.names & ok_layers):
                bad.append(f"{where} imports the {other.name} layer (DESIGN.md row {other.index + 1}, line "
                           f"{other.line}); the {layer.name} layer (line {layer.line}) may import only: "
                           f"{', '.join(sorted(ok_layers - layer.names)) or 'nothing of MesoPack'}")
        else:
            top = mod.split(".")[0]
            fc = FREECAD_MODULES.get(top)
            if fc is not None and fc not in ok_fc:
                bad.append(f"{where} imports {fc}, which the {layer.name} layer's row (line {layer.line}) and "
                           f"the rows below it do not name (allowed: {', '.join(sorted(ok_fc)) or 'none'})")
    return bad, unjudged


# ------------------------------------------------------------------------------------------------ the tests
LAYERS = parse_layers()
MODULES = package_modules()


def test_table_is_read():
    names = [layer.name for layer in LAYERS]
    for expected in ("core", "cli", "geometry", "objects", "fem", "api", "gui"):
        assert expected in names, f"layer {expected!r} not read from the table of {DESIGN}: {names}"
    assert names.index("core") < names.index("objects") < names.index("gui"), names
    assert "__main__" in layer_of(f"{PKG_DIR}/__main__.py", LAYERS).names
    gui = next(la for la in LAYERS if la.name == "gui")
    assert {"FreeCADGui", "PySide"} <= gui.tokens
    core = next(la for la in LAYERS if la.name == "core")
    assert allowed_freecad(core, LAYERS) == set() and allowed_layers(core, LAYERS) == {"core"}


@pytest.mark.parametrize("rel", MODULES, ids=[m[len(PKG_DIR) + 1:] for m in MODULES])
def test_imports_follow_layer_table(rel):
    if rel == f"{PKG_DIR}/__init__.py":
        bad = [f"{rel}:{ln}: `{t}`" for ln, t, m in imports_of(rel) if m.startswith(PKG + ".")]
        assert not bad, "the top package must stay trivial (the version and the addon folder):\n" + "\n".join(bad)
        return
    if layer_of(rel, LAYERS) is None:
        if rel in PENDING:
            pytest.skip(f"{rel} is not in the layer table of docs/DESIGN.md yet: add its row")
        pytest.fail(f"{rel} is in no row of the layer table of docs/DESIGN.md: add it to a row")
    bad, unjudged = violations(rel, LAYERS)
    for msg in unjudged:
        print("not judged:", msg)
    assert not bad, "imports the layer table of docs/DESIGN.md does not allow:\n" + "\n".join(bad)


TABLE = """## Layers

| package | imports | role |
| --- | --- | --- |
| `freecad/mesopack/core/` | numpy, scipy, stdlib only | x |
| `freecad/mesopack/cli.py`, `__main__.py` | core (+ matplotlib, fem) | x |
| `freecad/mesopack/objects/` | FreeCAD, Part | x |
| `freecad/mesopack/fem/` | FreeCAD, Fem | x |
| `freecad/mesopack/gui/` | FreeCADGui, PySide | x |
| `freecad/mesopack/study.py` | core; **never FreeCAD** in the client (only `task_main`) | x |

## Next
"""


def test_checker_finds_upward_imports():
    """The checker itself, on made-up sources: imports inside functions, relative and absolute, importlib."""
    layers = parse_layers(TABLE)
    assert [la.name for la in layers] == ["core", "cli", "objects", "fem", "gui", "study"]
    assert layers[5].tokens == {"core", "in", "the", "client"}
    assert layers[1].paths == ["freecad/mesopack/cli.py", "freecad/mesopack/__main__.py"]
    assert "fem" not in layers[1].tokens  # the remark in parentheses is not read
    src = ("import FreeCAD\n"
           "from ..core import Mix\n"
           "from . import mesostructure\n"
           "def f():\n"
           "    from ..gui import view\n"
           "    import FreeCADGui as Gui\n"
           "def g():\n"
           "    from freecad.mesopack.fem.analysis import make_fem_analysis\n"
           "    import importlib\n"
           "    importlib.import_module('freecad.mesopack.gui.view_providers')\n"
           "    from .. import gui\n")
    bad, _ = violations("freecad/mesopack/objects/mesostructure.py", layers, src)
    lines = sorted(int(m.split(":")[1]) for m in bad)
    assert lines == [5, 6, 8, 10, 11], bad
    assert any("`from ..gui import view` imports the gui layer" in m for m in bad), bad
    # fine: the fem layer imports objects (an earlier row), core, FreeCAD and Fem
    ok = "import FreeCAD\nimport Fem\nfrom ..objects.mesostructure import outputs\nfrom ..core import tetmesh\n"
    assert violations("freecad/mesopack/fem/analysis.py", layers, ok) == ([], [])
    # core imports no FreeCAD; cli imports core only
    assert len(violations("freecad/mesopack/core/mix.py", layers, "def f():\n    import FreeCAD\n")[0]) == 1
    assert len(violations("freecad/mesopack/cli.py", layers, "from .objects import mesostructure\n")[0]) == 1
