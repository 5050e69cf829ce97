"""MesoPack's packing core: pure numpy/scipy, no FreeCAD.

Public names are listed in ``__all__``; see docs/DESIGN.md for the contracts.
"""

from .grading import Bolomey, Fuller, Grading, GradingError, SieveTable
from .mesostructure import Mesostructure, MesostructureError, load_mesostructure
from .mix import (MAX_FRACTION, Mix, MixError, Prototype, ShapeWarning, load_mix, mix_from_dict, mix_to_toml,
                  save_mix_toml)
from .overlap import ellipsoids_overlap
from .packer import PackCancelled, PackResult, pack

__all__ = [
    "Bolomey", "Fuller", "Grading", "GradingError", "SieveTable",
    "Mesostructure", "MesostructureError", "load_mesostructure",
    "MAX_FRACTION", "Mix", "MixError", "Prototype", "ShapeWarning", "load_mix", "mix_from_dict",
    "mix_to_toml", "save_mix_toml",
    "ellipsoids_overlap", "PackCancelled", "PackResult", "pack",
]
