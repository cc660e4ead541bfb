"""Hard cases stay numerically stable (issue 9): each run must finish with every field finite,
no water particle out of the domain or through a wall, the water volume within 1 % (the issue's
bound) and speeds and pressures below stated physical bounds. The default suite runs each at a
coarse spacing; --full at the finest the suite affords. Other hard cases live beside: the splash
(test_splash.py), the 20 000-step still tank (test_still_tank_long.py), fine sand at a dt = 8.4
(tests/validation/test_fine_sand.py). A heavy box dropped onto the impermeable floor is
tests/validation/test_floating_box.py; dropped onto a rubble bed it is the caisson case here."""
import math
import sys

import numpy as np
import pytest

from conftest import ROOT, run_script

sys.path.insert(0, str(ROOT / "scripts"))
import isph_output  # noqa: E402
from thermo import read_thermo  # noqa: E402


# Bounds of the violent impact (test_violent_impact_past_the_second_impact; scripts/robustness
# holds its runs to them too), in sqrt(2 g H) and rho g H.
IMPACT_H = 0.3
IMPACT_SPEED_BOUND = 5
IMPACT_SENSOR_BOUND = 20
# The tank's open top, in m: the height a particle leaving the floor at the speed bound
# reaches, (5 sqrt(2 g H))^2 / 2 g = 25 H. Below it, a run-up jet within the bound was a
# "left the domain" failure (session 13: the jet tip at 5.3 m/s over a 1.5 m top).
IMPACT_TOP = IMPACT_SPEED_BOUND ** 2 * IMPACT_H


def check_fluid(workdir, lo, hi, log="log.run", out="out", volume_tol=0.01):
    """Finished, finite, inside [lo, hi] on the bounded axes, volume within 1 %; returns the
    thermo and the last output."""
    text = (workdir / log).read_text(errors="replace")
    assert "Loop time" in text and "ERROR" not in text
    thermo = read_thermo(workdir / log)
    last = isph_output.read_step(isph_output.list_steps(workdir / out)[-1][2])
    fluid = last["kind"] == 0
    for name in ("position", "velocity", "pressure"):
        assert np.isfinite(last[name][fluid]).all(), name
    x = last["position"][fluid]
    for axis, (a, b) in enumerate(zip(lo, hi)):
        if a is not None:
            assert (x[:, axis] >= a).all(), f"water below {a} on axis {axis}"
        if b is not None:
            assert (x[:, axis] <= b).all(), f"water beyond {b} on axis {axis}"
    volume = thermo["water[2]"]
    drift = float(np.abs(volume / volume[0] - 1).max())
    if volume_tol is not None:
        assert drift < volume_tol, f"volume drift {drift:.4f}"
    return thermo, last, drift


@pytest.mark.parametrize("res", [30, pytest.param(60, marks=pytest.mark.full)])
def test_violent_impact_past_the_second_impact(isphdem, tmp_path, res):
    """Dam break against a wall (Lobovsky geometry, H = 0.3 m) to t sqrt(g/H) = 8: the first
    impact (t* ~ 2.4), the run-up jet falling back into the tank (the second impact, t* ~ 5-6)
    and the wave reflected to the far wall. The tank's open top is at IMPACT_TOP, above any
    particle within the speed bound."""
    H, g, rho = IMPACT_H, 9.81, 997.0
    run_script(isphdem, ROOT / "cases" / "lobovsky" / "in.lobovsky", tmp_path,
               variables={"res": res, "t_star": 8, "Ht": IMPACT_TOP, "out": "out"})
    thermo, _, drift = check_fluid(tmp_path, (0.0, 0.0), (1.61, None))
    speed = float(thermo["water[4]"].max())
    sensor = float(np.abs(thermo["ps"]).max())
    # Mechanical energy per unit mass of the water (all particles have the same mass here):
    # gravity is its only source, viscosity and the scheme take it away.
    energy = []
    for _, _, path in isph_output.list_steps(tmp_path / "out"):
        d = isph_output.read_step(path)
        fluid = d["kind"] == 0
        energy.append(float(np.sum(0.5 * np.sum(d["velocity"][fluid] ** 2, axis=1) + g * d["position"][fluid, 1])))
    gain = max(energy) / energy[0] - 1.0
    print(f"violent impact H/r0 = {res}: volume drift {100 * drift:.3f} %, energy at most "
          f"{100 * gain:+.3f} % of the start's, at the end {100 * (energy[-1] / energy[0] - 1):+.2f} %, max speed "
          f"{speed:.2f} m/s ({speed / math.sqrt(2 * g * H):.2f} sqrt(2gH)), max |p| at sensor 2 {sensor:.2f} rho g H")
    # The energy may not grow by more than the 1 % volume drift allowed could raise the water.
    assert gain < 0.01
    # Jets at the wall may outrun the free-fall speed sqrt(2gH) (a flip-through), by a few
    # times at most; five times would be a particle shot off by the PPE.
    assert speed < IMPACT_SPEED_BOUND * math.sqrt(2 * g * H)
    # The measured peaks at this sensor are 1.8-2.0 rho g H; ten times that would mean a
    # broken PPE rather than an impact.
    assert sensor < IMPACT_SENSOR_BOUND


