"""MesoPack document objects: the parametric ``Mesostructure`` and its outputs, with the ``make_mesostructure``
factory. FEM objects are :mod:`freecad.mesopack.fem`'s (``fem.analysis.make_fem_analysis``, ``api.make_fem_analysis``).

No GUI here: the view providers are :mod:`freecad.mesopack.gui.view_providers`' (they register with
:mod:`.mesostructure` when the GUI imports them). Modules are imported lazily by the factory.
"""


def make_mesostructure(doc, mix, name="Mesostructure", seed=None):
    """See :func:`freecad.mesopack.objects.mesostructure.make_mesostructure`."""
    from .mesostructure import make_mesostructure as _make
    return _make(doc, mix, name=name, seed=seed)
