"""design(): the three spec forms, the exports (the CLI's exact text), the
certificate, and the round trip design -> to_json -> check."""

import json
import pathlib
import subprocess

import numpy as np
import pytest

import inshape
from conftest import SPECS, eq1

TWO_HUMP = SPECS / "two-hump-ei.toml"

# specs/two-hump-ei.toml as a dict (its keys, without the comments).
TWO_HUMP_DICT = {
    "name": "Two-hump EI, V = 5 %",
    "mode": [{"frequency": 50.0, "damping": 0.1}],
    "curve": {"humps": 2, "limit": 0.05},
}


def test_spec_file_is_what_the_dict_says():
    tomllib = pytest.importorskip("tomllib")
    parsed = tomllib.loads(TWO_HUMP.read_text())
    parsed.pop("description", None)
    parsed.get("solver", {}).clear()
    assert {k: v for k, v in parsed.items() if v} == TWO_HUMP_DICT


def test_toml_text_path_and_dict_give_the_same_design():
    from_path = inshape.design(TWO_HUMP)
    from_text = inshape.design(TWO_HUMP.read_text())
    from_dict = inshape.design(TWO_HUMP_DICT)
    for d in (from_text, from_dict):
        np.testing.assert_array_equal(d.times, from_path.times)
        np.testing.assert_array_equal(d.amplitudes, from_path.amplitudes)
        assert d.to_json() == from_path.to_json()
    assert from_path.certificate.passed and len(from_path) == 4
    assert from_path.name == "Two-hump EI, V = 5 %"


def test_dict_values_may_be_numpy_scalars_and_tuples():
    spec = {
        "mode": (({"frequency": np.float64(50.0), "damping": np.float32(0.1)}),),
        "curve": {"humps": np.int64(2), "limit": 0.05},
    }
    d = inshape.design(spec)
    np.testing.assert_allclose(d.times, inshape.design(TWO_HUMP_DICT).times, atol=1e-9)
    # A NumPy bool is a TOML boolean; a numeric string is no number.
    with pytest.raises(inshape.SpecError) as e:
        inshape.design({"mode": [{"frequency": np.bool_(True)}]})
    assert e.value.code == "inshape::spec::wrong_type"
    with pytest.raises(inshape.SpecError) as e:
        inshape.design({"mode": [{"frequency": "50"}]})
    assert e.value.code == "inshape::spec::wrong_type"
    with pytest.raises(inshape.SpecError) as e:
        inshape.design({"mode": [{"frequency": 2**70}]})
    assert e.value.code == "inshape::spec::wrong_type" and "too large" in str(e.value)
    with pytest.raises(inshape.SpecError) as e:
        inshape.design({"mode": [{"frequency": 50.0}], 3: 1})
    assert e.value.code == "inshape::spec::wrong_type"


def test_design_is_certified_against_eq_1():
    d = inshape.design(TWO_HUMP)
    c = d.certificate
    assert c.passed and c.max_excess == 0.0 and c.failures == [] and bool(c)
    assert [round(h.value, 12) for h in c.humps] == [0.05, 0.05]
    for z in c.zeros:
        assert eq1(d.times, d.amplitudes, [50.0 * z.ratio], 0.1)[0] < 1e-9
    assert c.duration_periods == pytest.approx(d.duration * 50.0, rel=1e-12)
    assert c.insensitivity.limit == 0.05 and c.insensitivity.low < 1.0 < c.insensitivity.high
    assert c.bands == []


def test_band_spec_reports_its_band():
    d = inshape.design(SPECS / "si-0.6.toml")
    assert d.method == "conic"
    (band,) = d.certificate.bands
    assert band.margin >= -1e-9 and band.limit == 0.05
    lo, hi = band.ratio
    v = eq1(d.times, d.amplitudes, d.frequency * np.linspace(lo, hi, 20001), d.damping)
    assert v.max() <= band.limit + 1e-6
    assert band.worst_value == pytest.approx(v.max(), abs=1e-6)


def test_json_round_trip_through_check():
    spec = TWO_HUMP
    d = inshape.design(spec)
    doc = json.loads(d.to_json())
    times = [i["time"] for i in doc["impulses"]]
    amplitudes = [i["amplitude"] for i in doc["impulses"]]
    np.testing.assert_allclose(times, d.times, rtol=0, atol=1e-15)
    cert = inshape.check(spec, times, amplitudes)
    assert cert.passed and cert.humps == d.certificate.humps
    # A shaper 3 % too slow misses the zero at the model frequency.
    bad = inshape.check(spec, np.asarray(times) * 1.03, amplitudes)
    assert not bad.passed and bad.failures and bad.max_excess > 0
    # The certificate JSON is check's.
    assert json.loads(cert.to_json())["passed"] is True


def test_check_normalises_amplitudes_with_a_warning():
    zv = inshape.builtin("zv", 40.0, 0.05)  # specs/zv.toml's mode
    with pytest.warns(UserWarning, match="not 1; using them divided by their sum"):
        c = inshape.check(SPECS / "zv.toml", zv.times, 2 * zv.amplitudes)
    assert c.passed