@pytest.mark.parametrize("r0, t_end", [(1.0, 0.8), pytest.param(0.5, 0.8, marks=pytest.mark.full)])
def test_porosity_jump_with_fast_inflow(isphdem, tmp_path, r0, t_end):
    """The Liu dam break with the dam at porosity 0.3: the collapsing column (~1.5 m/s) runs into
    a zone whose porosity jumps from 1 to 0.3 at its face (smoothed only by the kernel, Eq. (32));
    the water swells to its apparent volume, 3.3 times its own, as it enters."""
    run_script(isphdem, ROOT / "cases" / "dambreak_porous" / "in.dambreak_porous", tmp_path,
               variables={"r0": r0, "dt": 2.5e-4, "eps": 0.3, "beta": 1.75, "t_end": t_end,
                          "Ht": 116.0, "out": "out"})
    L = r0 * math.floor(89.2 / r0 + 0.5)
    thermo, last, drift = check_fluid(tmp_path, (0.0, 0.0), (L, None))
    speed = float(thermo["water[4]"].max())
    print(f"porosity jump r0 = {r0}: volume drift {100 * drift:.3f} %, max intrinsic speed {speed:.1f} cm/s")
    # Free fall from the 24 cm column, sqrt(2 g 24) = 217 cm/s, twice: the intrinsic speed in the
    # dam is the Darcy speed over 0.3, and the front there stays below the open-water surge.
    assert speed < 2 * math.sqrt(2 * 981 * 24)


@pytest.fixture(scope="module")
def piped_bed(isphdem_module, tmp_path_factory):
    """A bed of 288 spheres all at rho_min = 1.1 g/cm3 (what terzaghi/density leaves of piped
    spheres) under a hydraulic gradient of 0.3, 12 times the one that lifts it: it flies up the
    periodic column at ~60 cm/s, hits the DEM ceiling 8 cm above and rests against it. With
    Eq. (3)'s d(eps)/dt in the PPE (fix isph/porous porosity_rate implicit): without it the
    water's apparent volume dipped by 6.1 % while the bed moved."""
    cwd = tmp_path_factory.mktemp("piped_bed")
    run_script(isphdem_module, ROOT / "cases" / "fluidised_bed" / "in.fluidised_bed", cwd, variables={
        "inputs": ROOT / "liggghts_inputs", "rho_s": 1.1, "i0": 0.3, "gap": 8.0, "every": 25,
        "thermo_every": 250, "t_end": 0.5, "out": "out", "porosity_rate": "implicit"})
    return cwd


def test_bed_of_piped_spheres_driven_up(piped_bed):
    i0, Lz, g = 0.3, 16.0, 981.0
    thermo, _, drift = check_fluid(piped_bed, (None, None, None), (None, None, None), volume_tol=None)
    log = (piped_bed / "log.run").read_text(errors="replace")
    last_loop = [line for line in log.splitlines() if line.startswith("Loop time")][-1]
    assert "with 288 atoms" in last_loop  # none lost by LIGGGHTS
    speed, bed = float(thermo["water[4]"].max()), float(np.abs(thermo["vbed"]).max())
    imbalance = float(np.abs(thermo["drag[8]"]).max())
    volume = thermo["water[2]"] / thermo["water[2]"][0] - 1
    print(f"piped bed: volume change from {100 * volume.min():+.2f} % to {100 * volume.max():+.2f} %, "
          f"at the end {100 * volume[-1]:+.2f} %; max water speed {speed:.1f} cm/s, bed {bed:.1f} cm/s, "
          f"momentum imbalance {imbalance:.1e}, bed top at {thermo['zbed'][-1]:.2f} cm")
    # No water faster than a body accelerated by the whole drive g (1 + i0) over the column height.
    assert speed < math.sqrt(2 * g * (1 + i0) * Lz)
    assert thermo["zbed"][-1] > 10.0    # it did fly up (from 4 cm) ...
    assert imbalance < 1e-10            # ... with the pairwise exchange still balanced


