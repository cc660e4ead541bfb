"""Hard case (issue 9): a still tank for 20 000 steps (20 s at dt = 1 ms). Spurious speeds must
stay below 1 % of sqrt(g H), the classic long-run drift of ISPH. Fails today with the default
gamma = 0.01: a slosh grows from ~2.5 s (see the README's validation table)."""
import math
import sys

import numpy as np
import pytest

from conftest import ROOT, run_script

sys.path.insert(0, str(ROOT / "scripts"))
from thermo import read_thermo  # noqa: E402

CASE = ROOT / "cases" / "hydrostatic" / "in.hydrostatic"
G, H = 9.81, 0.2


@pytest.mark.full
def test_still_tank_stays_still_for_20000_steps(isphdem, tmp_path):
    run_script(isphdem, CASE, tmp_path, variables={"t_end": 20, "out": "out"}, timeout=1800)
    thermo = read_thermo(tmp_path / "log.run")
    assert thermo["Step"][-1] == 20000
    vmax = thermo["water[4]"]
    print(f"still tank 20 000 steps: max speed {vmax.max():.3e} m/s "
          f"({vmax.max() / math.sqrt(G * H):.2e} sqrt(gH))")
    assert vmax.max() < 0.01 * math.sqrt(G * H)  # the bound
    assert np.abs(thermo["water[2]"] / (0.2 * H) - 1).max() < 0.01
