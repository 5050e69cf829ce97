"""Translation template: every translatable string of MesoPack's GUI, as Qt's ``.ts`` file.

    /usr/bin/python3 tools/lupdate.py            # writes resources/translations/MesoPack.ts
    /usr/bin/python3 tools/lupdate.py --check    # exit 1 when the file is not what the code gives

Qt's ``pylupdate5`` reads ``translate(context, text)``; MesoPack's helpers are ``translate(text, context="MesoPack")``
and ``tr(text)`` (``gui/qt.py``), so this reads the code with Python's ``ast`` instead:

* ``tr("...")``, ``translate("...")``, ``translate("...", "Context")``: the context is "MesoPack" unless given;
* ``QT_TRANSLATE_NOOP("Context", "...")`` and ``<anything>.translate("Context", "...")`` (FreeCAD's and Qt's order);
* the command classes: class attributes ``name = "MesoPack_X"`` with ``menu`` and ``tip`` give the menu text and
  the tooltip in the context of the command name (FreeCAD translates a command's texts in that context).

Translators start from the template (Qt Linguist, or a service such as Crowdin), save ``MesoPack_<lang>.ts`` and
compile it with ``lrelease`` into ``resources/translations/MesoPack_<lang>.qm``; the workbench adds that folder to
FreeCAD's language paths, and FreeCAD loads the file of its language (Edit > Preferences > General > Language).
``tests/core/test_translations.py`` checks that the template is current and that the texts are whole sentences.
"""

import argparse
import ast
import os
import sys
from xml.sax.saxutils import escape

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SOURCES = ("InitGui.py", "freecad/mesopack/gui")
TEMPLATE = os.path.join(ROOT, "resources", "translations", "MesoPack.ts")
DEFAULT_CONTEXT = "MesoPack"
HELPERS = ("tr", "translate")


def _const(node):
    return node.value if isinstance(node, ast.Constant) and isinstance(node.value, str) else None


def _files():
    for src in SOURCES:
        path = os.path.join(ROOT, src)
        if os.path.isfile(path):
            yield src
            continue
        for folder, dirs, names in os.walk(path):
            dirs[:] = sorted(d for d in dirs if d != "__pycache__")
            for n in sorted(names):
                if n.endswith(".py"):
                    yield os.path.relpath(os.path.join(folder, n), ROOT)


def messages_of(tree, filename):
    """``[(context, text, filename, line)]`` of one parsed module, in source order."""
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            f = node.func
            args = node.args
            if isinstance(f, ast.Name) and f.id in HELPERS and args and _const(args[0]) is not None:
                ctx = _const(args[1]) if len(args) > 1 else None
                for kw in node.keywords:
                    if kw.arg == "context":
                        ctx = _const(kw.value)
                out.append((ctx or DEFAULT_CONTEXT, _const(args[0]), filename, node.lineno))
            elif ((isinstance(f, ast.Name) and f.id == "QT_TRANSLATE_NOOP")
                  or (isinstance(f, ast.Attribute) and f.attr == "translate")) and len(args) >= 2:
                ctx, text = _const(args[0]), _const(args[1])
                if ctx is not None and text is not None:
                    out.append((ctx, text, filename, node.lineno))
        elif isinstance(node, ast.ClassDef):
            attrs = {}
            for st in node.body:
                if isinstance(st, ast.Assign) and len(st.targets) == 1 and isinstance(st.targets[0], ast.Name):
                    value = _const(st.value)
                    if value is not None:
                        attrs[st.targets[0].id] = (value, st.lineno)
            name = attrs.get("name", ("", 0))[0]
            if name.startswith("MesoPack_"):
                for key in ("menu", "tip"):
                    if key in attrs and attrs[key][0]:
                        out.append((name, attrs[key][0], filename, attrs[key][1]))
    return sorted(out, key=lambda m: m[3])


def collect():
    """Every message of the sources: ``{context: [(text, [(filename, line), ...]), ...]}``, in first-seen order."""
    found = {}
    for rel in _files():
        with open(os.path.join(ROOT, rel), encoding="utf-8") as fh:
            tree = ast.parse(fh.read(), rel)
        for ctx, text, filename, line in messages_of(tree, rel):
            texts = found.setdefault(ctx, {})
            texts.setdefault(text, []).append((filename, line))
    return {ctx: list(texts.items()) for ctx, texts in sorted(found.items())}


def ts_text(found):
    """The ``.ts`` file (Qt Linguist's XML, version 2.1) of :func:`collect`'s messages, untranslated."""
    lines = ['<?xml version="1.0" encoding="utf-8"?>', "<!DOCTYPE TS>", '<TS version="2.1">']
    for ctx, texts in found.items():
        lines += ["<context>", f"    <name>{escape(ctx)}</name>"]
        for text, where in texts:
            lines.append("    <message>")
            for filename in sorted({f for f, _line in where}):  # no line numbers: the file changes with the texts only
                lines.append(f'        <location filename="../../{escape(filename)}"/>')
            lines.append(f"        <source>{escape(text)}</source>")
            lines.append('        <translation type="unfinished"></translation>')
            lines.append("    </message>")
        lines.append("</context>")
    lines.append("</TS>")
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only check that the template is current")
    ap.add_argument("--out", default=TEMPLATE)
    a = ap.parse_args(argv)
    found = collect()
    text = ts_text(found)
    n = sum(len(t) for t in found.values())
    if a.check:
        try:
            with open(a.out, encoding="utf-8") as fh:
                current = fh.read() == text
        except OSError:
            current = False
        print(f"{a.out}: {'current' if current else 'NOT current: run tools/lupdate.py'} ({n} messages)")
        return 0 if current else 1
    os.makedirs(os.path.dirname(a.out), exist_ok=True)
    with open(a.out, "w", encoding="utf-8") as fh:
        fh.write(text)
    print(f"{a.out}: {n} messages in {len(found)} contexts")
    return 0


if __name__ == "__main__":
    sys.exit(main())
