"""Hard case: a fine-sand layer (D50 = 0.1 mm, porosity 0.4) under a water column at
dt = 1e-4 s, where a(eps) dt >> 1, runs 1000 steps and gives Darcy's law (cases/fine_sand)."""
import math
import sys

import numpy as np

from conftest import ROOT, run_script

sys.path.insert(0, str(ROOT / "scripts"))
import isph_output  # noqa: E402
from thermo import read_thermo  # noqa: E402

CASE = ROOT / "cases" / "fine_sand" / "in.fine_sand"
W, L, LS = 2.0, 20.0, 10.0          # cm: column width and height (periodic), layer thickness
EPS, D50, NU, G = 0.4, 0.01, 0.01, 981.0
ALPHA, BETA, DT, STEPS = 150.0, 0.5, 1e-4, 1000


def darcy_velocity():
    """Root of g L = (a U + b U^2) L_s with a, b of Eq. (7)-(8): the column's weight against
    the layer's resistance (the periodic pressure has no net drop over the column)."""
    a = ALPHA * NU * (1 - EPS) ** 2 / (EPS ** 3 * D50 ** 2)
    b = BETA * (1 - EPS) / (EPS ** 3 * D50)
    g = G * L / LS
    return (-a + math.sqrt(a * a + 4 * b * g)) / (2 * b), a


def test_fine_sand_layer_is_stable_and_obeys_darcy(isphdem, tmp_path):
    expected, a = darcy_velocity()
    assert a * DT > 5  # the regime this case is for: an explicit resistance would be unstable
    run_script(isphdem, CASE, tmp_path, variables={"steps": STEPS, "dt": DT, "out": "out"})
    thermo = read_thermo(tmp_path / "log.run")
    steps = isph_output.list_steps(tmp_path / "out")
    first, last = isph_output.read_step(steps[0][2]), isph_output.read_step(steps[-1][2])
    assert last["step"] == STEPS
    fluid = last["kind"] == 0
    for name in ("position", "velocity", "pressure"):
        assert np.all(np.isfinite(last[name])), name
    assert fluid.sum() == (first["kind"] == 0).sum()  # none lost
    y = last["position"][fluid, 1]
    v = last["velocity"][fluid, 1]          # Darcy velocity, downward
    core = (y > 2.0) & (y < LS - 2.0)       # 2 cm (> r_e of the swollen water) off the edges
    sand = -float(v[core].mean())
    column = -float(v.mean())
    print(f"fine sand: a dt = {a * DT:.1f}; Darcy velocity in the layer {sand:.5f} cm/s, whole "
          f"column {column:.5f}, Darcy's law {expected:.5f} ({100 * (sand / expected - 1):+.2f} %, "
          f"{100 * (column / expected - 1):+.2f} %); max speed {max(thermo['water[4]']):.4f} cm/s")
    # 3 %: the bound; the kernel-smoothed layer edges (Eq. (32)) make the layer resist
    # like a slightly thinner one (+1.9 % measured), the rest is particle noise.
    assert abs(sand / expected - 1) < 0.03
    # Stable, not just finite: no particle faster than twice the intrinsic speed U / eps of the
    # layer (measured 1.13 x; the open water carries a slow +-4 % oscillation of the mean,
    # bounded over 5000 steps, from the density-error source of Eq. (31) at this tiny U).
    assert max(thermo["water[4]"]) < 2.0 * expected / EPS
