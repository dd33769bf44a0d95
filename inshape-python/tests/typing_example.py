"""A script as a user writes it, checked by `mypy --strict` against the
package's stubs (tests/test_typing.py) and also run, so it stays true.

Run from the repository root: it reads the shipped specs and recordings.
"""

import pickle
from pathlib import Path
from typing import List, Optional

import numpy as np
import numpy.typing as npt

import inshape

SPECS = Path("specs")


def design_or_explain(spec: str) -> Optional[inshape.Design]:
    try:
        return inshape.design(spec)
    except inshape.SpecError as e:
        # Optional[int] attributes: narrowing them is not unreachable code.
        if e.line is not None and e.column is not None:
            print(f"{e.file}:{e.line}:{e.column}: {e.code}")
        return None
    except inshape.NotCertified as e:
        if e.design is not None:
            print(e.design.certificate.failures)
        return None


def main() -> None:
    d = inshape.design(SPECS / "two-hump-ei.toml")
    times: npt.NDArray[np.float64] = d.times
    total: float = float(d.amplitudes.sum())
    assert len(d) == times.shape[0] and abs(total - 1.0) < 1e-12
    assert design_or_explain("[[mode]]\nfrequency = 50.0\ndamping = 1.5\n") is None
    assert design_or_explain(str(SPECS / "zv.toml")) is not None

    zv = inshape.builtin("zv", 50.0, humps=None)
    same: inshape.Design = pickle.loads(pickle.dumps(zv))
    assert same == zv and zv.to_dict()["name"] == "zv"
    mine = inshape.Design.from_impulses([0.0, 0.01], [0.5, 0.5], frequency=50.0)
    assert mine.certificate.passed

    v = inshape.vibration(d, np.linspace(30.0, 70.0, 401))
    assert float(v.max()) <= 1.0
    band = inshape.insensitivity(d, 0.05)
    width: float = band.high - band.low
    assert width > 0

    s = inshape.sweep("ei2", [0.0, 0.05, 0.1], fit=2)
    if s.fit is not None:
        rows: npt.NDArray[np.float64] = s.fit.time_coefficients
        assert rows.shape[1] == 3

    sim = inshape.simulate(zv, [1.0e5], dt=1e-5)
    assert sim.residual.shape == (1,)

    try:
        inshape.builtin("ei", 50.0, humps=-1)
    except inshape.UsageError as e:
        hint: str = e.hint
        assert hint

    r = inshape.tune("tests/data/calibration_data_x_synthetic.csv")
    warnings: List[str] = r.warnings
    print(len(warnings), r.recommendation.name, len(r.front))
    try:
        inshape.tune({"accel": np.ones(10)})
    except inshape.InputError as e:
        if e.line is None:
            print(e.code)


if __name__ == "__main__":
    main()
