"""MesoPack document objects: the parametric ``Mesostructure`` and its outputs, with ``make_*`` factories.

View providers are attached only when ``FreeCAD.GuiUp``. Modules are imported lazily by the factories.
"""


def make_mesostructure(doc, mix, name="Mesostructure", seed=None):
    """See :func:`freecad.mesopack.objects.mesostructure.make_mesostructure`."""
    from .mesostructure import make_mesostructure as _make
    return _make(doc, mix, name=name, seed=seed)


def make_fem_analysis(meso_obj, **kw):
    """See :func:`freecad.mesopack.fem.analysis.make_fem_analysis`."""
    from ..fem.analysis import make_fem_analysis as _make
    return _make(meso_obj, **kw)