def test_bed_of_piped_spheres_keeps_the_water_volume(piped_bed):
    # The 1 %: the bed's flight and its stop against the ceiling, which halts the whole
    # column's water in one step (measured: within 0.05 %).
    check_fluid(piped_bed, (None, None, None), (None, None, None))


def test_caisson_dropped_onto_a_rubble_bed(isphdem, tmp_path):
    """A 3 cm block at the caisson's density (2.03 g/cm3, fix isph/wall + fix rigid) falls from
    0.5 cm above the surface of water 6 cm deep onto a bed of 576 free rubble spheres 2 cm thick
    (cases/caisson_drop): it enters the water at ~30 cm/s, lands on the bed at ~25 cm/s, the
    water under it escapes through the pores, and it comes to rest on the bed."""
    g, rho_f, b, r0, rho_box, t_end = 981.0, 1.0, 3.0, 0.5, 2.03, 1.0
    H, drop, bed_top = 6.0, 0.5, 2.0
    run_script(isphdem, ROOT / "cases" / "caisson_drop" / "in.caisson_drop", tmp_path, variables={
        "inputs": ROOT / "liggghts_inputs", "t_end": t_end, "oe": 20, "out": "out"})
    thermo, last, drift = check_fluid(tmp_path, (None, None, 0.0), (None, None, None))
    log = (tmp_path / "log.run").read_text(errors="replace")
    last_loop = [line for line in log.splitlines() if line.startswith("Loop time")][-1]
    assert "with 792 atoms" in last_loop  # the block's 216 and the bed's 576: none lost
    p_max = max(float(np.abs(isph_output.read_step(path)["pressure"]).max())
                for _, _, path in isph_output.list_steps(tmp_path / "out"))
    speed = float(thermo["water[4]"].max())
    late = thermo["Time"] >= t_end - 0.4
    bottom, rest = thermo["zb"][late], np.abs(thermo["vz"][late]).max()
    force = float(thermo["walls[3]"][late].mean())
    weight = rho_f * g * b ** 3  # the water the submerged block displaces
    # No water inside the block at the end: its wall particles fill the box [zb, zb + b].
    x = last["position"][last["kind"] == 0]
    lo, hi = 0.5 * (6.0 - b), 0.5 * (6.0 + b)
    inside = ((x[:, 0] > lo + 0.5 * r0) & (x[:, 0] < hi - 0.5 * r0) & (x[:, 1] > lo + 0.5 * r0) &
              (x[:, 1] < hi - 0.5 * r0) & (x[:, 2] > bottom[-1] + 0.5 * r0) &
              (x[:, 2] < bottom[-1] + b - 0.5 * r0))
    print(f"caisson drop: volume drift {100 * drift:.3f} %, max water speed {speed:.1f} cm/s, max |p| "
          f"{p_max:.0f} dyn/cm2; at rest bottom {bottom.min():.3f}..{bottom.max():.3f} cm (bed top "
          f"{bed_top}), |v_z| <= {rest:.3f} cm/s, pressure force {force:.4g} dyn = "
          f"{force / weight:.4f} of the displaced weight")
    assert not inside.any()
    # The water squeezed from under the block runs out faster than the block falls, but not
    # faster than twice the block's free-fall speed from its start to the bed (94 cm/s).
    assert speed < 2 * math.sqrt(2 * g * (H + drop - bed_top))
    # Pressures below five times the hydrostatic pressure at the floor under the block's top.
    assert p_max < 5 * rho_f * g * (H + b)
    # At rest on the bed: the bottom face within one spacing of the bed's top, still.
    assert np.abs(bottom - bed_top).max() < r0 and rest < 0.2
    # The pore water's pressure acts on the whole bottom face (Eq. (52)): the submerged block
    # feels its displaced weight, within 5 % (the water above it still moves at up to 9 cm/s).
    assert abs(force / weight - 1.0) < 0.05
