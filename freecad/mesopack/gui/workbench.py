"""``initialize(wb)``: called by the workbench's ``Initialize()`` in InitGui.py."""

import os

import FreeCADGui as Gui

from .paths import TRANSLATIONS
from .qt import QT_TRANSLATE_NOOP

TOOLBAR = QT_TRANSLATE_NOOP("Workbench", "MesoPack")
MENU = QT_TRANSLATE_NOOP("Workbench", "&MesoPack")


def initialize(wb):
    """Register the commands and append the toolbar and the menu to the workbench ``wb``."""
    from . import commands
    if os.path.isdir(TRANSLATIONS):
        Gui.addLanguagePath(TRANSLATIONS)
        Gui.updateLocale()
    names = commands.register()
    items = commands.menu_items()  # the same names, with separators between the groups
    wb.appendToolbar(TOOLBAR, items)
    wb.appendMenu(MENU, items)
    return names
