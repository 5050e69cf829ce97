"""The public core API (``freecad.mesopack.core.__all__`` and the public kernels of ``core.overlap``) is documented
the numpydoc way, with shapes, and typed: what a newcomer reads first must not be missing.

For every public function: a docstring with a ``Parameters`` section naming each parameter and a ``Returns``
section, and annotations on every parameter and the return. For every public class: a docstring with
``Parameters`` (the constructor's) or ``Attributes``, and annotated constructor parameters."""

import inspect
import re

import pytest

import freecad.mesopack.core as core
from freecad.mesopack.core import overlap

PUBLIC = sorted({(n, getattr(core, n)) for n in core.__all__} | {(n, getattr(overlap, n)) for n in overlap.__all__},
                key=lambda t: t[0])


def _sections(doc):
    return set(re.findall(r"^\s*(\w[\w ]*)\n\s*-{3,}\s*$", doc or "", flags=re.M))


def _params(fn):
    return [p for p in inspect.signature(fn).parameters.values() if p.name not in ("self", "cls")
            and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]


def _documented(doc, name):
    return re.search(rf"^\s*(\w+\s*,\s*)*{re.escape(name)}(\s*,\s*\w+)*\s*:", doc, flags=re.M) is not None


@pytest.mark.parametrize("name,obj", [(n, o) for n, o in PUBLIC if inspect.isfunction(o)], ids=lambda x: str(x))
def test_public_function_is_documented_and_typed(name, obj):
    doc = inspect.getdoc(obj) or ""
    secs = _sections(doc)
    params = _params(obj)
    if params:
        assert "Parameters" in secs, f"{name}: no Parameters section"
        missing = [p.name for p in params if not _documented(doc, p.name)]
        assert not missing, f"{name}: parameters not documented: {missing}"
    assert "Returns" in secs, f"{name}: no Returns section"
    unannotated = [p.name for p in params if p.annotation is inspect.Parameter.empty]
    assert not unannotated, f"{name}: parameters without a type hint: {unannotated}"
    assert inspect.signature(obj).return_annotation is not inspect.Signature.empty, f"{name}: no return type"


@pytest.mark.parametrize("name,obj", [(n, o) for n, o in PUBLIC if inspect.isclass(o)
                                      and not issubclass(o, (Exception, Warning))], ids=lambda x: str(x))
def test_public_class_is_documented_and_typed(name, obj):
    doc = inspect.getdoc(obj) or ""
    secs = _sections(doc)
    params = _params(obj.__init__) if obj.__init__ is not object.__init__ else []
    if params:
        assert secs & {"Parameters", "Attributes"}, f"{name}: neither Parameters nor Attributes"
        missing = [p.name for p in params if not _documented(doc, p.name)]
        assert not missing, f"{name}: constructor parameters not documented: {missing}"
        unannotated = [p.name for p in params if p.annotation is inspect.Parameter.empty]
        assert not unannotated, f"{name}: constructor parameters without a type hint: {unannotated}"
