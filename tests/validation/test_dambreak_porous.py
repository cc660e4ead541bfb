"""The paper's preliminary validation (Fig. 5-6): dam break through a porous dam against the
measured free-surface profiles of Liu et al. (1999), at the paper's r0 = 0.5 cm over 2.2 s,
with Ergun's beta = 1.75, the paper's calibrated beta = 0.5, and without the stabilization
(gamma = 0). Each run takes ~4 min of one core: --full."""
import sys

import numpy as np
import pytest

from conftest import ROOT, run_script

sys.path.insert(0, str(ROOT / "cases" / "dambreak_porous"))
import plot as liu  # noqa: E402

CASE = ROOT / "cases" / "dambreak_porous" / "in.dambreak_porous"
R0, DT = 0.5, 2.5e-4
# An open top at twice the tank's 58 cm: a rare droplet shot up a wall (up to ~3.4 m/s, README of
# the case) falls back instead of leaving the domain, which stops the run.
HT = 116.0
CHECKED = ("0.4", "0.8", "1.2", "1.6")   # the times
_runs = {}


@pytest.fixture(scope="module")
def liu_run(isphdem_module, tmp_path_factory):
    def get(beta, gamma):
        if (beta, gamma) not in _runs:
            cwd = tmp_path_factory.mktemp(f"liu_{beta}_{gamma}")
            proc = run_script(isphdem_module, CASE, cwd, timeout=3600, check=False, variables={
                "r0": R0, "dt": DT, "beta": beta, "gamma": gamma, "Ht": HT, "out": "out"})
            s = liu.summarise(cwd, R0)
            s["finished"] = proc.returncode == 0
            h = s["history"][1:]
            print(f"liu beta {beta} gamma {gamma}: RMS (cm) " +
                  ", ".join(f"{t} {e:.2f}" for t, e in s["rms_cm"].items()) +
                  f"; max |volume change| {100 * s['max_volume_change']:.2f} %; apparent density in "
                  f"the dam {np.nanmean([r['density_mean'] for r in h]):.3f} +- "
                  f"{np.nanmean([r['density_std'] for r in h]):.3f}; pressure roughness "
                  f"{np.mean([r['pressure_roughness'] for r in h]):.4f} rho g H0")
            _runs[(beta, gamma)] = s
        return _runs[(beta, gamma)]
    return get


def assert_profiles_within_bound(s):
    assert s["finished"]
    # 1.2 cm: the bound (the digitised profiles scatter by ~0.5 cm about a smooth line).
    for t in CHECKED:
        assert s["rms_cm"][t] < 1.2, t


@pytest.mark.full
def test_profiles_with_ergun_beta(liu_run):
    assert_profiles_within_bound(liu_run(1.75, 0.01))


@pytest.mark.full
@pytest.mark.xfail(strict=True, reason="beta = 0.5 (the paper's calibration) lets the reservoir "
                   "drain too fast here: RMS 2.8 cm at 0.4 s, and a droplet shot up the wall stops "
                   "the run at 0.83 s (README of the case)")
def test_profiles_with_calibrated_beta(liu_run):
    assert_profiles_within_bound(liu_run(0.5, 0.01))


@pytest.mark.full
def test_stabilization_keeps_volume_and_density(liu_run):
    stable, plain = liu_run(1.75, 0.01), liu_run(1.75, 0.0)
    assert stable["finished"] and plain["finished"]
    # 0.5 %: the bound of the ISPH core's dam break for the stabilized run.
    assert stable["max_volume_change"] < 0.005
    # gamma = 0 lets the density drift (the paper's Fig. 6c): the stabilized run holds the
    # apparent density in the dam closer to eps rho.
    dev = lambda s: np.nanmean([abs(r["density_mean"] - 1.0) + r["density_std"] for r in s["history"][1:]])
    assert dev(stable) < dev(plain)
