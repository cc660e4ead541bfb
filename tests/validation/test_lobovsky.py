"""Impact pressure of a dam break on a wall against Lobovsky et al. (2014), sensor 2: the median
of an ensemble of draws against the statistics of the repeated experiments (cases/lobovsky/
ensemble.py says why a single run's first contact cannot be compared with them)."""
import sys

import pytest

from conftest import ROOT

sys.path.insert(0, str(ROOT / "cases" / "lobovsky"))
import ensemble  # noqa: E402
import sensor  # noqa: E402

DRAWS, SPREAD = 17, 0.1  # dt x 0.9 .. 1.1 (ensemble.py's defaults)


@pytest.mark.full
def test_ensemble_first_impact_peak_inside_measured_band(tmp_path):
    logs = ensemble.run_draws(60, ensemble.factors(DRAWS, SPREAD), tmp_path, jobs=2)
    result = ensemble.compare(ensemble.read(logs))
    t_peak, p_peak = result["median_first_peak_t_star"], result["median_first_peak_p_star"]
    _, (p_lo, p_hi), (t_med, p_med) = sensor.band()
    single = result["single_draw_first_peaks_p_star"]
    print(f"lobovsky H/r0 = 60, median of {DRAWS} draws: first peak p* = {p_peak:.3f} at t* = {t_peak:.3f}; "
          f"measured median {p_med:.3f} at {t_med:.3f}, 2.5-97.5 % peak values {p_lo:.3f}-{p_hi:.3f}; "
          f"single draws' first peaks {min(single):.1f}-{max(single):.1f}")
    # The median must cover the measured rise and peak (half of the draws still running).
    assert result["covered_until_t_star"] >= t_med + 0.1
    # Magnitude: between the peaks of the 2.5 % and 97.5 % curves of the repeated experiments.
    assert p_lo <= p_peak <= p_hi
    # Time: within the measured impact's rise time (0.1 in t*: the median goes from 0 at
    # t* = 2.4 to its peak at 2.6) of the median peak.
    assert abs(t_peak - t_med) <= 0.1
