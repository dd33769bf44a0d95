"""The examples in the docstrings run and print what they say."""

import doctest

import pytest

import inshape

OBJECTS = [getattr(inshape, name) for name in inshape.__all__ if not name.startswith("_")]


@pytest.mark.parametrize("obj", [inshape, *OBJECTS], ids=lambda o: getattr(o, "__name__", repr(o)))
def test_docstring_examples(obj):
    parser = doctest.DocTestParser()
    doc = obj.__doc__ or ""
    assert doc.strip(), f"{obj} has no docstring"
    test = parser.get_doctest(doc, {"inshape": inshape}, getattr(obj, "__name__", "inshape"), None, 0)
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE)
    runner.run(test)
    assert runner.failures == 0, f"{runner.failures} docstring example(s) of {obj} failed"


def test_every_public_function_has_an_example():
    for f in (inshape.design, inshape.builtin, inshape.vibration, inshape.insensitivity,
              inshape.check, inshape.sweep, inshape.simulate, inshape.Design, inshape.Design.apply):
        assert ">>>" in f.__doc__, f
