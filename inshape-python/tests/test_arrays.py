"""Array arguments: any 1-D real array-like is accepted (lists, ints,
strided views, other dtypes); wrong types and shapes raise TypeError or
ValueError."""

import numpy as np
import pytest

import inshape
from conftest import eq1

T = [0.0, 0.01, 0.02]
A = [0.25, 0.5, 0.25]


def test_lists_ints_and_float32_are_accepted():
    hz = np.arange(0, 200, 5)
    ref = eq1(T, A, hz)
    np.testing.assert_allclose(inshape.vibration(T, A, hz), ref, atol=1e-15)
    np.testing.assert_allclose(inshape.vibration(T, A, list(hz)), ref, atol=1e-15)
    np.testing.assert_allclose(
        inshape.vibration(np.float32(T), A, hz.astype(np.float32)),
        eq1(np.float32(T).astype(float), A, hz), atol=1e-15,
    )
    assert inshape.vibration(T, A, []).shape == (0,)


def test_strided_and_reversed_views():
    hz = np.linspace(0, 300, 2001)
    ref = eq1(T, A, hz[::3])
    np.testing.assert_allclose(inshape.vibration(T, A, hz[::3]), ref, atol=1e-15)
    np.testing.assert_allclose(
        inshape.vibration(T, A, hz[::-3][::-1]), eq1(T, A, hz[::-3][::-1]), atol=1e-15
    )
    grid = np.stack([hz, hz])
    np.testing.assert_allclose(inshape.vibration(T, A, grid[:, 7]), eq1(T, A, grid[:, 7]), atol=1e-15)
    fortran = np.asfortranarray(np.stack([np.array(T), np.array(A)]))
    np.testing.assert_allclose(inshape.vibration(fortran[0], fortran[1], hz), eq1(T, A, hz), atol=1e-15)


@pytest.mark.parametrize(
    "times, amplitudes, hz, exc, match",
    [
        (np.array([T]), A, [1.0], ValueError, "times must be 1-D"),
        (T, A[:2], [1.0], ValueError, "differ in length"),
        (T, A, ["a", "b"], TypeError, "real numbers"),
        (T, A, "50", TypeError, "string"),
        (T, A, [1 + 2j], TypeError, "real numbers"),
        (T, A, [1.0, np.nan], ValueError, "finite"),
        ([0.01, 0.02, 0.03], A, [1.0], ValueError, "first impulse must be at time 0"),
        ([0.0, 0.02, 0.01], A, [1.0], ValueError, "strictly increase"),
        ([], [], [1.0], ValueError, "at least one impulse"),
        (T, A, [object()], TypeError, "real numbers"),
    ],
)
def test_bad_arrays(times, amplitudes, hz, exc, match):
    with pytest.raises(exc, match=match):
        inshape.vibration(times, amplitudes, hz)


def test_bad_damping_and_call_forms():
    with pytest.raises(ValueError, match="damping"):
        inshape.vibration(T, A, [1.0], 1.0)
    with pytest.raises(ValueError, match="damping"):
        inshape.vibration(T, A, [1.0], float("nan"))
    with pytest.raises(TypeError):
        inshape.vibration(T, A)
    d = inshape.builtin("zv", 10.0)
    with pytest.raises(TypeError):
        inshape.vibration(d, [1.0], [0.1], 0.1)
    with pytest.raises(TypeError):
        inshape.insensitivity(T)
    with pytest.raises(ValueError, match="limit"):
        inshape.insensitivity(d, 1.5)


def test_check_validates_its_shaper():
    spec = {"mode": [{"frequency": 50.0}], "curve": {"derivatives": 0}}
    with pytest.raises(ValueError, match="differ in length"):
        inshape.check(spec, [0.0, 0.01], [1.0])
    with pytest.raises(ValueError, match="sum to 0"):
        inshape.check(spec, [0.0, 0.01], [1.0, -1.0])
    with pytest.raises(TypeError):
        inshape.check(spec, "0.0", [1.0])
