"""Prepare a fresh FreeCAD user folder for the GUI tests as a user's first start would leave it (run by
``freecadcmd`` with HOME set to the new folder; FreeCAD saves the parameters when it exits).

FreeCAD 1.1 opens its first-start page (the Start page's "Welcome to FreeCAD" settings) on a fresh profile, and
its "Migrate the configuration of a previous version" dialog (modal: a test run waits for a click) when it finds an
older version's user folder but none of its own. So the user folder is made by the FreeCAD version under test
itself (the versioned folders of 1.1, ``~/.config/FreeCAD/v1-1`` and ``~/.local/share/FreeCAD/v1-1``), and the
Start page's first-start settings are marked as done. The user data folder is written to the file named by the
file named by MESOPACK_PREPARE_OUT: ``tests/gui/run.sh`` links the checkout into its ``Mod`` folder.

Parameters set (all versions; older ones ignore those they do not know):
``BaseApp/Preferences/Mod/Start``: ``FirstStart2024 = False`` (the first-start page was answered),
``Migration2024Complete = True`` (the Start workbench's own parameter migration ran: it would otherwise reset
the group, ``FirstStart2024`` included).
"""

import os

import FreeCAD

START = "User parameter:BaseApp/Preferences/Mod/Start"


def prepare(out):
    p = FreeCAD.ParamGet(START)
    p.SetBool("Migration2024Complete", True)
    p.SetBool("FirstStart2024", False)
    appdata = FreeCAD.getUserAppDataDir()
    os.makedirs(os.path.join(appdata, "Mod"), exist_ok=True)
    with open(out, "w") as f:
        f.write(appdata + "\n")


prepare(os.environ["MESOPACK_PREPARE_OUT"])
