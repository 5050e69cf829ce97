"""The issue-11 mixes (needles/plates, Fuller ellipsoids, Bolomey mixed shapes), scalable by the cube edge."""

from freecad.mesopack.core import mix_from_dict


def needle_plate(edge=100.0, phi=0.45, seed=1, needle=3.0):
    """Needles and plates, Fuller 5-20 mm in 2.5 mm classes: 13,183 inclusions at 0.45 in the 100 mm cube (the
    issue's count)."""
    return mix_from_dict({
        "specimen": {"size": [edge] * 3, "boundary": "inside"},
        "packing": {"volume_fraction": phi, "min_gap": 0.0, "wall_gap": 0.0, "n_max": 100, "seed": seed},
        "grading": {"type": "fuller", "dmax": 20.0, "size_range": [5.0, 20.0], "class_step": 2.5},
        "shapes": [{"prototypes": [{"ratios": [needle, 1.0, 1.0], "share": 0.5},
                                   {"ratios": [3.0, 3.0, 1.0], "share": 0.5}]}],
    })


def fuller(edge=100.0, phi=0.60, seed=1):
    return mix_from_dict({
        "specimen": {"size": [edge] * 3, "boundary": "inside"},
        "packing": {"volume_fraction": phi, "min_gap": 0.0, "wall_gap": 0.0, "n_max": 100, "seed": seed},
        "grading": {"type": "fuller", "dmax": 20.0, "size_range": [5.0, 20.0], "class_step": 1.0},
        "shapes": [{"prototypes": [{"ratios": [2.0, 1.5, 1.0], "share": 1.0}]}],
    })


def bolomey(edge=150.0, phi=0.45, seed=1):
    return mix_from_dict({
        "specimen": {"size": [edge] * 3, "boundary": "inside"},
        "packing": {"volume_fraction": phi, "min_gap": 0.0, "wall_gap": 0.0, "n_max": 100, "seed": seed},
        "grading": {"type": "bolomey", "a": 10.0, "dmax": 31.5, "size_range": [4.0, 31.5],
                    "classes": [25.0, 20.0, 16.0, 12.5, 10.0, 8.0, 6.3, 5.0, 4.0]},
        "shapes": [{"prototypes": [{"ratios": [1.0, 1.0, 1.0], "share": 0.25},
                                   {"ratios": [2.0, 1.5, 1.0], "share": 0.25},
                                   {"ratios": [3.0, 1.0, 1.0], "share": 0.25},
                                   {"ratios": [3.0, 3.0, 1.0], "share": 0.25}]}],
    })


def spheres(edge=80.0, phi=0.40, seed=1):
    """Fuller 1-16 mm spheres (the issue's scaling case): about 4,500 inclusions at 40 mm, 1,000,000 at 240 mm."""
    return mix_from_dict({
        "specimen": {"size": [edge] * 3, "boundary": "inside"},
        "packing": {"volume_fraction": phi, "min_gap": 0.0, "wall_gap": 0.0, "n_max": 100, "seed": seed},
        "grading": {"type": "fuller", "dmax": 16.0, "size_range": [1.0, 16.0],
                    "classes": [12.5, 10.0, 8.0, 6.3, 5.0, 4.0, 3.15, 2.5, 2.0, 1.6, 1.25, 1.0]},
        "shapes": [{"prototypes": [{"ratios": [1.0, 1.0, 1.0], "share": 1.0}]}],
    })
