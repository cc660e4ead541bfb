"""Water flowing across porosity edges: a periodic 2-d channel with a porous block over half its
length, driven by a body force g_x (cases/porous_channel). The flow is one-dimensional, so the
Darcy velocity U is the same in the block and in the open water, and the periodic pressure
balances the forcing over the whole length against the resistance of Eq. (6)-(8) in the block:
    g_x L = (a U + b U^2) L_b.
At the viscosity of water (nu = 0.01 cm2/s) the water crosses the block's edges at ~3 cm/s
(intrinsic); at nu = 0.1 and 1 the forcing is raised so that U is about the same."""
import math
import sys

import numpy as np
import pytest

from conftest import ROOT, run_script

sys.path.insert(0, str(ROOT / "scripts"))
import isph_output  # noqa: E402
from thermo import read_thermo  # noqa: E402

CASE = ROOT / "cases" / "porous_channel" / "in.porous_channel"
L, H, X0, X1 = 40.0, 2.0, 10.0, 30.0  # cm; block from X0 to X1, periodic in x and y
EPS, D50, ALPHA, BETA, R0 = 0.45, 0.5, 150.0, 0.5, 0.25
T_END, T_AVERAGE = 2.0, 1.5  # s; averages over the outputs from T_AVERAGE on


def coefficients(eps, nu):
    """a and b of Eq. (7)-(8), computed here independently of the solver."""
    a = ALPHA * nu * (1 - eps) ** 2 / (eps ** 3 * D50 ** 2)
    b = BETA * (1 - eps) / (eps ** 3 * D50)
    return a, b


def root(a, b, g):
    """Positive root of a U + b U^2 = g."""
    return (-a + math.sqrt(a * a + 4 * b * g)) / (2 * b)


def analytic_velocity(nu, gx):
    a, b = coefficients(EPS, nu)
    return root(a, b, gx * L / (X1 - X0))


def smoothed_velocity(step0, nu, gx):
    """The same balance over the kernel-smoothed porosity of Eq. (32) that the particles carry
    at the start (each particle stands for the volume R0^2): sum_i V_i (a_i + b_i U) U =
    g_x sum_i V_i. The smoothing moves solid from the block's edge rows to the open rows next to
    them, where a(eps) and b(eps), convex, count it less: the block resists like a shorter one."""
    fluid = step0["kind"] == 0
    eps = step0["porosity"][fluid]
    porous = eps < 1.0
    a, b = coefficients(eps[porous], nu)
    n = float(fluid.sum())
    return root(a.sum() / n, b.sum() / n, gx)


# (nu, g_x): water, and 10 and 100 x its viscosity. At nu = 0.1, g_x = 146 cm/s2 gives about the
# U of water (the water crosses the edges); at nu = 1 and g_x = 20 (the same forcing as water)
# U = 0.02 cm/s and the water moves < 0.1 cm in the run.
CASES = [(0.01, 20.0), (0.1, 146.0), (1.0, 20.0)]


def run_channel(isphdem, workdir, nu, gx, t_end=T_END):
    run_script(isphdem, CASE, workdir, variables={
        "L": L, "H": H, "x0": X0, "x1": X1, "eps": EPS, "d50": D50, "r0": R0, "nu": nu, "gx": gx,
        "t_end": t_end, "dt": 2e-3, "every": 50, "out": "out"})
    steps = isph_output.list_steps(workdir / "out")
    step0 = isph_output.read_step(steps[0][2])
    inside, outside, speed = [], [], []
    for _, time, path in steps:
        if time < min(T_AVERAGE, t_end) - 1e-9:
            continue
        s = isph_output.read_step(path)
        fluid = s["kind"] == 0
        x = s["position"][fluid, 0]
        u = s["velocity"][fluid, 0]  # Darcy velocity
        core = (x > X0 + 2.0) & (x < X1 - 2.0)       # 2 cm (> r_e of swollen water) off the edges
        open_ = (x < X0 - 2.0) | (x > X1 + 2.0)
        inside.append(u[core].mean())
        outside.append(u[open_].mean())
        speed.append((np.linalg.norm(s["velocity"][fluid], axis=1) / s["porosity"][fluid]).max())
    thermo = read_thermo(workdir / "log.run")
    late = thermo["Time"] >= min(T_AVERAGE, t_end) - 1e-9
    return (float(np.mean(inside)), float(np.mean(outside)), max(speed), step0,
            float(thermo["water[8]"][late].max()))


@pytest.mark.parametrize("nu, gx", CASES)
def test_darcy_velocity_across_porosity_edges(isphdem, tmp_path, nu, gx):
    u_in, u_out, speed, step0, density_error = run_channel(isphdem, tmp_path, nu, gx)
    u_mean = 0.5 * (u_in + u_out)
    expected = analytic_velocity(nu, gx)
    smoothed = smoothed_velocity(step0, nu, gx)
    print(f"\nporous channel nu = {nu}, g_x = {gx}: U in block {u_in:.5g}, in open water "
          f"{u_out:.5g} cm/s; analytic {expected:.5g} (error {u_mean / expected - 1:+.2%}), over "
          f"the smoothed porosity {smoothed:.5g} ({u_mean / smoothed - 1:+.2%}); max intrinsic "
          f"speed {speed:.4g} (U/eps {expected / EPS:.4g}); max density error {density_error:.4f}")
    # Continuity: the same Darcy velocity through the block and the open water (before the
    # fix, at nu = 0.01: 0.85 of it after 0.09 s, then the run broke down). 2 %: at nu = 1 the
    # block's U stays 1.4 % (3e-4 cm/s) above the open water's, which keeps accelerating
    # slowly; the projection leaves a small divergence at the edges (open, see the report).
    assert abs(u_in / u_out - 1) < 0.02
    # 3 %: the bound of the issue. What is left is the kernel smoothing of the block's edges by
    # Eq. (32) (the smoothed balance is 1.2-1.4 % above the sharp one here; its share shrinks as
    # r_e / L_b) and particle noise; against the smoothed balance the flow is within 1 %.
    assert abs(u_mean / expected - 1) < 0.03
    assert abs(u_mean / smoothed - 1) < 0.01
    # No breakdown (before: 15-50 cm/s against U/eps = 3.1, density errors of 200-400 %). What
    # is left: water that entered the block sits on a lattice stretched 1/eps along the flow,
    # and its rearrangement throws single particles to ~1.5 U/eps for a few steps, and the
    # apparent density to within ~3.5 % of eps rho.
    assert speed < 1.7 * expected / EPS
    assert density_error < 0.05


@pytest.mark.xfail(strict=True, reason="open: symmetric Eq. (29) at p ~ 3e4 against the edge's "
                   "rearrangement (see the docstring)")
def test_strongly_driven_viscous_channel(isphdem, tmp_path):
    """nu = 1 with g_x = 1410 cm/s2 (U = 1.41 cm/s, as water at g_x = 20) breaks down within
    ten steps: the periodic pressure spans ~3e4 dyn/cm2, and the p_i sum_j V_j grad W_ij part of
    Eq. (29) (2-d default, `gradient_correction surface`) turns the particles' rearrangement at
    the inflow edge (the water accelerates to U/eps) into forces the PPE does not see. With
    `gradient_correction all` or `pressure_gradient difference` it does not blow up, but these
    forms do not conserve momentum and the open water's U departs from the block's."""
    u_in, u_out, speed, _, _ = run_channel(isphdem, tmp_path, 1.0, 1410.0, t_end=0.1)
    assert abs(u_in / u_out - 1) < 0.01 and speed < 1.7 * analytic_velocity(1.0, 1410.0) / EPS
