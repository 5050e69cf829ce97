"""The addon's metadata agrees with itself: package.xml (read by FreeCAD's Addon Manager), the package's
``__version__``, the CHANGELOG and InitGui.py."""

import ast
import datetime
import os
import re
import xml.etree.ElementTree as ET

from core_common import ROOT

NS = {"p": "https://wiki.freecad.org/Package_Metadata"}


def _package():
    return ET.parse(os.path.join(ROOT, "package.xml")).getroot()


def _version():
    tree = ast.parse(open(os.path.join(ROOT, "freecad", "mesopack", "__init__.py")).read())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "__version__" for t in node.targets):
            return node.value.value
    raise AssertionError("freecad/mesopack/__init__.py sets no __version__")


def test_package_xml_version_is_the_package_version():
    assert _package().find("p:version", NS).text.strip() == _version()
    assert re.fullmatch(r"\d+\.\d+\.\d+", _version())


def test_changelog_has_an_entry_for_this_version():
    text = open(os.path.join(ROOT, "CHANGELOG.md")).read()
    headings = re.findall(r"^## \[?([0-9][^\]\s]*)\]?", text, flags=re.M)
    assert headings, "CHANGELOG.md has no version headings ('## [x.y.z] - date')"
    assert headings[0] == _version(), f"the newest CHANGELOG entry is {headings[0]}, __version__ is {_version()}"


def test_package_xml_date_icons_and_workbench_class():
    pkg = _package()
    datetime.date.fromisoformat(pkg.find("p:date", NS).text.strip())
    for icon in pkg.iter(f"{{{NS['p']}}}icon"):
        assert os.path.isfile(os.path.join(ROOT, icon.text.strip())), icon.text
    classname = pkg.find("p:content/p:workbench/p:classname", NS).text.strip()
    classes = {n.name for n in ast.parse(open(os.path.join(ROOT, "InitGui.py")).read()).body
               if isinstance(n, ast.ClassDef)}
    assert classname in classes


def test_package_xml_states_the_supported_versions():
    """The Addon Manager reads freecadmin and pythonmin: the oldest FreeCAD and Python that CI tests (FreeCAD 0.20.2
    on Debian 12, Python 3.11); this Python is not older than what is claimed."""
    import sys
    pkg = _package()
    for where in (pkg, pkg.find("p:content/p:workbench", NS)):
        assert where.find("p:freecadmin", NS).text.strip() == "0.20.0"
        assert where.find("p:pythonmin", NS).text.strip() == "3.11"
    assert sys.version_info[:2] >= (3, 11)
