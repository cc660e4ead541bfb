"""Floating box (issue: coupling): a box of isph/wall spheres under fix rigid dropped into a tank
floats or sinks as its density says, and a floating one comes to rest at the right draft
(cases/floating_box)."""
import sys

import numpy as np
import pytest

from conftest import ROOT, run_script

sys.path.insert(0, str(ROOT / "scripts"))
from thermo import read_thermo  # noqa: E402

CASE = ROOT / "cases" / "floating_box" / "in.floating_box"
INPUTS = ROOT / "liggghts_inputs"
L, H, B, R0, RHO_F = 6.0, 6.0, 3.0, 0.5, 1.0  # the deck's tank side, depth, block side, spacing


def test_light_box_floats_at_its_draft(isphdem, tmp_path):
    rho_box, t_end = 0.5, 2.0
    run_script(isphdem, CASE, tmp_path,
               variables={"inputs": INPUTS, "rho_box": rho_box, "t_end": t_end})
    thermo = read_thermo(tmp_path / "log.run")
    assert thermo["Step"][-1] == round(t_end / 1e-4)
    draft = rho_box / RHO_F * B
    rise = draft * B * B / (L * L)  # the water the block displaces lifts the level
    expected = H + rise - draft     # height of the block's bottom face at rest
    late = thermo["Time"] >= t_end - 0.5
    bottom = thermo["zb"][late].mean()
    speed = np.abs(thermo["vz"][late]).max()
    spin = np.abs(thermo["wx"][late]).max()
    print(f"floating box: bottom {bottom:.3f} cm (expected {expected:.3f}), last 0.5 s range "
          f"{thermo['zb'][late].min():.3f}..{thermo['zb'][late].max():.3f}, |v_z| <= {speed:.3f} "
          f"cm/s, |omega_x| <= {spin:.3f} 1/s, water max speed {thermo['water[4]'][late].max():.2f}")
    assert abs(bottom - expected) < R0  # the bound: one particle spacing
    # at rest: the block moves less than 0.2 cm/s (0.4 r0 per second) and does not tumble
    assert speed < 0.2
    assert spin < 0.1


@pytest.mark.xfail(strict=True, reason="open: the water squeezed between the block and the floor "
                   "(particles trapped between the wall layers) throws the block off the floor; "
                   "cases/floating_box/README.md")
def test_heavy_box_sinks_to_the_floor(isphdem, tmp_path):
    t_end = 1.0
    proc = run_script(isphdem, CASE, tmp_path, check=False,
                      variables={"inputs": INPUTS, "rho_box": 2.0, "t_end": t_end})
    assert proc.returncode == 0, "the run stopped (atoms of the block lost)"
    thermo = read_thermo(tmp_path / "log.run")
    late = thermo["Time"] >= t_end - 0.5
    # resting on the floor: the bottom face within one spacing of z = 0 all along
    assert np.abs(thermo["zb"][late]).max() < R0
