"""Translatable texts of the GUI (read from the code with ``ast``; no FreeCAD needed).

* ``resources/translations/MesoPack.ts`` is what ``tools/lupdate.py`` makes of the code now (a text added or changed
  without the template fails here);
* texts are whole sentences: a translated text is never glued to words outside it (``tr("Meshing") + f" {x} " +
  tr("with Gmsh")`` cannot be translated: word order differs between languages), and what is translated is a
  literal (or a name bound to a marked literal), never an f-string, a concatenation or a ``.format`` result.
"""

import ast
import importlib.util
import os
import re
import xml.etree.ElementTree as ET

from core_common import ROOT

_spec = importlib.util.spec_from_file_location("mesopack_lupdate", os.path.join(ROOT, "tools", "lupdate.py"))
lupdate = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(lupdate)

#: joins between two whole texts, or a product tag before one (no words of a sentence)
_NEUTRAL = re.compile(r"^(\s|<br>|<p>|</p>|<b>|</b>|MesoPack: |[.:;,()\-])*$")


def _trees():
    for rel in lupdate._files():
        with open(os.path.join(ROOT, rel), encoding="utf-8") as fh:
            yield rel, ast.parse(fh.read(), rel)


def _is_tr(node):
    return isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in lupdate.HELPERS


def _operands(node):
    if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Add):
        return _operands(node.left) + _operands(node.right)
    return [node]


def _wordy(node):
    """Whether an operand beside a translated text carries words of its own (a literal or f-string part)."""
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return not _NEUTRAL.match(node.value)
    if isinstance(node, ast.JoinedStr):
        return True
    return False


def test_template_is_current():
    with open(lupdate.TEMPLATE, encoding="utf-8") as fh:
        current = fh.read()
    assert current == lupdate.ts_text(lupdate.collect()), "run: /usr/bin/python3 tools/lupdate.py"


def test_template_is_a_ts_file_with_the_command_texts():
    root = ET.parse(lupdate.TEMPLATE).getroot()
    assert root.tag == "TS"
    contexts = {c.findtext("name"): [m.findtext("source") for m in c.iter("message")] for c in root.iter("context")}
    assert "New mesostructure" in contexts["MesoPack_New"]  # a command's menu text, in the command's context
    assert sum(len(v) for v in contexts.values()) > 200
    assert all(s and s.strip() for v in contexts.values() for s in v)


def test_texts_are_whole_sentences():
    glued, built = [], []
    for rel, tree in _trees():
        for node in ast.walk(tree):
            if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Add):
                parts = _operands(node)
                if any(_is_tr(p) for p in parts) and any(_wordy(p) for p in parts):
                    glued.append(f"{rel}:{node.lineno}")
            if _is_tr(node) and node.args and not isinstance(node.args[0], (ast.Constant, ast.Name)):
                built.append(f"{rel}:{node.lineno}: {ast.unparse(node)[:100]}")
    glued = sorted(set(glued), key=lambda g: (g.rsplit(":", 1)[0], int(g.rsplit(":", 1)[1])))  # chains and sub-chains
    assert not glued, "translated texts glued to other words:\n" + "\n".join(glued)
    assert not built, "translated texts that are built, not literal:\n" + "\n".join(built)


def test_the_sentence_check_can_fail():
    bad = ast.parse('x = tr("Meshing") + f" {label} " + tr("with Gmsh")\ny = tr(f"{n} elements")')
    glued = [n for n in ast.walk(bad) if isinstance(n, ast.BinOp)
             and any(_is_tr(p) for p in _operands(n)) and any(_wordy(p) for p in _operands(n))]
    built = [n for n in ast.walk(bad) if _is_tr(n) and not isinstance(n.args[0], (ast.Constant, ast.Name))]
    assert glued and built
    ok = ast.parse('x = "MesoPack: " + tr("Done.") + "\\n" + tr("Next.")')
    assert not [n for n in ast.walk(ok) if isinstance(n, ast.BinOp) and any(_wordy(p) for p in _operands(n))]