@pytest.mark.parametrize(
    "flag, method",
    [
        ("json", "to_json"),
        ("klipper", "to_klipper"),
        ("klipper-fork", "to_klipper_fork"),
        ("rrf", "to_rrf"),
        ("c", "to_c"),
        ("table", "to_table"),
    ],
)
def test_exports_are_the_cli_text(cli, flag, method):
    d = inshape.design(TWO_HUMP)
    out = subprocess.run(
        [cli, "design", str(TWO_HUMP), "--format", flag, "--quiet"],
        capture_output=True, text=True, check=True,
    ).stdout
    assert getattr(d, method)() == out


def test_builtin_exports_are_the_cli_text(cli):
    d = inshape.builtin("ei2", 40.0, 0.05)
    out = subprocess.run(
        [cli, "design", "--builtin", "ei2", "--frequency", "40", "--damping", "0.05",
         "--format", "json", "--quiet"],
        capture_output=True, text=True, check=True,
    ).stdout
    assert d.to_json() == out


def test_klipper_axes():
    d = inshape.builtin("zvd", 40.0)
    x, y = d.to_klipper_fork(), d.to_klipper_fork("y")
    assert "shaper_type_x: custom" in x and "shaper_a_x:" in x and "_y" not in x.split("\n", 2)[2]
    assert "shaper_type_y: custom" in y and "SHAPER_T_Y=" in y and "shaper_t_x" not in y
    assert x.replace("_x", "_y").replace("_X", "_Y").splitlines()[2:] == y.splitlines()[2:]
    with pytest.raises(ValueError, match="axis"):
        d.to_klipper_fork("z")
    # Mainline: the named type closest to the design, for the axis asked.
    m = d.to_klipper("y")
    assert "shaper_type_y: zvd" in m and "shaper_a_" not in m


def test_builtin_mainline_export_is_the_clis(cli):
    d = inshape.builtin("ei2", 40.0, 0.05)
    out = subprocess.run(
        [cli, "design", "--builtin", "ei2", "--frequency", "40", "--damping", "0.05",
         "--format", "klipper", "--quiet"],
        capture_output=True, text=True, check=True,
    ).stdout
    assert d.to_klipper() == out


def test_firmware_bounds_are_usage_errors():
    # 0.5 Hz ZVD lasts 2 s, beyond the Klipper fork's 0.2 s.
    with pytest.raises(inshape.UsageError, match="0.2 s"):
        inshape.builtin("zvd", 0.5).to_klipper_fork()
    # The fork holds 5 impulses: a 4-hump EI (6) is refused.
    with pytest.raises(inshape.UsageError, match="at most 5 impulses"):
        inshape.builtin("ei", 50.0, humps=4).to_klipper_fork()


def test_every_export_of_a_design_firmware_refuses(cli):
    """A 4-hump EI (6 impulses) is beyond RepRapFirmware's 5: to_rrf raises the
    library's firmware error, and every other writer still gives the CLI's
    text for it (none of them may panic on any design)."""
    d = inshape.builtin("ei", 50.0, humps=4)
    assert len(d) == 6
    with pytest.raises(inshape.UsageError, match="at most 5 impulses") as e:
        d.to_rrf()
    assert e.value.code == "inshape::export::firmware"
    for flag, text in [("json", d.to_json()), ("c", d.to_c()), ("table", d.to_table())]:
        out = subprocess.run(
            [cli, "design", "--builtin", "ei", "--humps", "4", "--frequency", "50",
             "--format", flag, "--quiet"],
            capture_output=True, text=True, check=True,
        ).stdout
        assert text == out, flag
    assert d.to_dict() == json.loads(d.to_json())


def test_apply_matches_shift_and_add():
    d = inshape.builtin("zvd", 13.0, 0.05)
    dt = 0.001
    rng = np.random.default_rng(3)
    x = np.cumsum(rng.normal(size=500))
    y = d.apply(x, dt)
    n_extra = int(np.ceil(d.duration / dt))
    assert y.shape == (len(x) + n_extra,)
    # Reference: sum_i A_i x(t - t_i), x linear between samples, x[0] before, x[-1] after.
    t = np.arange(len(y)) * dt
    ref = sum(a * np.interp(t - ti, np.arange(len(x)) * dt, x) for ti, a in zip(d.times, d.amplitudes))
    np.testing.assert_allclose(y, ref, rtol=0, atol=1e-9)
    # Strided and list input give the same.
    np.testing.assert_array_equal(d.apply(np.repeat(x, 2)[::2], dt), y)
    np.testing.assert_array_equal(d.apply(list(x), dt), y)
    with pytest.raises(ValueError):
        d.apply(x, 0.0)
    with pytest.raises(ValueError):
        d.apply(x.reshape(20, 25), dt)


def test_design_repr_and_immutability():
    d = inshape.builtin("zv", 50.0)
    assert "certified" in repr(d) and "2 impulses" in repr(d)
    with pytest.raises(AttributeError):
        d.frequency = 3.0
    t = d.times
    t[1] = 99.0
    assert d.times[1] == 0.01  # a fresh copy each time
