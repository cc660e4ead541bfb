"""Dam break H/a = 2 against Martin & Moyce (1952): the surge front at several resolutions."""
import sys

import pytest

from conftest import ROOT, run_script

sys.path.insert(0, str(ROOT / "cases" / "dambreak"))
import front  # noqa: E402

CASE = ROOT / "cases" / "dambreak" / "in.dambreak"
SHIFT = 0.2  # gate-release delay in T, the allowance, applied at every resolution


def front_error_at(isphdem, tmp_path, res):
    run_script(isphdem, CASE, tmp_path, variables={"res": res, "out": "out"})
    T, Z = front.simulated_front(tmp_path / "out", 0.1, 0.1 / res)
    unshifted = front.front_error(T, Z, shift=0.0)
    err = front.front_error(T, Z, shift=SHIFT)
    print(f"dambreak a/r0 = {res}: max front error 1<=T<=3: {err:.4f} (shift {SHIFT}), "
          f"{unshifted:.4f} (no shift)")
    return err


def test_front_coarse_runs(isphdem, tmp_path):
    # a/r0 = 20 is too coarse for the 8 % bound to be a fair demand; it is run so the error
    # at three resolutions is visible, and must at least stay within the 2x8 % band.
    assert front_error_at(isphdem, tmp_path, 20) < 0.16


def test_front_within_8_percent(isphdem, tmp_path):
    # 8 %: the bound; the three digitisations differ by ~4 % among themselves.
    assert front_error_at(isphdem, tmp_path, 40) < 0.08


@pytest.mark.full
def test_front_within_8_percent_fine(isphdem, tmp_path):
    assert front_error_at(isphdem, tmp_path, 80) < 0.08
