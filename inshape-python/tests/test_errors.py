"""Library errors as exceptions: codes, key, file, line and column, hints,
and str() the CLI's message."""

import builtins
import pathlib
import subprocess

import pytest

import inshape
from conftest import SPECS

BAD_DAMPING = """[[mode]]
frequency = 50.0
damping = 1.5

[curve]
humps = 2
limit = 0.05
"""


def test_toml_text_errors_carry_line_and_column():
    with pytest.raises(inshape.SpecError) as e:
        inshape.design(BAD_DAMPING)
    err = e.value
    assert err.code == "inshape::spec::out_of_range"
    assert err.key == "mode[0].damping"
    assert (err.line, err.column) == (3, BAD_DAMPING.splitlines()[2].index("1.5") + 1)
    assert err.file == "<string>"
    assert str(err) == "<string>:3:11: `mode[0].damping`: 1.5 is outside [0, 1)"
    assert "damping ratio" in err.hint
    assert isinstance(err, inshape.Error)


def test_path_errors_name_the_file_as_the_cli_does(tmp_path, monkeypatch, cli):
    monkeypatch.chdir(tmp_path)  # a short name: the CLI wraps long lines
    path = pathlib.Path("bad.toml")
    path.write_text(BAD_DAMPING)
    with pytest.raises(inshape.SpecError) as e:
        inshape.design(path)
    assert e.value.file == str(path) and e.value.line == 3
    assert str(e.value).startswith(f"{path}:3:11: ")
    run = subprocess.run([cli, "design", str(path)], capture_output=True, text=True)
    assert run.returncode == 1
    assert str(e.value) in run.stderr and e.value.code in run.stderr


def test_dict_errors_carry_codes_and_keys():
    spec = {"mode": [{"frequency": 50.0, "damping": 1.5}], "curve": {"humps": 2, "limit": 0.05}}
    with pytest.raises(inshape.SpecError) as e:
        inshape.design(spec)
    assert e.value.code == "inshape::spec::out_of_range"
    assert e.value.key == "mode[0].damping"
    assert e.value.line is None and e.value.column is None and e.value.file is None
    assert str(e.value) == "`mode[0].damping`: 1.5 is outside [0, 1)"
    with pytest.raises(inshape.SpecError) as e:
        inshape.design({"mode": [{"frequency": 50.0, "damping": None}]})
    assert e.value.code == "inshape::spec::wrong_type" and e.value.key == "mode[0].damping"
    with pytest.raises(inshape.SpecError) as e:
        inshape.design({"mode": [{"frequency": 50.0}], "curve": {"humps": 2}})
    assert e.value.code == "inshape::spec::missing_key"


@pytest.mark.parametrize(
    "text, code, line",
    [
        ("[[mode]\n", "inshape::spec::syntax", 1),
        ("[[mode]]\nfrequency = 50.0\ncolour = 1\n", "inshape::spec::unknown_key", 3),
        ("[[mode]]\nfrequency = 'fifty'\n", "inshape::spec::wrong_type", 2),
        ("[[mode]]\nfrequency = 50.0\n[curve]\nhumps = 2\nlimit = 0.05\nderivatives = 1\n",
         "inshape::spec::conflict", None),
    ],
)
def test_error_codes(text, code, line):
    with pytest.raises(inshape.SpecError) as e:
        inshape.design(text)
    assert e.value.code == code
    if line is not None:
        assert e.value.line == line


def test_unreadable_file():
    with pytest.raises(inshape.SpecError) as e:
        inshape.design(pathlib.Path("/nonexistent/spec.toml"))
    assert e.value.code == "inshape::spec::unreadable"
    assert "/nonexistent/spec.toml" in str(e.value)


def test_not_certified_carries_the_design():
    # Table 1's fit of the damped two-hump EI overshoots V slightly.
    with pytest.raises(inshape.NotCertified) as e:
        inshape.builtin("ei2", 50.0, 0.1, fit="paper")
    d = e.value.design
    assert isinstance(d, inshape.Design) and not d.certificate.passed
    assert d.certificate.failures and d.certificate.max_excess > 0
    assert e.value.code == "inshape::certify::failed"
    assert "fails its certificate" in str(e.value)
    # A band wider than the two-hump EI's insensitivity: the band shaper comes back uncertified.
    spec = {
        "mode": [{"frequency": 50.0, "damping": 0.1}],
        "curve": {"humps": 2, "limit": 0.05},
        "band": [{"ratio": [0.5, 1.5], "limit": 0.05}],
    }
    with pytest.raises(inshape.NotCertified) as e:
        inshape.design(spec)
    assert e.value.design.method == "conic"


def test_infeasible_bands_are_solve_errors():
    spec = {
        "mode": [{"frequency": 50.0}],
        "band": [{"ratio": [0.2, 3.0], "limit": 0.001}],
        "grid": {"step": 0.05, "max_duration": 1.0},
    }
    with pytest.raises(inshape.SolveError) as e:
        inshape.design(spec)
    assert e.value.code == "inshape::solve::infeasible"
    assert "max_duration" in e.value.hint
    assert not isinstance(e.value, inshape.TimeoutError)


def test_timeouts(long_spec):
    with pytest.raises(inshape.TimeoutError) as e:
        inshape.design(long_spec, timeout=0.3)
    assert isinstance(e.value, builtins.TimeoutError)
    assert isinstance(e.value, inshape.SolveError)
    assert e.value.code == "inshape::solve::timed_out"
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="timeout"):
            inshape.design(long_spec, timeout=bad)


