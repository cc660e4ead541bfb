"""Impact pressure of a dam break on a wall against Lobovsky et al. (2014), sensor 2."""
import sys

import pytest

from conftest import ROOT, run_script

sys.path.insert(0, str(ROOT / "cases" / "lobovsky"))
import sensor  # noqa: E402

CASE = ROOT / "cases" / "lobovsky" / "in.lobovsky"


@pytest.mark.full
def test_first_impact_peak_inside_measured_band(isphdem, tmp_path):
    run_script(isphdem, CASE, tmp_path, variables={"res": 60, "out": "out"})
    t, p = sensor.simulated(tmp_path / "log.run")
    t_peak, p_peak = sensor.first_peak(t, p)
    _, (p_lo, p_hi), (t_med, p_med) = sensor.band()
    print(f"lobovsky H/r0 = 60: first peak p* = {p_peak:.3f} at t* = {t_peak:.3f}; measured "
          f"median {p_med:.3f} at {t_med:.3f}, 2.5-97.5 % peak values {p_lo:.3f}-{p_hi:.3f}")
    # Magnitude: between the peaks of the 2.5 % and 97.5 % curves of the repeated experiments.
    assert p_lo <= p_peak <= p_hi
    # Time: within the measured impact's rise time (0.1 in t*: the median goes from 0 at
    # t* = 2.4 to its peak at 2.6) of the median peak.
    assert abs(t_peak - t_med) <= 0.1
