"""Quick sand (issue: piping): upward seepage through a horizontal bed of spheres in a periodic
column (cases/quicksand). The head is raised by separate runs at fixed gradient (the fluid state
lives in the fluid fix, so one script cannot restart it at another G):
(a) the hydraulic gradient the fluid computes inside the bed equals the imposed head drop over
    the bed height, i_b = i0 L_c / L_b;
(b) fix terzaghi/density flags spheres when i_b reaches Terzaghi's i_c = (G_s - 1)/(1 + e),
    Eq. (59)-(61), and not below;
(c) without the fix, the floor's contact force on the free bed falls to zero (heave) when i_b
    reaches (rho_s/rho_f - 1)(1 - n)."""
import math
import sys

import numpy as np
import pytest

from conftest import ROOT, run_script

sys.path.insert(0, str(ROOT / "scripts"))
from thermo import read_thermo  # noqa: E402

CASE = ROOT / "cases" / "quicksand" / "in.quicksand"
RHO_S, RHO_F, G, D = 2.63, 1.0, 981.0, 0.5
N_BED = 1 - math.pi / 6  # porosity of the simple cubic bed
I_C = (RHO_S / RHO_F - 1) / (1 + N_BED / (1 - N_BED))  # Eq. (59) with e = n / (1 - n)

# (a), (b): a tall bed (80 layers, L_b = 40 cm) held in place: the kernel-smoothed porosity at the
# bed's top and bottom lowers the Darcy resistance there, which raises the interior gradient by
# 0.73 cm / L_b (1.9 % here, 17 % for a 10-layer bed). The viscous liquid of the deck reaches
# steady flow within ~10 fluid steps; no DEM step is needed (every 1).
TALL = {"layers": 80, "free": 0, "every": 1, "t_end": 0.03}
STEADY = 0.015  # s: isz constant to 1e-4 from here on (measured)
# (c): a 10-layer bed free on the floor; the heave balance does not depend on the bed height.
FREE = {"layers": 10, "free": 1, "piping": 0, "t_end": 0.08}
SETTLED = 0.05  # s: the floor force constant to 0.1 % from here on at ratio 0.6 (measured)


def run(isphdem, path, ratio, settings):
    run_script(isphdem, CASE, path, variables=dict(settings, ratio=ratio, out="out"))
    return read_thermo(path / "log.run")


@pytest.fixture(scope="module")
def tall(isphdem_module, tmp_path_factory):
    runs = {}
    for ratio in (0.95, 1.05):
        path = tmp_path_factory.mktemp(f"tall{ratio}")
        runs[ratio] = run(isphdem_module, path, ratio, TALL)
    return runs


def test_gradient_in_the_bed_is_the_imposed_head_drop(tall):
    for ratio, t in tall.items():
        steady = t["Time"] >= STEADY
        imposed = ratio * I_C  # i0 L_c / L_b, set by the deck from ratio
        measured = -t["isz"][steady].mean()
        error = measured / imposed - 1
        print(f"quicksand (a): ratio {ratio}: interior i_s,z {-measured:.4f}, imposed "
              f"-{imposed:.4f}, error {100 * error:+.2f} %; eps_s {t['eps'][steady].mean():.4f} "
              f"(n = {N_BED:.4f})")
        assert abs(error) < 0.03  # the bound (the smoothed bed edges account for 1.9 %)


def test_spheres_pipe_at_the_critical_gradient(tall):
    below, above = tall[0.95], tall[1.05]
    # 0.95 i_c: no sphere ever flagged; the most critical one's (-i_s.n_s)/i_c, f_pipe[8], gives
    # the imposed ratio at which it would pipe.
    assert below["pipe[1]"].max() == 0 and below["pipe[3]"][-1] == -1
    margin = below["pipe[8]"][below["Time"] >= STEADY].max()
    threshold = 0.95 / margin
    # 1.05 i_c: spheres flagged at every output of the steady flow, from the first steps on
    steady = above["Time"] >= STEADY
    flagged = above["pipe[1]"][steady]
    print(f"quicksand (b): max (-i_s.n_s)/i_c at 0.95 i_c: {margin:.4f}, so piping from "
          f"{threshold:.4f} i_c; at 1.05 i_c {int(flagged.min())}-{int(flagged.max())} of 2000 "
          f"spheres flagged, first at t = {above['pipe[3]'][-1]:g} s, "
          f"z = {above['pipe[6]'][-1]:g} cm")
    assert abs(threshold - 1) < 0.05  # the bound
    assert flagged.min() > 0
    assert 0 < above["pipe[3]"][-1] <= STEADY


