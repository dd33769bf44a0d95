"""Designs, fits and fronts as values (==, pickle, to_dict, repr), designs
from the caller's own impulses, and spec strings that name files."""

import json
import math
import pickle

import numpy as np
import pytest

import inshape
from conftest import SPECS, eq1


@pytest.mark.parametrize("make", [
    lambda: inshape.builtin("zvd", 40.0, 0.05),                    # closed form
    lambda: inshape.builtin("ei2", 50.0, 0.1),                     # exact, Newton
    lambda: inshape.design(SPECS / "si-0.6.toml"),                 # band, conic
    lambda: inshape.Design.from_impulses([0.0, 0.01], [0.5, 0.5], frequency=50.0),
], ids=["closed-form", "newton", "conic", "given"])
def test_designs_pickle_compare_and_give_their_json_as_a_dict(make):
    d = make()
    copy = pickle.loads(pickle.dumps(d))
    assert copy == d and copy is not d
    assert copy.to_json() == d.to_json() and copy.certificate.to_json() == d.certificate.to_json()
    assert d.to_dict() == json.loads(d.to_json())
    assert d != inshape.builtin("zv", 51.0)
    assert d != "not a design"
    assert repr(d).startswith("<inshape.Design ")


def test_from_impulses_is_usable_wherever_a_design_is():
    zv = inshape.builtin("zv", 40.0)
    mine = inshape.Design.from_impulses(zv.times, zv.amplitudes, frequency=40.0, name="mine")
    assert mine.method == "given" and mine.name == "mine" and mine.certificate.passed
    assert (mine.frequency, mine.damping) == (40.0, 0.0)
    hz = np.linspace(10.0, 80.0, 71)
    np.testing.assert_allclose(inshape.vibration(mine, hz), eq1(zv.times, zv.amplitudes, hz), atol=1e-12)
    assert inshape.insensitivity(mine) == inshape.insensitivity(zv)
    np.testing.assert_array_equal(mine.apply(np.arange(5.0), 1e-3), zv.apply(np.arange(5.0), 1e-3))
    k = (2 * math.pi * 40.0) ** 2
    np.testing.assert_allclose(inshape.simulate(mine, [k]).residual, inshape.simulate(zv, [k]).residual)
    assert "shaper_type_x" in mine.to_klipper() and "M593 P\"custom\"" in mine.to_rrf()
    # Held to a spec instead: the spec's mode (40 Hz, damping 0.05) is the
    # design's, and the undamped ZV fails it.
    with pytest.warns(UserWarning, match="fail their certificate"):
        held = inshape.Design.from_impulses(zv.times, zv.amplitudes, SPECS / "zv.toml")
    assert held.frequency == 40.0 and held.damping == 0.05 and not held.certificate.passed


def test_from_impulses_says_when_they_fail_and_normalises():
    with pytest.warns(UserWarning, match="fail their certificate"):
        d = inshape.Design.from_impulses([0.0, 0.01], [0.5, 0.5], frequency=40.0)
    assert not d.certificate.passed and "NOT certified" in repr(d)
    with pytest.warns(UserWarning, match="sum to 2.0, not 1"):
        d = inshape.Design.from_impulses([0.0, 0.01], [1.0, 1.0], frequency=50.0)
    np.testing.assert_allclose(d.amplitudes, [0.5, 0.5])
    with pytest.raises(inshape.UsageError, match="a spec or a frequency"):
        inshape.Design.from_impulses([0.0], [1.0], SPECS / "zv.toml", frequency=40.0)
    with pytest.raises(inshape.UsageError, match="first impulse must be at time 0"):
        inshape.Design.from_impulses([0.01], [1.0], frequency=40.0)
    with pytest.raises(inshape.UsageError, match="frequency"):
        inshape.Design.from_impulses([0.0], [1.0], frequency=-40.0)


def test_fits_are_values_in_ascending_powers():
    s = inshape.sweep("ei2", np.linspace(0.0, 0.2, 9), fit=3)
    f = s.fit
    assert pickle.loads(pickle.dumps(f)) == f
    assert f != inshape.sweep("ei2", np.linspace(0.0, 0.2, 9), fit=2).fit
    d = f.to_dict()
    assert d["powers"] == "ascending" and d["degree"] == 3
    np.testing.assert_array_equal(d["coefficients"]["times"], f.time_coefficients)
    assert "ascending powers" in repr(f) and "degree 3" in repr(f)
    # numpy.polynomial's order reproduces the rows within the stated error;
    # numpy.polyval's (descending) does not.
    from numpy.polynomial import polynomial as P
    zeta, t2 = s.dampings[-1], s.times[-1, 1]
    assert abs(P.polyval(zeta, f.time_coefficients[0]) - t2) <= f.max_time_error
    assert abs(np.polyval(f.time_coefficients[0], zeta) - t2) > 100 * f.max_time_error
    # Each getter returns a fresh array.
    f.time_coefficients[0, 0] = 99.0
    assert f.time_coefficients[0, 0] != 99.0


def test_pareto_fronts_are_values():
    hz = np.arange(1, 129) * 1.5625
    psd = 1 / ((1 - (hz / 45) ** 2) ** 2 + (0.2 * hz / 45) ** 2)
    front = inshape.tune({"freq": hz, "psd": psd}, axis="x").front
    assert len(front) == front.smoothing_mm.shape[0] > 0
    assert pickle.loads(pickle.dumps(front)) == front
    d = front.to_dict()
    assert set(d) == {"smoothing_mm", "vibrations", "vibrations_centroid", "max_accel_mm_s2"}
    np.testing.assert_array_equal(d["vibrations"], front.vibrations)
    assert repr(front).startswith(f"<inshape.ParetoFront {len(front)} points")


def test_a_string_naming_a_file_is_a_path(tmp_path, monkeypatch):
    assert inshape.design(str(SPECS / "zv.toml")) == inshape.design(SPECS / "zv.toml")
    monkeypatch.chdir(tmp_path)
    (tmp_path / "mine.toml").write_text((SPECS / "zv.toml").read_text())
    assert inshape.design("mine.toml") == inshape.design(SPECS / "zv.toml")
    for missing in ("x.toml", "specs/none.toml", "nowhere/spec"):
        with pytest.raises(inshape.SpecError) as e:
            inshape.design(missing)
        assert e.value.code == "inshape::spec::unreadable"
        assert f"`{missing}` names no file" in str(e.value)
    # One line of TOML is still TOML.
    with pytest.raises(inshape.SpecError) as e:
        inshape.design("name = 'x'")
    assert e.value.code == "inshape::spec::missing_key"
    # check takes the same forms.
    assert inshape.check("mine.toml", [0.0, 0.0125], [0.5, 0.5]).failures is not None
