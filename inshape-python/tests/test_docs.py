"""The examples in the docstrings (of functions, classes and their methods)
and every Python block of docs/python.md run and print what they say."""

import doctest
import inspect
import re

import pytest

import inshape
from conftest import REPO

OBJECTS = [getattr(inshape, name) for name in inshape.__all__ if not name.startswith("_")]


def documented(obj):
    """(name, docstring) of `obj` and, for a class, of each of its methods,
    properties and static methods that has one."""
    name = getattr(obj, "__name__", "inshape")
    yield name, obj.__doc__ or ""
    if inspect.isclass(obj) and not issubclass(obj, BaseException):
        for attr in vars(obj):
            # getattr unwraps static methods; properties keep their own docs.
            doc = getattr(getattr(obj, attr), "__doc__", None)
            if attr.startswith("__") or not doc:
                continue
            yield f"{name}.{attr}", doc


DOCSTRINGS = [pair for obj in [inshape, *OBJECTS] for pair in documented(obj)]


@pytest.mark.parametrize("name, doc", DOCSTRINGS, ids=[n for n, _ in DOCSTRINGS])
def test_docstring_examples(name, doc, monkeypatch):
    assert doc.strip(), f"{name} has no docstring"
    monkeypatch.chdir(REPO)
    test = doctest.DocTestParser().get_doctest(doc, {"inshape": inshape}, name, None, 0)
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
    runner.run(test)
    assert runner.failures == 0, f"{runner.failures} docstring example(s) of {name} failed"


def test_methods_are_among_the_examples():
    # The walk above reaches methods: Design.apply's example is run.
    names = {n for n, d in DOCSTRINGS if ">>>" in d}
    assert {"Design.apply", "Design.from_impulses", "Fit", "design", "tune"} <= names, names


def test_every_public_function_has_an_example():
    for f in (inshape.design, inshape.builtin, inshape.vibration, inshape.insensitivity,
              inshape.check, inshape.sweep, inshape.simulate, inshape.tune, inshape.Design,
              inshape.Design.apply, inshape.Design.from_impulses, inshape.Fit):
        assert ">>>" in f.__doc__, f


def test_docstrings_say_what_the_functions_return():
    # V is a fraction (0.05 is 5 %), not a percentage.
    assert "Percentage" not in inshape.vibration.__doc__
    assert "fraction" in inshape.vibration.__doc__
    # apply holds the command at its first value before the start.
    assert "numpy.convolve" in inshape.Design.apply.__doc__
    assert "ascending powers" in inshape.Fit.__doc__


def python_blocks(path):
    text = path.read_text()
    return [m.group(1) for m in re.finditer(r"```python\n(.*?)```", text, re.S)]


def test_every_python_block_of_docs_python_md_runs(monkeypatch):
    # In order, in one namespace, from the repository root: each block may
    # use what an earlier one defined, and nothing else.
    blocks = python_blocks(REPO / "docs" / "python.md")
    assert len(blocks) >= 2
    monkeypatch.chdir(REPO)
    namespace = {"__name__": "docs_python_md"}
    for k, block in enumerate(blocks):
        try:
            exec(compile(block, f"docs/python.md block {k + 1}", "exec"), namespace)
        except Exception as e:  # pragma: no cover - the message is the point
            pytest.fail(f"docs/python.md block {k + 1} raised {type(e).__name__}: {e}\n{block}")


def test_stubs_cover_the_public_api():
    import ast
    import pathlib

    stub = pathlib.Path(inshape.__file__).with_name("__init__.pyi")
    assert stub.exists() and stub.with_name("py.typed").exists()
    tree = ast.parse(stub.read_text())
    declared = {n.name for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
    declared |= {a.asname or a.name for n in tree.body if isinstance(n, ast.ImportFrom) for a in n.names}
    declared |= {t.id for n in tree.body if isinstance(n, ast.AnnAssign) for t in [n.target]}
    assert set(inshape.__all__) <= declared, set(inshape.__all__) - declared
