"""Replay out/gui_macro.py (recorded from the GUI session) in freecadcmd and compare with the GUI's documents.

Writes out/gui_replay_ok when every mesostructure of the GUI session is rebuilt with the same mix and the
same number of aggregates. (A freecadcmd script that raises still exits 0; run.sh checks the marker file.)
"""

import json
import os
import sys
import traceback

OUT = os.environ["MESOPACK_OUT"]
ROOT = os.environ.get("MESOPACK_ROOT")
marker = os.path.join(OUT, "gui_replay_ok")
if os.path.exists(marker):
    os.remove(marker)
try:
    import FreeCAD
    try:
        import freecad.mesopack
    except ImportError:
        import freecad
        freecad.__path__.insert(0, os.path.join(ROOT, "freecad"))
    with open(os.path.join(OUT, "gui_macro.py")) as f:
        src = f.read()
    ns = {"__name__": "__main__"}
    exec(compile(src, "gui_macro.py", "exec"), ns)
    with open(os.path.join(OUT, "gui_macro_expected.json")) as f:
        expected = json.load(f)
    problems = []
    for doc_name, objs in expected.items():
        doc = FreeCAD.getDocument(doc_name)
        for e in objs:
            o = doc.getObject(e["name"])
            if o is None:
                problems.append(f"{doc_name}.{e['name']} missing")
                continue
            if o.Proxy.get_mix(o) != e["mix"]:
                problems.append(f"{doc_name}.{e['name']}: another mix")
            n = len(json.loads(o.Packing)["inclusions"]) if o.Packing else 0
            if n != e["n"]:
                problems.append(f"{doc_name}.{e['name']}: {n} aggregates, the GUI had {e['n']}")
        extra = [o.Name for o in doc.Objects if hasattr(getattr(o, "Proxy", None), "get_mix")
                 and o.Name not in {x["name"] for x in objs}]
        if extra:
            problems.append(f"{doc_name}: extra mesostructures {extra}")
    if problems:
        print("REPLAY PROBLEMS:\n  " + "\n  ".join(problems))
    else:
        open(marker, "w").write("ok\n")
        print("replay ok")
except Exception:  # noqa: BLE001
    traceback.print_exc()
sys.stdout.flush()
