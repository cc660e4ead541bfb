"""Archimedes (issue: coupling): in still water, the buoyancy summed over a fixed bed of
isph/porous spheres is rho_f g V_s N, and the pressure force on a fixed box of isph/wall spheres
is the weight of the water it displaces."""
import math
import sys

import numpy as np
import pytest

from conftest import ROOT, run_script

sys.path.insert(0, str(ROOT / "scripts"))
from thermo import read_thermo  # noqa: E402

CASE = ROOT / "cases" / "archimedes" / "in.archimedes"
RHO, G, R0 = 1.0, 981.0, 0.5
N_SPHERES = 6 * 6 * 5  # the deck's 3 x 3 x 2.5 cm block on a 0.5 cm lattice


@pytest.mark.parametrize("box", [0, 1], ids=["porous_bed", "wall_box"])
def test_buoyancy_equals_displaced_weight(isphdem, tmp_path, box):
    run_script(isphdem, CASE, tmp_path, variables={"box": box, "t_end": 0.3})
    thermo = read_thermo(tmp_path / "log.run")
    assert thermo["Step"][-1] == 3000
    late = thermo["Time"] >= 0.1  # after the first 0.1 s, when the pressure has settled
    if box == 0:
        expected = RHO * G * N_SPHERES * math.pi / 6 * R0**3  # sum of V_s over the bed
        measured = thermo["bed[6]"][late]
        # the pairwise drag exchange conserves momentum to round-off in every step
        assert np.abs(thermo["bed[8]"][thermo["Time"] > 0]).max() < 1e-10
    else:
        expected = RHO * G * N_SPHERES * R0**3  # each wall particle stands for r0^3
        measured = thermo["bed[3]"][late]
    error = np.abs(measured / expected - 1).max()
    print(f"archimedes {'wall box' if box else 'porous bed'}: force {measured.min():.1f}.."
          f"{measured.max():.1f} against {expected:.1f}, max relative error {error:.2e}")
    assert error < 0.02  # the bound
    # the water stays still: spurious speed below 1 % of sqrt(g H), H = 10 cm
    assert thermo["water[4]"].max() < 0.01 * math.sqrt(G * 10.0)
