"""Seepage: the Darcy velocity of a uniform porous medium under a body force satisfies
g i = a U + b |U| U, Eq. (6)-(8), in the Darcy- and the Forchheimer-dominated regimes."""
import math
import sys

import numpy as np
import pytest

from conftest import ROOT, run_script

sys.path.insert(0, str(ROOT / "scripts"))
import isph_output  # noqa: E402

CASE = ROOT / "cases" / "darcy_channel" / "in.darcy_channel"
EPS, D50, ALPHA, BETA, NU = 0.49, 1.59, 150.0, 0.5, 0.01  # the case's defaults (cgs)


def analytic_velocity(g):
    """Root of g = a U + b U^2 with a, b from Eq. (7)-(8), computed here independently."""
    a = ALPHA * NU * (1 - EPS) ** 2 / (EPS ** 3 * D50 ** 2)
    b = BETA * (1 - EPS) / (EPS ** 3 * D50)
    return (-a + math.sqrt(a * a + 4 * b * g)) / (2 * b), a, b


def darcy_velocity(out_dir, target):
    """(mean Darcy velocity of the last output in out_dir, its analytic value, regime, that
    output) of a run of the case set for the Darcy velocity `target`."""
    _, a, b = analytic_velocity(0.0)
    g = a * target + b * target * target  # the forcing the case applies for this target
    expected, _, _ = analytic_velocity(g)
    last = isph_output.read_step(isph_output.list_steps(out_dir)[-1][2])
    mean_darcy = float(last["velocity"][last["kind"] == 0, 0].mean())
    regime = "Darcy" if a * expected > b * expected ** 2 else "Forchheimer"
    return mean_darcy, expected, regime, last


@pytest.mark.parametrize("target, dt", [(0.01, 0.01), (10.0, 0.002)])
def test_darcy_velocity_matches_resistance_law(isphdem, tmp_path, target, dt):
    # ppe_check error: every step's PPE must converge. The periodic column is one closed volume
    # (a singular PPE, its right-hand side's mean removed); with that mean removed in one pass,
    # rounding left the Darcy run inconsistent at the tolerance and CG hit its 1000-iteration
    # limit at 1 step in 10 (session 13).
    run_script(isphdem, CASE, tmp_path, variables={"U": target, "dt": dt, "out": "out", "ppe_check": "error"})
    mean_darcy, expected, regime, last = darcy_velocity(tmp_path / "out", target)
    fluid = last["kind"] == 0
    print(f"darcy {regime}: U = {mean_darcy:.5g} cm/s, analytic {expected:.5g}, "
          f"error {abs(mean_darcy / expected - 1):.2e}, porosity {last['porosity'][fluid].mean():.4f}")
    # 3 %: the bound (the implicit resistance makes the steady state exact; what is
    # left is the 12-relaxation-time run and particle noise).
    assert abs(mean_darcy / expected - 1) < 0.03
    # The porous lattice carries its apparent density eps rho (Eq. (35)) within 1 %.
    assert np.abs(last["apparent_density"][fluid] / (EPS * 1.0) - 1).max() < 0.01
