"""Hard case (issue 9): isolated particles with no neighbours fly and land without breaking the
PPE. Droplets are free-surface particles (p = 0) by the density and by the neighbour count, so
they never enter the PPE; the run must stay finite, keep every particle inside the walls, and
hold the water volume within 1 %."""
import math
import sys

import numpy as np

from conftest import ROOT, run_script

sys.path.insert(0, str(ROOT / "scripts"))
import isph_output  # noqa: E402
from thermo import read_thermo  # noqa: E402

SCRIPT = """units si
dimension 2
atom_style atomic
atom_modify map array sort 0 0
boundary f f p
region box block 0 0.2 0 0.3 -0.5 0.5
create_box 1 box
mass 1 1.0
region pool block 0 0.2 0 0.05 -0.5 0.5
# single lattice sites high above the pool: drops with no neighbour at all
region drop1 block 0.050 0.055 0.200 0.205 -0.5 0.5
region drop2 block 0.100 0.105 0.250 0.255 -0.5 0.5
region drop3 block 0.150 0.160 0.150 0.155 -0.5 0.5
fix water all isph/fluid spacing 0.005 rho 1000 nu 1e-6 gravity 0 -9.81 0 &
    fill pool drop1 drop2 drop3 wall xlo xhi ylo output_every 600 output_path out
timestep 5e-4
thermo_style custom step time f_water[1] f_water[2] f_water[4] f_water[5] f_water[6]
thermo 20
run 600
"""


def test_drops_fly_and_land(isphdem, tmp_path):
    script = tmp_path / "in.splash"
    script.write_text(SCRIPT)
    run_script(isphdem, script, tmp_path)
    thermo = read_thermo(tmp_path / "log.run")
    last = isph_output.read_step(isph_output.list_steps(tmp_path / "out")[-1][2])
    fluid = last["kind"] == 0
    x = last["position"][fluid]
    assert np.isfinite(x).all() and np.isfinite(last["pressure"][fluid]).all()
    # Inside the tank: no particle through a wall (the open top is above y = 0.3 m).
    assert (x[:, 0] >= 0).all() and (x[:, 0] <= 0.2).all() and (x[:, 1] >= 0).all()
    # After 0.3 s every drop has fallen into the pool (the highest needs 0.2 s to reach it):
    # nothing is left above 10 cm, well below the lowest drop's start at 15 cm.
    print(f"splash: highest particle at {x[:, 1].max():.4f} m")
    assert x[:, 1].max() < 0.10
    # Speeds stay physical: below the free-fall speed from the highest drop, sqrt(2 g 0.25).
    assert thermo["water[4]"].max() < math.sqrt(2 * 9.81 * 0.25)
    # The PPE converged every sampled step, and the volume held within 1 % (issue 9's bound).
    assert (thermo["water[6]"] < 1e-7).all()
    volume = thermo["water[2]"]
    assert np.abs(volume / volume[0] - 1).max() < 0.01
