"""inshape.tune against the CLI's JSON on the shipped recording and spectrum,
arrays against files, the front as arrays, error mapping and Ctrl-C."""

import gzip
import json
import subprocess
import time

import numpy as np
import pytest

import inshape
from conftest import REPO, cpu_after_interrupt, ctrl_c_when_busy, eq1

DATA = REPO / "tests" / "data"
RECORDING = DATA / "raw_data_x_synthetic.csv.gz"
SPECTRUM = DATA / "calibration_data_x_synthetic.csv"


@pytest.fixture(scope="module")
def spectrum_result():
    return inshape.tune(SPECTRUM)


@pytest.fixture(scope="module")
def recording_result():
    return inshape.tune(str(RECORDING))


def cli_json(cli, path, *args):
    out = subprocess.run(
        [str(cli), "tune", str(path), "--format", "json", *args],
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(out.stdout)


def test_spectrum_tune_is_the_clis_json(cli, spectrum_result):
    assert json.loads(spectrum_result.to_json()) == cli_json(cli, SPECTRUM)


def test_recording_tune_is_the_clis_json(cli, recording_result):
    assert json.loads(recording_result.to_json()) == cli_json(cli, RECORDING)


def test_firmware_option_is_the_clis(cli):
    r = inshape.tune(SPECTRUM, firmware="klipper-fork", drift=0.05)
    assert json.loads(r.to_json()) == cli_json(
        cli, SPECTRUM, "--firmware", "klipper-fork", "--drift", "0.05"
    )


def test_firmware_all_is_the_clis_and_lists_what_each_firmware_gets(cli, spectrum_result):
    r = inshape.tune(SPECTRUM, firmware="all")
    j = cli_json(cli, SPECTRUM, "--firmware", "all")
    assert json.loads(r.to_json()) == j
    assert r.firmware == "all" and j["options"]["firmware"] == "all"
    assert r.config is None and "all" in r.config_problem
    assert all(c.config is None for c in r.candidates)
    # The same recommendations as a tune for one firmware, by name.
    assert list(r.recommendations) == ["klipper", "klipper-fork", "rrf", "rrf35", "marlin"]
    for rec in j["recommendations"]:
        got = r.recommendations[rec["firmware"]]
        candidate_matches(got, j["candidates"][rec["candidate_index"]])
    assert r.recommendations["klipper"].name == spectrum_result.recommended


def candidate_matches(c, j):
    assert c.name == j["name"]
    assert c.frequency_hz == j["frequency_hz"]
    for key in ("damping", "vibrations", "vibrations_centroid", "smoothing_mm", "duration_s"):
        assert getattr(c, key) == j[key], key
    assert c.max_accel_mm_s2 == j["max_accel_mm_s2"]
    impulses = j["shaper"]["impulses"]
    assert c.times.tolist() == [i["time"] for i in impulses]
    assert c.amplitudes.tolist() == [i["amplitude"] for i in impulses]
    assert len(c) == len(impulses)


def test_attributes_are_the_json_fields(spectrum_result):
    r = spectrum_result
    j = json.loads(r.to_json())
    assert [p.frequency_hz for p in r.peaks] == [p["frequency_hz"] for p in j["peaks"]]
    assert [p.damping for p in r.peaks] == [p["damping"] for p in j["peaks"]]
    assert len(r.candidates) == len(j["candidates"])
    for c, cj in zip(r.candidates, j["candidates"]):
        candidate_matches(c, cj)
    candidate_matches(r.fixed_pick, j["fixed_pick"])
    candidate_matches(r.custom, j["custom"])
    for c, cj in zip(r.pareto, j["pareto"]):
        candidate_matches(c, cj)
    assert r.recommended == j["recommended"]
    assert r.warnings == j["warnings"]
    assert r.recommendation.name == r.recommended


def test_front_arrays_are_the_pareto_points(spectrum_result):
    r = spectrum_result
    f = r.front
    assert 3 <= len(r.pareto) <= 20
    for key in ("smoothing_mm", "vibrations", "vibrations_centroid", "max_accel_mm_s2"):
        values = getattr(f, key)
        assert values.dtype == np.float64 and values.shape == (len(r.pareto),)
        assert values.tolist() == [getattr(c, key) for c in r.pareto]
    assert np.all(np.diff(f.smoothing_mm) >= 0)
    # No point is dominated by another: by increasing smoothing, V_c falls.
    assert np.all(np.diff(f.smoothing_mm) > 0)
    assert np.all(np.diff(f.vibrations_centroid) < 0)


def test_measures_are_recomputed_from_the_spectrum(spectrum_result):
    # Remaining vibrations from their definition (hinge sum over the bins
    # <= 200 Hz, threshold max/20, worst case over three dampings, eq. 1 with
    # the clock at the last impulse) on the file's psd_xyz column, written
    # here in NumPy.
    data = np.genfromtxt(SPECTRUM, delimiter=",", names=True, usecols=(0, 4))
    keep = data["freq"] <= 200.0
    f, psd = data["freq"][keep], data["psd_xyz"][keep]
    thr = psd.max() / 20.0
    excess = np.maximum(psd - thr, 0.0).sum()
    c = spectrum_result.fixed_pick
    t, a = c.times, c.amplitudes
    vib = max(
        np.maximum(eq1(t, a, f, z) / a.sum() * psd - thr, 0.0).sum() / excess
        for z in (0.075, 0.1, 0.15)
    )
    assert abs(vib - c.vibrations) <= 1e-9 * max(vib, 1e-3)
    # Smoothing: the larger corner offset about the centroid at 5000 mm/s^2, 5 mm/s.
    ts = (a * t).sum()
    d = t - ts
    o90 = np.sqrt(2) * (a * (5.0 + 2500.0 * d) * d)[d >= 0].sum()
    o180 = (a * 2500.0 * d**2).sum()
    assert abs(max(o90, o180) - c.smoothing_mm) <= 1e-12


def test_config_lines_follow_the_firmware(spectrum_result):
    r = spectrum_result
    assert r.firmware == "klipper" and r.axis == "x"
    pick = r.fixed_pick
    lines = pick.config.splitlines()
    assert lines[:2] == ["[input_shaper]", f"shaper_type_x: {pick.name}"]
    # Plain decimals, as the firmware reads them.
    assert lines[2].startswith("shaper_freq_x: ")
    assert float(lines[2].split(": ")[1]) == pick.frequency_hz
    assert lines[3] == "damping_ratio_x: 0.1"
    assert pick.config_problem is None
    assert r.config == r.recommendation.config
    assert r.axes == {} and r.shared is None
    # Mainline Klipper runs no custom shaper.
    assert r.custom.config is None
    assert "named and parameterised families" in r.custom.config_problem
    rrf = inshape.tune(SPECTRUM, firmware="rrf", axis="y")
    assert rrf.axis == "y"
    assert rrf.custom.config.strip().splitlines()[-1].startswith('M593 P"custom" H')


def test_both_axes_are_the_clis_json(cli):
    y = DATA / "calibration_data_y_synthetic.csv"
    r = inshape.tune([SPECTRUM, y])
    out = subprocess.run(
        [str(cli), "tune", str(SPECTRUM), str(y), "--format", "json"],
        capture_output=True, text=True, check=True,
    )
    assert json.loads(r.to_json()) == json.loads(out.stdout)
    assert sorted(r.axes) == ["x", "y"] and r.shared is None
    assert r.axes["y"].axis == "y"
    assert "shaper_type_x:" in r.config and "shaper_type_y:" in r.config
    assert r.config.count("[input_shaper]") == 1
    shared = inshape.tune([SPECTRUM, y], firmware="rrf")
    assert shared.shared is not None
    assert shared.config.startswith(";") and "M593" in shared.config


def test_without_an_axis_no_config_is_written():
    r = inshape.tune(read_spectrum_arrays())
    assert r.axis is None and r.config is None
    assert "--axis" in r.config_problem
    assert all(c.config is None for c in r.candidates)


def read_spectrum_arrays():
    data = np.genfromtxt(SPECTRUM, delimiter=",", names=True, usecols=(0, 4))
    return {"freq": data["freq"], "psd": data["psd_xyz"]}


def test_spectrum_arrays_equal_the_file(spectrum_result):
    # The file carries `shapers:` columns, so its psd_xyz is used as written,
    # as a "psd" array is.
    r = inshape.tune(read_spectrum_arrays(), axis="x")
    a, b = json.loads(r.to_json()), json.loads(spectrum_result.to_json())
    # Only what was given differs: the source's name and the --axis echoed.
    assert a["datasets"] == [{"name": "<arrays>", "normalisation": "as_written"}]
    assert b["datasets"][0]["normalisation"] == "in_file"
    assert a["options"]["axis"] == "x" and b["options"]["axis"] is None
    for j in (a, b):
        del j["datasets"], j["options"]
    assert a == b


def test_recording_arrays_equal_the_file(recording_result):
    with gzip.open(RECORDING, "rt") as f:
        rows = np.loadtxt(f, delimiter=",", comments="#")
    data = {
        "time": rows[:, 0],
        "accel_x": rows[:, 1],
        "accel_y": rows[:, 2],
        "accel_z": rows[:, 3],
    }
    r = inshape.tune([data], axis="x")
    a, b = json.loads(r.to_json()), json.loads(recording_result.to_json())
    assert a["datasets"][0]["name"] == "<arrays>"
    for j in (a, b):
        del j["datasets"], j["options"]
    assert a == b
    # Strided views are accepted (copied), not refused.
    strided = {k: np.repeat(v, 2)[::2] for k, v in data.items()}
    assert inshape.tune(strided, axis="x").fixed_pick.name == r.fixed_pick.name


def test_arrays_without_axis_warn_and_get_no_config():
    r = inshape.tune(read_spectrum_arrays())
    assert r.axis is None and r.config is None
    assert any("axis" in w for w in r.warnings)


def test_a_malformed_file_is_an_input_error_with_its_place(tmp_path):
    text = RECORDING.read_bytes()
    lines = gzip.decompress(text).decode().splitlines()
    lines[2] = "1234.500313,abc,0.0,9844.9"
    bad = tmp_path / "raw_data_x_bad.csv"
    bad.write_text("\n".join(lines[:2000]) + "\n")
    with pytest.raises(inshape.InputError) as e:
        inshape.tune(bad)
    err = e.value
    assert err.code == "inshape::tune::number"
    assert (err.file, err.line, err.column) == (str(bad), 3, 13)
    assert str(err).startswith(f"{bad}:3:13: ")
    assert err.hint
    assert isinstance(err, ValueError) and isinstance(err, inshape.Error)


def test_input_errors_of_files_and_arrays():
    with pytest.raises(inshape.InputError) as e:
        inshape.tune(DATA / "no_such_file.csv")
    assert e.value.code == "inshape::tune::unreadable"
    assert e.value.line is None
    f = np.arange(0.0, 200.0, 1.5625)
    psd = np.exp(-(((f - 40.0) / 3.0) ** 2))
    with pytest.raises(inshape.InputError) as e:
        inshape.tune({"freq": f[::-1], "psd": psd})
    assert e.value.code == "inshape::tune::order"
    assert e.value.file == "<arrays>"
    assert "bin 1" in str(e.value)
    with pytest.raises(inshape.InputError) as e:
        inshape.tune({"freq": f, "psd": -psd})
    assert e.value.code == "inshape::tune::number"
    t = np.arange(1000) / 3200.0
    with pytest.raises(inshape.InputError) as e:
        inshape.tune({"time": t * 1000.0, "accel": np.sin(t)})
    assert e.value.code == "inshape::tune::sample_rate"
    with pytest.raises(inshape.InputError) as e:
        inshape.tune([RECORDING, SPECTRUM])
    assert e.value.code == "inshape::tune::mixed_kinds"


def test_wrong_arguments_are_value_and_type_errors():
    f = np.arange(0.0, 200.0, 1.5625)
    with pytest.raises(ValueError, match="finite"):
        inshape.tune({"freq": f, "psd": np.full_like(f, np.nan)})
    with pytest.raises(ValueError, match="unknown key"):
        inshape.tune({"freq": f, "power": f})
    with pytest.raises(ValueError, match="either"):
        inshape.tune({"time": f, "accel_x": f})
    with pytest.raises(ValueError, match="1-D"):
        inshape.tune({"freq": f, "psd": np.ones((2, len(f)))})
    with pytest.raises(ValueError, match="empty"):
        inshape.tune([])
    with pytest.raises(TypeError):
        inshape.tune(42)
    with pytest.raises(inshape.UsageError, match="firmware"):
        inshape.tune(SPECTRUM, firmware="grbl")
    with pytest.raises(inshape.UsageError, match="drift"):
        inshape.tune(SPECTRUM, drift=0.5)
    with pytest.raises(ValueError):
        inshape.tune(SPECTRUM, psd="w")
    with pytest.raises(inshape.UsageError, match="timeout"):
        inshape.tune(SPECTRUM, timeout=-1.0)


def interrupted(call):
    """Seconds from a Ctrl-C pressed during `call` to its KeyboardInterrupt."""
    with ctrl_c_when_busy() as ctrl_c:
        with pytest.raises(KeyboardInterrupt):
            call()
    return time.monotonic() - ctrl_c.sent


def test_keyboard_interrupt_stops_a_tune():
    # The widest drift with custom shapers designed too: 3.3 s of CPU time
    # on the reference machine, the Ctrl-C comes after 0.4 s of it.
    late = interrupted(lambda: inshape.tune(RECORDING, firmware="klipper-fork", drift=0.2))
    assert late < 10.0, late
    # The tune stopped too (between conic solves), not only the call: no
    # thread of this process keeps computing.
    assert cpu_after_interrupt() < 0.5


def test_keyboard_interrupt_stops_a_sweep():
    # 18,000 members of 16-hump EI (with the fit's midpoints): about 20 s of
    # CPU time on the reference machine.
    dampings = np.linspace(0.0, 0.25, 9000)
    late = interrupted(lambda: inshape.sweep("ei", dampings, humps=16, fit=2))
    assert late < 10.0, late
    assert cpu_after_interrupt() < 0.5


def test_a_sweep_past_its_timeout_keeps_what_it_solved():
    # About 0.4 s of work on 2 cores, the most members a sweep takes.
    s = inshape.sweep("ei3", np.linspace(0.0, 0.25, 9999), fit=None, timeout=0.1)
    assert 0 < len(s.dampings) < 9999
    assert s.stopped is not None
