"""The stubs are what the package is: `mypy --strict` on a script written as
a user writes it (tests/typing_example.py, also run here), and stubtest
comparing every stub with the runtime objects."""

import os
import pathlib
import subprocess
import sys

import pytest

import inshape
from conftest import REPO

EXAMPLE = pathlib.Path(__file__).with_name("typing_example.py")


@pytest.fixture(scope="module")
def mypy():
    """mypy, which test.sh installs; INSHAPE_REQUIRE_MYPY=1 (set by test.sh)
    makes its absence a failure instead of a skip."""
    try:
        import mypy  # noqa: F401
    except ImportError:
        if os.environ.get("INSHAPE_REQUIRE_MYPY"):
            pytest.fail("mypy is not installed (test.sh installs it with pip)")
        pytest.skip("mypy is not installed")
    return [sys.executable, "-m"]


def run(args, **kwargs):
    return subprocess.run(args, capture_output=True, text=True, cwd=REPO, **kwargs)


def test_a_users_script_passes_mypy_strict(mypy):
    out = run(mypy + ["mypy", "--strict", "--warn-unreachable", "--no-incremental", str(EXAMPLE)])
    assert out.returncode == 0, out.stdout + out.stderr


def test_mypy_catches_a_wrong_use(mypy, tmp_path):
    # The stubs must be precise enough to fail: Optional attributes used as
    # ints, a str where a float goes, a method that does not exist.
    bad = tmp_path / "bad.py"
    bad.write_text(
        "import inshape\n"
        "def f(e: inshape.SpecError) -> int:\n"
        "    return e.line + 1\n"
        "inshape.builtin('zv', '50')\n"
        "inshape.design('x').to_klipper_mainlin()\n"
    )
    out = run(mypy + ["mypy", "--strict", "--no-incremental", str(bad)])
    assert out.returncode == 1
    assert 'Unsupported operand types for + ("None" and "int")' in out.stdout, out.stdout
    assert 'Argument 2 to "builtin" has incompatible type "str"; expected "float"' in out.stdout, out.stdout
    assert '"Design" has no attribute "to_klipper_mainlin"' in out.stdout, out.stdout


def test_stubs_match_the_runtime(mypy):
    out = run(mypy + ["mypy.stubtest", "inshape"])
    assert out.returncode == 0, out.stdout + out.stderr


def test_the_example_script_runs():
    out = run([sys.executable, str(EXAMPLE)])
    assert out.returncode == 0, out.stdout + out.stderr


def test_native_classes_are_final():
    for cls in (inshape.Design, inshape.Fit, inshape.ParetoFront, inshape.Certificate):
        with pytest.raises(TypeError):
            type("Sub", (cls,), {})
