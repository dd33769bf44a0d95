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

# The web server's browser tests need Debian's chromium and chromium-driver;
# without them they pass with a notice (CI installs them and sets
# INSHAPE_BROWSER_TESTS=required, which makes a missing browser a failure).
if ! { command -v chromium >/dev/null || command -v chromium-browser >/dev/null; } ||
    ! command -v chromedriver >/dev/null; then
    if [ "${INSHAPE_BROWSER_TESTS:-}" = required ]; then
        echo "INSHAPE_BROWSER_TESTS=required, but chromium or chromedriver is missing" >&2
        exit 1
    fi
    echo "***************************************************************************" >&2
    echo "*** NOTICE: chromium/chromedriver not found: the browser tests of        ***" >&2
    echo "*** inshape serve (inshape-cli/tests/serve_browser.rs) are SKIPPED.      ***" >&2
    echo "*** Install them: apt-get install chromium chromium-driver               ***" >&2
    echo "***************************************************************************" >&2
fi

cargo test --release

"$venv/bin/python" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps ./inshape-python
INSHAPE_REQUIRE_MYPY=1 "$venv/bin/python" -m pytest inshape-python/tests
