"""Dam break H/a = 2 against Martin & Moyce (1952): the surge front at three resolutions, and
the stabilization term of Eq. (31) (gamma = 0.01 against gamma = 0) on water volume."""
import sys

import numpy as np
import pytest

from conftest import ROOT, run_script

sys.path.insert(0, str(ROOT / "cases" / "dambreak"))
sys.path.insert(0, str(ROOT / "scripts"))
import front  # noqa: E402
from thermo import read_thermo  # noqa: E402

CASE = ROOT / "cases" / "dambreak" / "in.dambreak"
SHIFT = 0.2  # gate-release delay in T, the allowance, applied at every resolution
A = 0.1      # column width of the case (m)
_runs = {}


@pytest.fixture(scope="module")
def dambreak(isphdem_module, tmp_path_factory):
    """Runs the case once per (res, gamma) in this module and returns (T, Z, thermo)."""
    def get(res, gamma=0.01):
        key = (res, gamma)
        if key not in _runs:
            cwd = tmp_path_factory.mktemp(f"dambreak_{res}_{gamma}")
            run_script(isphdem_module, CASE, cwd,
                       variables={"res": res, "gamma": gamma, "out": "out"})
            T, Z = front.simulated_front(cwd / "out", A, A / res)
            _runs[key] = (T, Z, read_thermo(cwd / "log.run"))
        return _runs[key]
    return get


def front_error_at(dambreak, res):
    T, Z, _ = dambreak(res)
    err = front.front_error(T, Z, shift=SHIFT)
    print(f"dambreak a/r0 = {res}: max front error 1<=T<=3: {err:.4f} (shift {SHIFT}), "
          f"{front.front_error(T, Z, shift=0.0):.4f} (no shift)")
    return err


def test_front_coarse(dambreak):
    # a/r0 = 20 is run so the error at three resolutions is visible; 8 % is the bound.
    assert front_error_at(dambreak, 20) < 0.08


def test_front_within_8_percent(dambreak):
    # 8 %: the bound; the three digitisations differ by ~4 % among themselves.
    assert front_error_at(dambreak, 40) < 0.08


@pytest.mark.full
def test_front_within_8_percent_fine(dambreak):
    assert front_error_at(dambreak, 80) < 0.08


def test_stabilization_keeps_volume(dambreak):
    """Eq. (31) with gamma = 0.01 against gamma = 0 at a/r0 = 40: both are reported; the
    stabilized run must hold the water volume within 0.5 % (the issue's bound) all along."""
    volume0 = 2 * A * A
    drift = {}
    for gamma in (0.01, 0.0):
        _, _, thermo = dambreak(40, gamma)
        v = thermo["water[2]"] / volume0 - 1.0
        drift[gamma] = float(np.abs(v).max())
        print(f"dambreak gamma = {gamma}: max |volume drift| {drift[gamma]:.4f}, final "
              f"{v[-1]:+.4f}, max density error {thermo['water[8]'].max():.4f}")
    assert drift[0.01] < 0.005
