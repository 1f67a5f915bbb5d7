"""The public API has numpydoc docstrings: every parameter documented, a Returns section, and a Raises section
naming each exception the function raises itself.

Checked with numpydoc's own validator (``numpydoc.validate``, from the ``test`` extra: without it this test
fails, it does not skip) on everything in ``shadelab.__all__``, the public APIs of ``shadelab.reference`` and
``shadelab.testing.compare``, ``shadelab.bench.raw`` (which bench/ scripts build on), and the pytest plugin's
names and fixtures; for a class, also each public method and property it defines. The codes held (numpydoc's
``ERROR_MSGS``): GL06/GL07 (unknown or misplaced section), GL08 (no docstring), SS01 (no summary), PR01/PR02
(a parameter undocumented or unknown), RT01 (no Returns section), YD01 (no Yields section). Style-only codes
(See Also, Examples, summary wording) are left to review.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import textwrap

import pytest

try:
    import numpydoc.validate as nv
except ImportError as exc:  # the failure says what to do instead of a bare ModuleNotFoundError
    nv = None
    _MISSING = f"numpydoc is not installed ({exc}); pip install -e '.[test]'"

# shadelab.mesh_io and shadelab.mesh_ops hold the bases of Mesh (its file and derived-mesh methods, which a
# check of the names Mesh itself defines would not see); shadelab.normals its vertex-normal steps.
MODULES = ("shadelab", "shadelab.reference", "shadelab.testing.compare", "shadelab.mesh_io", "shadelab.mesh_ops",
           "shadelab.normals", "shadelab.bench.raw", "shadelab.testing.pytest_plugin")
HELD = {"GL06", "GL07", "GL08", "SS01", "PR01", "PR02", "RT01", "YD01"}


def _doc_of(value: object) -> str | None:
    return getattr(value.fget if isinstance(value, property) else getattr(value, "__func__", value), "__doc__", None)


def _members(cls: type, path: str) -> list[tuple[str, object]]:
    out = []
    for name, value in vars(cls).items():
        if name.startswith("_"):
            continue
        if inspect.isfunction(value) or isinstance(value, (property, classmethod, staticmethod)):
            if _doc_of(value) is None:       # an override documented once, on the base class: check that one
                base = next((b for b in cls.__mro__[1:] if name in vars(b) and _doc_of(vars(b)[name])), None)
                if base is not None:
                    out.append((f"{base.__module__}.{base.__qualname__}.{name}", vars(base)[name]))
                    continue
            out.append((f"{path}.{name}", value))
    return out


def public_api() -> list[tuple[str, object]]:
    """(dotted name, object) of every public function, class, method and property checked."""
    seen: dict[int, str] = {}
    out = []
    for modname in MODULES:
        mod = importlib.import_module(modname)
        for name in mod.__all__:
            obj = getattr(mod, name)
            fixture = getattr(obj, "_get_wrapped_function", None)
            if fixture is not None:          # a pytest fixture: the function it wraps
                obj = fixture()
            if not (inspect.isclass(obj) or inspect.isfunction(obj)) or id(obj) in seen:
                continue                     # constants; a name re-exported by a later module
            seen[id(obj)] = f"{modname}.{name}"
            out.append((f"{modname}.{name}", obj))
            if inspect.isclass(obj):
                out.extend(_members(obj, f"{modname}.{name}"))
        for name, obj in vars(mod).items():  # fixtures need not be in __all__
            fixture = getattr(obj, "_get_wrapped_function", None)
            if fixture is not None and not name.startswith("_") and name not in mod.__all__:
                out.append((f"{modname}.{name}", fixture()))
    return list(dict(out).items())               # a base-class method reached from several subclasses: once


def _validate(name: str, obj: object) -> dict:
    if inspect.isfunction(obj) and getattr(importlib.import_module(obj.__module__), obj.__name__, None) is not obj:
        return nv.validate(nv.get_doc_object(obj))   # a fixture's function: its name is the fixture object
    return nv.validate(name)


def _attributes(obj: object) -> set[str]:
    if not inspect.isclass(obj):
        return set()
    return {n.strip() for p in nv.get_doc_object(obj)["Attributes"] for n in p.name.split(",")}


def _held(code: str, msg: str, obj: object) -> bool:
    # A dataclass's fields may be documented under Attributes (results such as Frame, which callers read
    # rather than build), and its private fields (``_depth``) are constructor parameters nobody passes.
    if code not in HELD:
        return False
    if code != "PR01":
        return True
    names = ast.literal_eval(msg[msg.index("{"):msg.rindex("}") + 1])
    return any(not n.startswith("_") for n in set(names) - _attributes(obj))


def _own_raises(obj: object) -> set[str]:
    """Exception classes a function raises by name in its own body (not in nested functions)."""
    func = obj.fget if isinstance(obj, property) else getattr(obj, "__func__", obj)
    if not inspect.isfunction(func):
        return set()
    tree = ast.parse(textwrap.dedent(inspect.getsource(func)))
    found: set[str] = set()
    todo = [(child, frozenset()) for child in ast.iter_child_nodes(tree.body[0])]
    while todo:
        node, caught = todo.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Lambda)):
            continue
        if isinstance(node, ast.Raise) and node.exc is not None:
            exc = node.exc.func if isinstance(node.exc, ast.Call) else node.exc
            name = exc.attr if isinstance(exc, ast.Attribute) else getattr(exc, "id", "")
            # a class, not ``raise err`` of a caught one; AssertionError marks an invariant ("unreachable")
            if name[:1].isupper() and name not in caught and name != "AssertionError":
                found.add(name)
        if isinstance(node, ast.Try):        # raised in a try body and caught by its handlers: not the caller's
            names = {n.attr if isinstance(n, ast.Attribute) else getattr(n, "id", "")
                     for h in node.handlers if h.type is not None
                     for n in (h.type.elts if isinstance(h.type, ast.Tuple) else [h.type])}
            todo += [(child, caught | names) for child in node.body]
            todo += [(child, caught) for part in (node.handlers, node.orelse, node.finalbody) for child in part]
            continue
        todo += [(child, caught) for child in ast.iter_child_nodes(node)]
    return found


def _documented_raises(name: str, obj: object) -> set[str]:
    doc = nv.get_doc_object(obj.fget if isinstance(obj, property) else getattr(obj, "__func__", obj))
    return {word.strip("`~!.").rsplit(".", 1)[-1] for p in doc["Raises"] for word in p.type.replace(",", " ").split()}


def test_public_api_is_found():
    # The walk below finds what it should: a class, its methods and properties, functions of each module
    # and the plugin's fixtures (otherwise an empty walk would pass).
    if nv is None:
        pytest.fail(_MISSING)
    names = {name for name, _ in public_api()}
    for want in ("shadelab.Renderer", "shadelab.Renderer.render", "shadelab.Texture.width", "shadelab.uv_sphere",
                 "shadelab.BasicEffect.prepare", "shadelab.reference.render_reference",
                 "shadelab.reference.to_half", "shadelab.bench.raw.raw_lit_fragment_shader",
                 f"{MODULES[-1]}.image_regression",
                 f"{MODULES[-1]}.assert_image_matches"):
        assert want in names, want
    assert len(names) > 250


def test_public_api_has_numpydoc_docstrings():
    if nv is None:
        pytest.fail(_MISSING)
    problems = []
    for name, obj in public_api():
        result = _validate(name, obj)
        for code, msg in result["errors"]:
            if _held(code, msg, obj):
                problems.append(f"{name} ({result.get('file')}:{result.get('file_line')}): {code} {msg}")
    assert not problems, f"{len(problems)} docstring problems:\n" + "\n".join(problems)


def test_public_api_documents_what_it_raises():
    if nv is None:
        pytest.fail(_MISSING)
    problems = []
    for name, obj in public_api():
        if inspect.isclass(obj):
            continue
        missing = _own_raises(obj) - _documented_raises(name, obj)
        if missing:
            problems.append(f"{name}: raises {', '.join(sorted(missing))} without a Raises entry")
    assert not problems, f"{len(problems)} undocumented raises:\n" + "\n".join(problems)
