"""What the core tests share: the checkout root and a small mix. A plain module, because the module name `conftest`
is taken by tests/app/conftest.py as well when pytest collects tests/core and tests/app in one run (as the FreeCAD 1.0
CI step does): tests must not import from conftest."""

import os

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

#: a small mix (TOML) that packs in about a second: the CLI tests and the bad-input tests start from it
SMALL = """
[specimen]
size = [50.0, 50.0, 50.0]
[packing]
volume_fraction = 0.25
min_gap = 0.1
seed = 2
[grading]
type = "fuller"
dmax = 12.0
size_range = [4.0, 12.0]
classes = [8.0, 4.0]
[[shapes]]
prototypes = [{ratios = [2.0, 1.5, 1.0], share = 1.0}]
"""