def test_wrong_spec_types():
    for bad in (b"[[mode]]", 3, None, ["mode"]):
        with pytest.raises(TypeError, match="spec must be"):
            inshape.design(bad)


@pytest.fixture
def long_spec():
    from conftest import LONG_SPEC

    return LONG_SPEC


def test_one_class_per_kind_of_fault():
    # The same out-of-range damping as an argument of any function is a
    # UsageError; inside a spec, a SpecError; both are ValueErrors.
    d = inshape.builtin("zv", 50.0)
    as_arguments = [
        lambda: inshape.builtin("zv", 50.0, 1.5),
        lambda: inshape.vibration(d, [50.0], damping=1.5),
        lambda: inshape.vibration([0.0, 0.01], [0.5, 0.5], [50.0], 1.5),
        lambda: inshape.simulate(d, [1e5], plant_damping=1.5),
        lambda: inshape.Design.from_impulses([0.0], [1.0], frequency=50.0, damping=1.5),
    ]
    for call in as_arguments:
        with pytest.raises(inshape.UsageError) as e:
            call()
        assert isinstance(e.value, ValueError) and "1.5" in str(e.value)
        assert e.value.code.startswith("inshape::") and e.value.hint
    with pytest.raises(inshape.SpecError) as e:
        inshape.design({"mode": [{"frequency": 50.0, "damping": 1.5}], "curve": {"derivatives": 0}})
    assert isinstance(e.value, ValueError)


@pytest.mark.parametrize("call, name", [
    (lambda: inshape.builtin("zv", "50"), "frequency"),
    (lambda: inshape.builtin(5, 50.0), "name"),
    (lambda: inshape.builtin("zv", 50.0, limit="x"), "limit"),
    (lambda: inshape.builtin("ei", 50.0, humps="2"), "humps"),
    (lambda: inshape.builtin("ei2", 50.0, fit=3), "fit"),
    (lambda: inshape.design(SPECS / "zv.toml", timeout="1"), "timeout"),
    (lambda: inshape.insensitivity(inshape.builtin("zv", 50.0), "x"), "limit"),
    (lambda: inshape.sweep("ei2", [0.0], fit=1.5), "fit"),
    (lambda: inshape.simulate(inshape.builtin("zv", 50.0), [1.0], mass="1"), "mass"),
    (lambda: inshape.simulate(inshape.builtin("zv", 50.0), [1.0], dt=[1]), "dt"),
    (lambda: inshape.tune("x.csv", drift="0.1"), "drift"),
    (lambda: inshape.tune("x.csv", firmware=1), "firmware"),
    (lambda: inshape.builtin("zv", 50.0).apply([1.0], None), "dt"),
    (lambda: inshape.builtin("zv", 50.0).to_klipper(1), "axis"),
    (lambda: inshape.vibration([0.0], [1.0], [1.0], damping="x"), "damping"),
])
def test_type_errors_name_their_argument(call, name):
    with pytest.raises(TypeError) as e:
        call()
    assert str(e.value).startswith(f"{name} must be "), str(e.value)


def test_integer_arguments_out_of_range_are_usage_errors_not_overflow():
    for call, text in [
        (lambda: inshape.builtin("ei", 50.0, humps=-1), "humps = -1 is not a number of humps (1 to 16)"),
        (lambda: inshape.builtin("ei", 50.0, humps=0), "`humps` must be at least 1"),
        (lambda: inshape.sweep("ei2", [0.0, 0.1], fit=-1), "fit = -1 is not a polynomial degree"),
        (lambda: inshape.sweep("ei", [0.0], humps=-3), "humps = -3"),
    ]:
        with pytest.raises(inshape.UsageError) as e:
            call()
        assert text in str(e.value) and not isinstance(e.value, OverflowError)


def test_numbers_in_messages_are_written_as_python_writes_them():
    with pytest.raises(inshape.UsageError) as e:
        inshape.design(SPECS / "zv.toml", timeout=-1)
    assert "`timeout` = -1 is not" in str(e.value) and "-1e0" not in str(e.value)
    with pytest.raises(inshape.UsageError) as e:
        inshape.vibration([0.0, 0.01], [0.5, 0.5], [50.0], 1e300)
    assert "1e+300" in str(e.value)
    with pytest.raises(inshape.UsageError) as e:
        inshape.insensitivity(inshape.builtin("zv", 50.0), -1.0)
    assert "not -1.0" in str(e.value)


def test_dict_specs_that_contain_themselves_or_nest_too_deep():
    r = {"mode": []}
    r["mode"].append(r)
    with pytest.raises(inshape.SpecError) as e:
        inshape.design(r)
    assert e.value.code == "inshape::spec::wrong_type" and e.value.key == "mode[0]"
    assert "contains itself" in str(e.value)
    deep = x = {}
    for _ in range(10_000):
        x["a"] = {}
        x = x["a"]
    with pytest.raises(inshape.SpecError, match="nested more than 32"):
        inshape.design(deep)
    # The same list used twice (not inside itself) is fine.
    ratio = [0.8, 1.2]
    d = inshape.design({
        "mode": [{"frequency": 50.0}],
        "band": [{"ratio": ratio, "limit": 0.05}, {"ratio": ratio, "limit": 0.05, "damping": [0.0, 0.05]}],
    })
    assert d.certificate.passed and len(d.certificate.bands) == 2
