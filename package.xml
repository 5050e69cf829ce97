<?xml version="1.0" encoding="UTF-8" standalone="no" ?>
<package format="1" xmlns="https://wiki.freecad.org/Package_Metadata">
  <name>MesoPack</name>
  <description>Mesoscale models of concrete for FreeCAD: non-overlapping ellipsoidal aggregates packed in a box after a grading curve, turned into CAD solids (matrix, aggregates, a conforming FEM-ready compound) and FEM analyses meshed with Gmsh.</description>
  <version>0.2.0</version>
  <date>2026-12-17</date>
  <maintainer email="mesopack@users.noreply.github.com">MesoPack developers</maintainer>
  <license file="LICENSE">LGPL-2.1-or-later</license>
  <url type="repository" branch="main">https://github.com/mesopack/MesoPack</url>
  <url type="bugtracker">https://github.com/mesopack/MesoPack/issues</url>
  <url type="readme">https://github.com/mesopack/MesoPack/blob/main/README.md</url>
  <icon>resources/icons/MesoPack.svg</icon>
  <freecadmin>0.20.0</freecadmin>
  <pythonmin>3.11</pythonmin>
  <depend type="python">numpy</depend>
  <depend type="python">scipy</depend>
  <tag>concrete</tag>
  <tag>mesoscale</tag>
  <tag>FEM</tag>
  <tag>aggregates</tag>
  <content>
    <workbench>
      <name>MesoPack</name>
      <classname>MesoPackWorkbench</classname>
      <subdirectory>./</subdirectory>
      <icon>resources/icons/MesoPack.svg</icon>
      <freecadmin>0.20.0</freecadmin>
      <pythonmin>3.11</pythonmin>
    </workbench>
  </content>
</package>
