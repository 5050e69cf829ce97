"""Where the addon's resources are, found through the package module (Init files have no ``__file__``)."""

import os

import freecad.mesopack as _pkg

ROOT = _pkg.ROOT
RESOURCES = os.path.join(ROOT, "resources")
ICONS = os.path.join(RESOURCES, "icons")
TRANSLATIONS = os.path.join(RESOURCES, "translations")


def icon(name):
    """Absolute path of ``resources/icons/<name>.svg``."""
    return os.path.join(ICONS, name if name.endswith(".svg") else name + ".svg")
