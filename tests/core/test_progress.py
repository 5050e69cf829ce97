"""Progress for logs: a line per stage, at most one every few seconds within a stage."""

from freecad.mesopack.core.progress import ProgressLog, stage_of


def test_stage_ignores_counters():
    assert stage_of("checking and reading the mesh (66 s)") == stage_of("checking and reading the mesh (0 s)")
    assert stage_of("CalculiX: load case 3 of 6, 45 s") == stage_of("CalculiX: load case 4 of 6, 46 s")
    assert stage_of("Gmsh: starting Gmsh (0 s)") != stage_of("checking and reading the mesh (0 s)")


def test_a_log_gets_a_line_per_stage_and_one_every_few_seconds():
    """2,286 calls of a stage that lasts 66 s (what `make demo` wrote line by line) give 1 + 66 / 5 lines; a new
    stage a line at once; the end one line."""
    t = [0.0]
    lines = []
    log = ProgressLog(lines.append, every=5.0, clock=lambda: t[0])
    for k in range(2286):
        t[0] = k * 66.0 / 2286
        log(0.92, f"checking and reading the mesh ({t[0]:.0f} s)")
    assert len(lines) == 1 + int(66.0 // 5)
    log(0.95, "writing the document objects")
    assert lines[-1].endswith("writing the document objects") and "95.0 %" in lines[-1]
    log(1.0, "done")
    log(1.0, "done")
    assert lines[-1].endswith("done") and log.lines == len(lines) == 16