def test_bed_heaves_at_the_buoyant_weight(isphdem, tmp_path):
    volume = math.pi / 6 * D**3
    weight = (RHO_S - RHO_F) * G * volume * 250  # buoyant weight of the 250 spheres (dyn)
    force, rise = {}, {}
    for ratio in (0.6, 0.9, 1.1):
        path = tmp_path / f"free{ratio}"
        path.mkdir()
        t = run(isphdem, path, ratio, FREE)
        settled = t["Time"] >= SETTLED
        force[ratio] = t["floor"][settled].mean() / weight
        rise[ratio] = t["zbed"][-1] - t["zbed"][t["Time"] >= 0.01][0]
    # F / W' = 1 - i_b / i_heave on a resting bed: where the line through 0.6 and 0.9 reaches 0
    heave = 0.6 + 0.3 * force[0.6] / (force[0.6] - force[0.9])
    print(f"quicksand (c): floor force / buoyant weight {force[0.6]:.4f} (0.6 i_c), "
          f"{force[0.9]:.4f} (0.9), {force[1.1]:.4f} (1.1); heave extrapolated at {heave:.4f} x "
          f"(rho_s/rho_f - 1)(1 - n); bed rise at 1.1: {rise[1.1]:.4f} cm")
    assert abs(heave - 1) < 0.10  # the bound
    assert force[1.1] < 0.05  # near zero: the bottom layer, in the smoothed edge, lifts last
    # cm: below heave the bed only springs back elastically (its contacts' compression under the
    # buoyant weight, sum_k k w / kn over the 10 layers, is 0.006 cm); above, it lifts off
    assert rise[0.9] < 0.003 and rise[1.1] > 0.05


def test_fluidised_bed_loses_density_as_it_loosens(isphdem, tmp_path):
    """At 1.3 i_c the free bed lifts and loosens; piped spheres whose porosity passes eps_ave
    lose density by Eq. (64), never regain it, and LIGGGHTS's masses follow (rmass = rho V)."""
    t = run(isphdem, tmp_path, 1.3, {"layers": 10, "free": 1, "piping": 1, "t_end": 0.1})
    m0 = 250 * math.pi / 6 * D**3 * RHO_S  # g, the bed's mass at rho_s0
    lost, mass = t["pipe[2]"], t["mass"]
    print(f"quicksand (d): at 1.3 i_c, {int(t['pipe[7]'][-1])} spheres piped, bed porosity "
          f"{t['eps'][1]:.3f} -> {t['eps'][-1]:.3f}, mass {mass[-1]:.3f} g of {m0:.3f} "
          f"(lost {lost[-1]:.3f} g)")
    assert t["pipe[7]"][-1] > 0 and lost[-1] > 0
    assert np.all(np.diff(mass) <= 0)  # never recovered
    # the DEM's mass is the fix's density times the volume: thermo prints 8 digits
    assert np.allclose(mass + lost, m0, rtol=1e-7)
    assert mass[-1] > 250 * math.pi / 6 * D**3 * 1.1  # never below rho_min (default 1.1 rho_f)


def darcy_edge_deficit(h=0.6, n=N_BED):
    """L_b - L_eff (cm): the Darcy resistance (1 - eps)^2 / eps^3 of Eq. (7) integrated over the
    porosity profile that Eq. (32) makes of a bed of height L_b (a step smoothed by the cubic
    spline projected onto z), against a sharp step. Independent of L_b once L_b > 2 r_e."""
    r = np.linspace(0, 2 * h, 801)
    zeta = np.linspace(-2 * h, 2 * h, 481)
    q = np.sqrt(zeta[:, None] ** 2 + r[None, :] ** 2) / h
    w = np.where(q < 1, 1 - 1.5 * q**2 + 0.75 * q**3, np.where(q < 2, 0.25 * (2 - q) ** 3, 0))
    line = np.trapz(w * 2 * np.pi * r, r, axis=1)  # W integrated over x and y
    cumulative = np.concatenate([[0], np.cumsum(0.5 * (line[1:] + line[:-1]) * np.diff(zeta))])
    cumulative /= cumulative[-1]
    z = np.linspace(-3 * h, 3 * h, 6001)  # around one edge at z = 0, bed below
    solid = (1 - n) * np.interp(-z, zeta, cumulative)  # 1 - eps
    eps = 1 - solid
    resistance = solid**2 / eps**3 / ((1 - n) ** 2 / n**3)
    return np.trapz(np.where(z < 0, 1.0, 0.0) - resistance, z) * 2  # two edges


@pytest.mark.full
def test_gradient_excess_is_the_smoothed_edges(isphdem, tmp_path):
    """The interior gradient's excess over i0 L_c / L_b is the bed edges' Darcy deficit, a fixed
    length: measured on beds of 10, 20 and 80 cm it converges as 1 / L_b to the exact value."""
    expected = darcy_edge_deficit()
    for layers in (20, 40, 160):
        path = tmp_path / f"bed{layers}"
        path.mkdir()
        t = run(isphdem, path, 0.9, dict(TALL, layers=layers))
        measured = -t["isz"][t["Time"] >= STEADY].mean()
        bed = layers * D
        deficit = bed * (1 - 0.9 * I_C / measured)  # L_b - L_eff with i L_eff = i0 L_c
        print(f"quicksand: L_b {bed:g} cm: gradient excess {100 * (measured / (0.9 * I_C) - 1):.2f}"
              f" %, edge deficit {deficit:.4f} cm (Darcy, smoothed step: {expected:.4f} cm)")
        # lattice sums of Eq. (32) and kernel averages of Eq. (58) against the continuous profile
        # (measured +1.5 %; Forchheimer adds 0.2 % at this viscosity): 3 %
        assert deficit == pytest.approx(expected, rel=0.03)
