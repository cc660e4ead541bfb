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


def test_heavy_box_sinks_to_the_floor(isphdem, tmp_path):
    rho_box, t_end = 2.0, 1.0
    run_script(isphdem, CASE, tmp_path,
               variables={"inputs": INPUTS, "rho_box": rho_box, "t_end": t_end})
    thermo = read_thermo(tmp_path / "log.run")
    assert thermo["Step"][-1] == round(t_end / 1e-4)
    late = thermo["Time"] >= t_end - 0.5
    bottom, speed = thermo["zb"][late], np.abs(thermo["vz"][late]).max()
    spin = np.abs(thermo["wx"][late]).max()
    # Resting on the floor, the water squeezed out from under it: only the pressure on its top
    # face pushes, down, at the depth of the top under the level the sunk block raised.
    level = H + B ** 3 / (L * L)
    expected = -RHO_F * 981.0 * (level - B) * B * B
    force = float(thermo["walls[3]"][late].mean())
    print(f"heavy box: bottom {bottom.min():.4f}..{bottom.max():.4f} cm, |v_z| <= {speed:.3f} cm/s, "
          f"|omega_x| <= {spin:.3f} 1/s, pressure force {force:.4g} dyn (top face only {expected:.4g}: "
          f"{force / expected:.4f})")
    assert np.abs(bottom).max() < R0  # on the floor, within one spacing, all along
    assert speed < 0.2 and spin < 0.1  # at rest, as the floating one
    # Within 5 %: the free-surface particles place the level to ~r0/4 (3.3 % of the top's depth)
    # and the force still swings by +-2 % as the water settles.
    assert abs(force / expected - 1.0) < 0.05
