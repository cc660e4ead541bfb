"""Settling (issue: coupling): a sphere released in still water reaches the terminal velocity at
which its buoyant weight balances the drag of Eq. (43)-(44) with C_d of Eq. (11), evaluated at
the porosity Eq. (45) the sphere sees, in both drag exchanges."""
import math
import sys

import numpy as np
import pytest
from scipy.optimize import brentq

from conftest import ROOT, run_script

sys.path.insert(0, str(ROOT / "scripts"))
from thermo import read_thermo  # noqa: E402

CASE = ROOT / "cases" / "settling" / "in.settling"
RHO, RHO_S, G, D, NU = 1.0, 2.65, 981.0, 0.5, 0.01


def drag_eq44(slip, eps):
    """|f_d| of Eq. (43)-(44), Wen-Yu branch (eps >= 0.8), with the factor rho_f eps_s (see
    FluidSolver::couple_grains): 3/4 C_d rho_f eps^-1.7 |v_r|^2 V_s / d."""
    volume = math.pi / 6 * D**3
    re = eps * slip * D / NU  # Eq. (12), Wen & Yu's form
    cd = 0.44 if re > 1000 else 24 * (1 + 0.15 * re**0.687) / re  # Eq. (11)
    c = 0.75 * cd * (1 - eps) / (eps**2.7 * D)  # Eq. (10)
    return RHO * eps * c * slip**2 * volume / (1 - eps)


def terminal_slip(log):
    """Of the run's log: {slip, expected, error = slip / expected - 1, eps, speed, water,
    ptp}: the mean slip of the sphere over t >= 0.3 s, the terminal slip of Eq. (44) at its mean
    porosity eps_s, and the peak-to-peak of its speed over that window relative to the mean."""
    t = read_thermo(log)
    late = t["Time"] >= 0.3  # ~7 relaxation times (m_s / (d f_d / dv) ~ 0.04 s) after release
    speed = -t["vs"][late]
    water = -t["seen[2]"][late]
    slip = float((speed - water).mean())
    eps = float(t["seen[1]"][late].mean())
    buoyant_weight = (RHO_S - RHO) * G * math.pi / 6 * D**3
    expected = brentq(lambda v: drag_eq44(v, eps) - buoyant_weight, 1e-3, 1e3)
    return {"slip": slip, "expected": expected, "error": slip / expected - 1, "eps": eps,
            "speed": float(speed.mean()), "water": float(water.mean()),
            "ptp": float(np.ptp(speed) / speed.mean())}


@pytest.mark.parametrize("exchange", ["pairwise", "paper"])
def test_terminal_velocity(isphdem, tmp_path, exchange):
    run_script(isphdem, CASE, tmp_path, variables={"exchange": exchange})
    r = terminal_slip(tmp_path / "log.run")
    # terminal: what is left of the transient is 10 x below the bound on the slip below
    assert r["ptp"] < 0.005
    assert 0.8 <= r["eps"] < 1.0  # a lone sphere: the Wen-Yu branch
    print(f"settling ({exchange}): slip {r['slip']:.2f} cm/s (sphere {r['speed']:.2f}, water "
          f"seen {r['water']:.2f}), eps_s {r['eps']:.4f}, Eq. (44) terminal "
          f"{r['expected']:.2f} cm/s, error {100 * r['error']:+.2f} %")
    assert abs(r["error"]) < 0.05  # the bound
