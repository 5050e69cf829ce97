<?xml version="1.0" encoding="utf-8"?>
<!DOCTYPE TS>
<TS version="2.1">
<context>
    <name>MesoPack</name>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Cancel</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Cancelling: the work stops at its next point where it can...</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <location filename="../../freecad/mesopack/gui/export.py"/>
        <source>MesoPack</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Packing and building...</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>cancelled; the document is unchanged.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>The run failed, the document is unchanged:</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Cancel came too late: the run had done its work, and its result is kept (Undo takes it back).</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Cannot create the FEM analysis:</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Meshing {label} with Gmsh</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Meshing {label} with Gmsh: about {n} tetrahedra (estimate)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>MesoPack: Mesh</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>starting...</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>meshing cancelled; the mesh is unchanged.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Meshing failed, the mesh is unchanged:</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Cancel came too late: the mesh was made and is kept (Undo takes it back).</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>{phase}: {n} elements</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Cancel came too late: the command had done its work, and its result is kept.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Uniaxial: fixed base, displaced top (apparent E, nu)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>KUBC: u = E.x on the whole boundary, 6 cases (stiffness C)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Periodic (PBC), 6 cases (effective stiffness C)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>MesoPack: Elastic analysis</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Boundary conditions (solver: {solver}):</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Elastic analysis of {label} ({bc})</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>MesoPack: Elastic</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>elastic analysis cancelled.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>The elastic analysis failed:</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Cancel came too late: the elastic analysis had done its work, and its results are kept.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Stiffness C (MPa, Voigt order xx yy zz yz xz xy):</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Result file: {path}</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Elastic results</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>MesoPack elastic results (elastic_*.json)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Cannot show the results:</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Export the mesostructure</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Mesostructure (*.json);;STEP (*.step *.stp);;BREP (*.brep *.brp);;FEM mesh, Abaqus/CalculiX (*.inp);;FEM mesh, UNV (*.unv)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Export failed: cannot export {what}: use {extensions}</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Export failed:</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>No packing result to report:</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Grading report - {label}</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/export.py"/>
        <source>Exporting {label} to STEP ({faces} faces)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/export.py"/>
        <source>MesoPack: Export</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/export.py"/>
        <source>writing the solids (BREP) for the STEP writer</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/export.py"/>
        <source>STEP writer: {elapsed} s of about {estimate} s</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/export.py"/>
        <source>STEP export cancelled; nothing was written.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/export.py"/>
        <source>Export failed: {reason}</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/export.py"/>
        <source>freecadcmd exited with {code}</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/export.py"/>
        <source>Cancel came too late: the STEP file was written.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/export.py"/>
        <source>{label}: STEP written in {seconds} s: {path}</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/panel_widgets.py"/>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>D_i [mm]</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/panel_widgets.py"/>
        <source>target n</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/panel_widgets.py"/>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>n</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/panel_widgets.py"/>
        <source>target V [mm³]</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/panel_widgets.py"/>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>V [mm³]</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/panel_widgets.py"/>
        <source>error V [%]</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/panel_widgets.py"/>
        <source>Achieved fraction: {fraction:.4f} (target {target:.4f}), {count} aggregates; grading error: max {max_error:.2f} %, mean {mean_error:.2f} %</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/panel_widgets.py"/>
        <source>Target NOT reached: {missing} inclusions not placed.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/panel_widgets.py"/>
        <source>Bulk fraction (Dmax or more from every wall): {bulk:.4f}.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/panel_widgets.py"/>
        <source>target</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/panel_widgets.py"/>
        <source>target at sieves</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/panel_widgets.py"/>
        <source>simulated</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/panel_widgets.py"/>
        <source>Grading: simulated against target (renormalised to the range)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/plot.py"/>
        <source>sieve size [mm], log scale</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>coarse</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>default</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>fine</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>MesoPack's solver (PETSc MUMPS or multigrid, else scipy)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>CalculiX (FEM's own solver, the reference)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>matrix</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>aggregate</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>{what} material: E must be &gt; 0 MPa and -1 &lt; nu &lt; 0.5</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>mesh size must be coarse, default or fine</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>the minimum gap must be at least 0 mm</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>class colours: a comma-separated list of colours (#rrggbb or names)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>the automatic re-pack limit must be at least 0</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>the elastic solver must be auto or calculix</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>General</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>Materials of a new FEM analysis</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>Young's modulus of the matrix (mortar)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>Poisson's ratio of the matrix (mortar)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>Young's modulus of the aggregates</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>Poisson's ratio of the aggregates</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>Matrix E</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>Matrix nu</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>Aggregate E</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>Aggregate nu</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>Mesh and packing</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>Mesh size setting of a new FEM analysis: coarse (6 elements per 2 pi of curvature), default (10) or fine (16)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>Minimum gap between aggregates offered for a new mix</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>A mix changed in the property editor is re-packed right after the recompute when it holds at most this many inclusions (0: never); a larger one waits for Re-pack</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>Mesh size</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>Minimum gap</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>Automatic re-pack up to</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>MesoPack meshes through FEM's own Gmsh tools</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>FEM's Gmsh task panel and GmshTools resolve the references of a MesoPack mesh in linear time, repair its curved elements and report its quality (MesoPack wraps five methods of FEM's GmshTools, for MesoPack meshes only). Off: FEM's own tools, unchanged</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>The solver of the Elastic analysis command. MesoPack's solves the system CalculiX solves (the same elements and constraints, the same numbers) in memory, several times faster; CalculiX is FEM's own solver. Both make FEM result objects</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>Elastic solver</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>Colours of the aggregate classes (largest class first)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>Comma-separated colours (#rrggbb or names), one per class from the largest; they repeat when there are more classes</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>Not a list of colours: the colours stay as they were.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>the class colours are not a list of colours; they were not changed</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>preferences not saved:</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>no materials in the result: no bounds to draw</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>Voigt / Reuss</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>Hashin-Shtrikman bounds</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>Mori-Tanaka (spheres)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>aggregate volume fraction; E [GPa]</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>{quantity} [MPa]; volume share per bin [%]</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>MesoPack: Elastic results - {label}</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>MesoPack: Elastic results</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>E against the aggregate fraction: the result (red) between the Hashin-Shtrikman bounds (blue band) of the two materials, with Mori-Tanaka for spheres (green) and the Voigt/Reuss bounds (grey)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>Plot</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>Stiffness</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>Phases</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>Stresses</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>Copy</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>Copy the result as text to the clipboard</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>Open folder</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>Open the working folder (CalculiX input, results, the JSON file)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>apparent (uniaxial)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>apparent (KUBC)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>effective (PBC)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>aggregate fraction of the mesh {fraction}, {n} elements</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>Hashin-Shtrikman bounds {lower} - {upper} MPa, Mori-Tanaka (spheres) {mt} MPa ({deviation} %)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>times</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>Stiffness C in MPa (Voigt order, engineering shear strains): column k is the stress of the load case with unit strain component k</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>Isotropic fit: E = {E} MPa, nu = {nu}, K = {K} MPa, G = {G} MPa, anisotropy {anisotropy}</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>volume mm3</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>Volume averages per phase (integration points weighted by their volume): stress in MPa, strain (tensor components)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>load case {case}</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>The load case whose averages the table shows</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>uniaxial</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>von Mises stress</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>first principal stress</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>Volume share of each phase per stress bin (element averages of the integration-point stresses); dashed: the 99th percentile</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>mean</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>max</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>peak at (mm)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>Volume-weighted percentiles per phase, MPa; the peak element's centre and its normalised radius r/R in the nearest aggregate (1: on its surface)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>Colour the mesh by von Mises stress</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/results.py"/>
        <source>Show the load case's FEM result object in the 3D view, coloured by von Mises stress (FEM's result colouring; FEM's result task panel offers the other fields)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/runner.py"/>
        <source>Re-packing (the mix changed)...</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/selection.py"/>
        <source>{label}aggregate {n} of {count}: class D = {d:g} mm, size {sa:.2f} x {sb:.2f} x {sc:.2f} mm, shape L : I : E = {L:.2f} : {I:.2f} : 1, centre ({x:.1f}, {y:.1f}, {z:.1f}) mm{trim}</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/selection.py"/>
        <source> (trimmed by the box)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>The mix properties of {label} are not valid ({reason}). The panel shows the last valid mix; OK applies it.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>The mix properties of {label} are not valid ({reason}) and there is no valid mix to show: the panel starts from the default mix.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Cannot show the mix of {label} ({reason}): the panel starts from the default mix.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Specimen and packing</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Length (x)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Width (y)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Height (z)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Edge length of the specimen box</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Inclusions inside the box</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Periodic</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Cast cylinder</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Boundary</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Target volume fraction of the aggregates in the simulated size range</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Aggregate fraction</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Smallest distance between two aggregate surfaces</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Min gap</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Smallest distance between an aggregate and the box faces</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Wall gap</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Attempts to place one inclusion before it is given up (N_max)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>N_max</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Dislocation</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Move an inclusion that does not fit to a free place nearby (the paper's dislocation procedure)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Densify</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Refill the gaps after the first pass</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Random seed: the same mix and seed give the same packing</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Seed</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Grading</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Fuller</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Bolomey</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Sieve table</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Curve</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Dmax of the curve (Fuller / Bolomey)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Dmax of the curve</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Bolomey's coefficient A (%)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Bolomey A</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>to [mm]</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>passing [%]</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>V_i [%]</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Sieve [mm]</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Passing [%]</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Add row</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Remove row</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Paste</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Paste rows copied from a spreadsheet (sieve, passing); Ctrl+V in the table does the same</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Import CSV...</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>linear in d</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>linear in log d</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Between sieves</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>none</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>How the curve goes on below the smallest sieve: not at all, or a Fuller / Bolomey curve scaled to meet the table there</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Below the smallest sieve</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Tail Dmax</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Tail A</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Simulated from (dmin)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Simulated up to</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Nominal diameters D_i in mm, separated by commas; the smallest is dmin; class D_i holds the volume between D_i and the next sieve</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Step for Fill</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Fill</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Classes from dmin in steps</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Classes D_i [mm]</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Fill in steps of</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Shapes</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Per class D_i (or 'all'), prototypes with axis ratios L : I : E and their volume shares γ (Table 2 of the paper).</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>D_i</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>share γ</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>2l [mm]</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>V_a,i [%]</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Class D_i in mm, or 'all' for every class without rows of its own</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Longest axis L (ratio)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Intermediate axis I (ratio)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Shortest axis E (ratio)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Share γ of the class volume filled by this prototype (the shares of a class sum to 1)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Axes 2l_x × 2l_y × 2l_z in mm (2l_x = D_i)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>V_a,i: the prototype's share of the simulated aggregate volume, in %</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Expected number of inclusions of this prototype</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Add prototype</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Remove</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Run and status</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Run</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Pack the aggregates and build the solids</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Cancel run</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>The last run: achieved grading against the target, fraction, counts</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Mix</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Open mix...</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Save mix...</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Specimen</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Results</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Inside: every aggregate lies wholly inside the box. Periodic: aggregates cut by a face come back on the opposite face. Cast cylinder: a cylinder of the diameter and height given above, standing on z, every aggregate inside</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>The grading curve: Fuller, Bolomey or a sieve table</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>How the passing is interpolated between two sieves of the table</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Dmax of the curve below the smallest sieve</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Bolomey's coefficient A (%) of the curve below the smallest sieve</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Smallest diameter simulated (dmin); finer material belongs to the matrix</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Largest diameter simulated</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Stop the run; the document stays as it was before Run</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Add an empty row to the sieve table</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Remove the selected rows (the last row when none is selected)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Read the sieve table from a CSV file (sieve, passing)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Add a prototype row for all classes</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Paste rows copied from a spreadsheet (D_i, L, I, E, share); Ctrl+V in the table does the same</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Progress of the run</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Read a mix file (TOML, as in the examples folder) into the panel; the document changes only when you run or press OK</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Write the mix shown in the panel to a TOML file that the panel, api.generate and the command line read back</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Sieve sizes in mm and the passing in % (one row per sieve); paste rows from a spreadsheet with Ctrl+V</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Prototypes per class: class D_i (or 'all'), axis ratios L, I, E and the share of the class volume; the last three columns are computed</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>The classes of the target curve: range, passing, volume share, volume and expected number of inclusions</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Per class: the expected and packed number of inclusions and volume</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Diameter</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Height</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>No rows of numbers found in {file}.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Import a sieve table</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>CSV files (*.csv *.txt);;All files (*)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Cannot read {file}: {reason}</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Cannot open the mix file: {reason}</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Read the mix of {file}. Press Run to pack, or OK to pack and close.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>The mix is not valid, so it was not saved: {reason}</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>MesoPack mix, saved from the task panel.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Read it with freecad.mesopack.core.load_mix or api.generate, or open it in the task panel.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Cannot save the mix to {file}: {reason}</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Saved the mix to {file}.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Open a mix file</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Mix files (*.toml);;All files (*)</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Save the mix</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Ready. The stored packing is of this mix: OK closes without packing; Run packs again.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Ready. Press Run to pack, or OK to pack and close.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Ready.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>No curve: {reason}</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>grading curve</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>target in the simulated range</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Target grading curve</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Cancelling...</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Packing...</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Running: the mix is locked until the run ends. Cancel run stops it and leaves the document as it was.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Cancelled: the document is unchanged.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>The run failed, the document is unchanged: {reason}</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Done.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>Done. OK closes the panel; change values and Run again to repack.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>MesoPack: {label} packed: fraction {fraction:.4f} of the target {target:.4f}, {count} inclusions, {seconds:.1f} s.</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/view.py"/>
        <source>{label}: colours by class: {items}</source>
        <translation type="unfinished"></translation>
    </message>
</context>
<context>
    <name>MesoPack_Edit</name>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Edit mesostructure</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Edit the selected mesostructure's specimen, grading and shapes</source>
        <translation type="unfinished"></translation>
    </message>
</context>
<context>
    <name>MesoPack_Elastic</name>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Elastic analysis</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Elastic analysis of the selected mesostructure (MesoPack's solver or CalculiX, as the preferences say): uniaxial, KUBC or periodic boundary conditions; E, nu and the 6x6 stiffness, FEM result objects and a JSON file (meshes first when needed)</source>
        <translation type="unfinished"></translation>
    </message>
</context>
<context>
    <name>MesoPack_ElasticResults</name>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Elastic results...</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Show the results of an elastic analysis: of the selected FEM result object, else the last one of this session, else the newest in the document, or a result file (elastic_&lt;bc&gt;.json) chosen from disk</source>
        <translation type="unfinished"></translation>
    </message>
</context>
<context>
    <name>MesoPack_Export</name>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Export...</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Export the selected mesostructure: packing (JSON), solids (STEP, BREP) or FEM mesh (INP, UNV)</source>
        <translation type="unfinished"></translation>
    </message>
</context>
<context>
    <name>MesoPack_FemAnalysis</name>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Create FEM analysis</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Create a FEM analysis with a conforming Gmsh mesh of the selected mesostructure</source>
        <translation type="unfinished"></translation>
    </message>
</context>
<context>
    <name>MesoPack_GradingReport</name>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Grading report</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Show the achieved grading curve against the target, the fraction and the per-class counts</source>
        <translation type="unfinished"></translation>
    </message>
</context>
<context>
    <name>MesoPack_Mesh</name>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Mesh</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Mesh the selected mesostructure (or its MesoPack FEM analysis) with Gmsh: conforming tetrahedra, one group per phase; a FEM analysis is made first when there is none</source>
        <translation type="unfinished"></translation>
    </message>
</context>
<context>
    <name>MesoPack_New</name>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>New mesostructure</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Create a mesostructure: specimen, grading curve, shapes; pack the aggregates and build the solids</source>
        <translation type="unfinished"></translation>
    </message>
</context>
<context>
    <name>MesoPack_Rebuild</name>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Re-pack</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/commands.py"/>
        <source>Pack the selected mesostructure again with its mix and rebuild its solids (progress and Cancel; one undo step). A recompute does not re-pack a large mesostructure whose mix was changed in the property editor: this does</source>
        <translation type="unfinished"></translation>
    </message>
</context>
<context>
    <name>QDialogButtonBox</name>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>OK</source>
        <translation type="unfinished"></translation>
    </message>
</context>
<context>
    <name>QObject</name>
    <message>
        <location filename="../../freecad/mesopack/gui/preferences.py"/>
        <source>MesoPack</source>
        <translation type="unfinished"></translation>
    </message>
</context>
<context>
    <name>QPlatformTheme</name>
    <message>
        <location filename="../../freecad/mesopack/gui/task_panel.py"/>
        <source>OK</source>
        <translation type="unfinished"></translation>
    </message>
</context>
<context>
    <name>Workbench</name>
    <message>
        <location filename="../../freecad/mesopack/gui/workbench.py"/>
        <source>MesoPack</source>
        <translation type="unfinished"></translation>
    </message>
    <message>
        <location filename="../../freecad/mesopack/gui/workbench.py"/>
        <source>&amp;MesoPack</source>
        <translation type="unfinished"></translation>
    </message>
</context>
</TS>
