"""Writing the outputs of a rerun outside the undo transaction (issue 8 item 3): the undo step holds no copy of the
replaced shapes, and Undo / Redo still give back the solids of the packing they bring back."""

import numpy as np
import pytest

import FreeCAD  # noqa: F401

from lattice import lattice

from freecad.mesopack import api
from freecad.mesopack.objects import mesostructure as ms_mod


def _volumes(obj):
    out = ms_mod.outputs(obj)
    return {"matrix": out["matrix"].Shape.Volume, "fem": len(out["fem"].Shape.Solids),
            **{d: o.Shape.Volume for d, o in out["aggregates"].items()}}


def _expected(m):
    """Independent of the solids: box minus the analytic ellipsoid volumes, per class the analytic sum."""
    vols = 4.0 / 3.0 * np.pi * np.prod(m.semi_axes, axis=1)
    out = {"matrix": float(np.prod(m.size)) - float(vols.sum()), "fem": 1 + len(m)}
    for d in sorted(set(float(s) for s in m.sieve), reverse=True):
        out[d] = float(vols[np.asarray(m.sieve, float) == d].sum())
    return out


def _same(a, b):
    assert a.keys() == b.keys(), (sorted(map(str, a)), sorted(map(str, b)))
    for k in a:
        assert a[k] == pytest.approx(b[k], rel=1e-6), k


def test_rerun_undo_redo_give_back_the_solids(doc, tmp_path):
    """Three packings with the same classes (lattices of different seeds) built one after the other: the
    transaction of each rebuild records no old shape (the outputs' shapes are set before it), yet Undo gives back
    each earlier packing's solids (checked against the analytic volumes), the very shapes of before; Redo the
    later ones."""
    doc.UndoMode = 1
    ms = [lattice(2, seed=5, distinct=1), lattice(2, seed=6, distinct=1), lattice(2, seed=7, distinct=1)]
    for m in ms:  # the same classes in all three (else outputs come and go)
        m.sieve[:] = 10.0
    paths = []
    for k, m in enumerate(ms):
        p = tmp_path / f"l{k}.json"
        m.save(str(p))
        paths.append(str(p))
    obj = api.build(doc, paths[0])
    _same(_volumes(obj), _expected(ms[0]))
    shapes_before = {o.Name: o.Shape for o in obj.Group}
    obj.Proxy.run(obj, meso=ms[1])
    _same(_volumes(obj), _expected(ms[1]))
    # the new shapes were set before the transaction, the old ones are kept as handles (no copy made)
    for o in obj.Group:
        kept = ms_mod._SHAPES.get((doc.Name, o.Name), {})
        assert any(s.isSame(shapes_before[o.Name]) for s in kept.values()), o.Name
    doc.undo()
    _same(_volumes(obj), _expected(ms[0]))
    assert obj.Proxy.outputs_current(obj)
    for o in obj.Group:  # the very shapes of before the rerun, not copies
        assert o.Shape.isSame(shapes_before[o.Name]), o.Name
    doc.redo()
    _same(_volumes(obj), _expected(ms[1]))
    # two more runs, then back three steps (the redo above made the first step hold the shapes itself)
    obj.Proxy.run(obj, meso=ms[2])
    _same(_volumes(obj), _expected(ms[2]))
    obj.Proxy.run(obj, meso=ms[1])
    for k in (2, 1, 0):
        doc.undo()
        if not obj.Proxy.outputs_current(obj):
            obj.touch()
            doc.recompute()
        _same(_volumes(obj), _expected(ms[k]))


def test_undo_beyond_the_kept_shapes_empties_then_recompute_rebuilds(doc, tmp_path, monkeypatch):
    """With only the last shape of each output kept, Undo cannot give the old one back: the outputs are emptied
    (not left showing the new packing under the old one's PackingId) and the next recompute rebuilds them."""
    monkeypatch.setattr(ms_mod, "_SHAPES_KEEP", 1)
    doc.UndoMode = 1
    m0, m1 = lattice(2, seed=5), lattice(2, seed=6)
    m1.sieve[:] = m0.sieve
    p = tmp_path / "l.json"
    m0.save(str(p))
    obj = api.build(doc, str(p))
    obj.Proxy.run(obj, meso=m1)
    _same(_volumes(obj), _expected(m1))
    doc.undo()
    np.testing.assert_allclose(obj.Proxy.mesostructure(obj).centers, m0.centers)
    assert all(o.Shape.isNull() for o in obj.Group), [o.Name for o in obj.Group if not o.Shape.isNull()]
    assert not obj.Proxy.outputs_current(obj)
    assert "Touched" in obj.State  # (the undo marked it: Refresh rebuilds)
    doc.recompute()
    assert obj.Proxy.outputs_current(obj)
    _same(_volumes(obj), _expected(m0))


def test_failed_rerun_restores_the_shapes(doc, tmp_path, monkeypatch):
    """A rerun that fails after the shapes were set (outside the transaction) puts the old ones back."""
    m0, m1 = lattice(2, seed=5), lattice(2, seed=6)
    m1.sieve[:] = m0.sieve
    p = tmp_path / "l.json"
    m0.save(str(p))
    obj = api.build(doc, str(p))
    before = {o.Name: o.Shape for o in obj.Group}
    v0 = _volumes(obj)

    def boom(*a, **k):
        raise RuntimeError("disk on fire")
    monkeypatch.setattr(ms_mod, "_set_boundaries", boom)
    with pytest.raises(RuntimeError, match="disk on fire"):
        obj.Proxy.run(obj, meso=m1)
    _same(_volumes(obj), v0)
    for o in obj.Group:
        assert o.Shape.isSame(before[o.Name]), o.Name
