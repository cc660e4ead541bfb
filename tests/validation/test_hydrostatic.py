"""Still tank: hydrostatic pressure, water at rest, constant volume (issue: ISPH core)."""
import math
import pathlib
import sys

import numpy as np

from conftest import ROOT, run_script

sys.path.insert(0, str(ROOT / "scripts"))
import isph_output  # noqa: E402
from thermo import read_thermo  # noqa: E402

CASE = ROOT / "cases" / "hydrostatic" / "in.hydrostatic"
G, RHO, H = 9.81, 1000.0, 0.2


def test_still_tank_stays_hydrostatic(isphdem, tmp_path):
    run_script(isphdem, CASE, tmp_path, variables={"res": 40, "out": "out"})
    thermo = read_thermo(tmp_path / "log.run")
    steps = isph_output.list_steps(tmp_path / "out")
    last = isph_output.read_step(steps[-1][2])
    assert abs(last["time"] - 1.0) < 1e-9
    fluid = last["kind"] == 0
    y = last["position"][fluid, 1]
    p = last["pressure"][fluid]
    r0 = H / 40
    top = y.max()
    depth = top - y
    # Below the first layer (which carries p = 0) the pressure is rho g d; 2 % is the issue's
    # bound, and the test tolerates no more than that at any particle.
    below = depth > 0.5 * r0
    rel = np.abs(p[below] - RHO * G * depth[below]) / (RHO * G * depth[below])
    print(f"hydrostatic: max relative pressure error {rel.max():.4f} over {below.sum()} particles")
    assert rel.max() < 0.02
    # Water at rest: spurious speeds below 1 % of the gravity-wave speed sqrt(g H).
    vmax = thermo["water[4]"]
    print(f"hydrostatic: max speed over the run {vmax.max():.3e} m/s, sqrt(gH) = {math.sqrt(G*H):.3f}")
    assert vmax.max() < 0.01 * math.sqrt(G * H)
    # Volume constant within 0.5 % (issue bound) at every thermo output.
    volume = thermo["water[2]"]
    drift = np.abs(volume / (0.2 * H) - 1.0).max()
    print(f"hydrostatic: max volume drift {drift:.2e}")
    assert drift < 0.005
