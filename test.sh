#!/usr/bin/env bash
# The whole test suite: the Rust workspace's tests, then the Python package
# (built and installed with pip into a virtual environment) under pytest.
# Needs only the Rust toolchain, Python 3 (>= 3.9) and pip (which fetches
# maturin, pytest, NumPy and mypy, the last for the stubs' tests).
set -euo pipefail
cd "$(dirname "$0")"

# The package build reuses what cargo test compiled.
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$PWD/target}"
venv="${INSHAPE_TEST_VENV:-$PWD/.venv-test}"
python="${PYTHON:-python3}"

if [ ! -x "$venv/bin/python" ]; then
    # Some distributions ship Python without the venv module; virtualenv
    # from pip does the same job there.
    "$python" -m venv "$venv" || {
        "$python" -m pip install --quiet --user virtualenv &&
            "$python" -m virtualenv "$venv"
    }
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check maturin pytest numpy mypy

cargo test --release

"$venv/bin/python" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps ./inshape-python
INSHAPE_REQUIRE_MYPY=1 "$venv/bin/python" -m pytest inshape-python/tests
