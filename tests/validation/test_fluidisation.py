"""Fluidisation (issue: coupling): a bed of isph/porous spheres in a periodic column through which
the water is driven upward by a mean pressure gradient (cases/fluidised_bed). Below the onset
the excess pressure drop across the bed follows Eq. (6)-(8) with the Darcy velocity and the
floor carries the rest of the bed's buoyant weight; above it the floor carries ~nothing and
what the bed's weight holds levels off at its buoyant weight per area (the rest of the drive
pushes it against the DEM ceiling: in a pressure-driven periodic column there is no steady
suspended state, see the case README); the onset velocity balances the buoyant weight against
Eq. (6)-(8); the pairwise drag exchange conserves momentum to round-off in every fluid step."""
import csv
import math
import sys

import numpy as np
import pytest
from scipy.optimize import brentq

from conftest import ROOT, run_script

sys.path.insert(0, str(ROOT / "scripts"))
from isph_output import list_steps, read_step  # noqa: E402
from thermo import read_thermo  # noqa: E402
from validation_data import validation_file  # noqa: E402

CASE = ROOT / "cases" / "fluidised_bed" / "in.fluidised_bed"
INPUTS = ROOT / "liggghts_inputs"
# The deck's defaults (cases/fluidised_bed/in.fluidised_bed), repeated to evaluate Eq. (6)-(8).
RHO, RHO_S, G, D, NU = 1.0, 1.86, 981.0, 0.5, 1.0
L, LZ, LAYERS, Z_FLOOR = 3.0, 16.0, 8, 2.0
ALPHA, BETA = 150.0, 0.5
AREA = L * L
N_GRAINS = round(L / D) ** 2 * LAYERS
V_S = math.pi / 6 * D**3
L_BED = LAYERS * D
Z_BELOW, Z_ABOVE = Z_FLOOR - 1.5, Z_FLOOR + L_BED + 1.5  # the deck's probes
BUOYANT_WEIGHT = N_GRAINS * (RHO_S - RHO) * G * V_S  # W' (dyn)
WEIGHT = N_GRAINS * RHO_S * G * V_S
# Onset of the drive: rho g i Lz A = W' (momentum balance of the whole periodic column).
I_ONSET = BUOYANT_WEIGHT / (RHO * G * LZ * AREA)
# Driving gradients as fractions of the onset: 5 below, 2 above.
FRACTIONS = [0.2, 0.4, 0.6, 0.75, 0.9, 1.2, 1.5]
T_END = 0.25  # s: the Darcy velocity relaxes in ~Lz/(L_bed a) = 3 ms, the lifted bed in ~0.1 s
LATE = 0.15  # s: averages over the last 0.1 s


def coefficients(eps, alpha=ALPHA, beta=BETA):
    """a (1/s) and b (1/cm) of Eq. (7)-(8)."""
    a = alpha * NU * (1 - eps) ** 2 / (eps**3 * D**2)
    b = beta * (1 - eps) / (eps**3 * D)
    return a, b


def darcy_onset(eps, alpha=ALPHA, beta=BETA):
    """U at which rho (a U + b U^2) L_bed equals W'/A, Eq. (6)-(8) at porosity eps."""
    a, b = coefficients(eps, alpha, beta)
    target = BUOYANT_WEIGHT / (AREA * RHO * L_BED)
    return brentq(lambda u: a * u + b * u * u - target, 0.0, 1e4)


def run(isphdem, workdir, i0):
    workdir.mkdir()
    run_script(isphdem, CASE, workdir, variables={
        "inputs": INPUTS, "i0": f"{i0:.6g}", "t_end": T_END, "out": "out", "output_every": 50})
    t = read_thermo(workdir / "log.run")
    late = t["Time"] >= LATE
    below, above = t["water[11"][late], t["water[12"][late]
    # excess drop: true pressure difference minus hydrostatic over the probes' distance
    drop = below - above - RHO * G * (Z_ABOVE - Z_BELOW)
    # Water of the last two outputs (steady): Darcy velocity v_D (the solver's velocity) and the
    # porosity of Eq. (32) that the resistance sees; the column's volume spread over the particles.
    fields = [read_step(path) for _, _, path in list_steps(workdir / "out", "fluid")[-2:]]
    u_mean, resistance, u_bed, u_free = [], [], [], []
    for f in fields:
        water = f["kind"] == 0
        eps = np.clip(f["porosity"][water], 1e-6, 1.0)
        vz = f["velocity"][water, 2]
        z = f["position"][water, 2]
        volume = AREA * LZ / water.sum()
        a, b = coefficients(eps)
        a[eps >= 1.0], b[eps >= 1.0] = 0.0, 0.0
        u_mean.append(vz.mean())
        # Eq. (6)-(8) integrated over the column: rho sum_i V_i (a_i v_i + b_i |v_i| v_i) / A
        resistance.append(RHO * volume * np.sum(a * vz + b * np.abs(vz) * vz) / AREA)
        core = (z > Z_FLOOR + 1.5) & (z < Z_FLOOR + L_BED - 1.5)
        u_bed.append(vz[core].mean())
        u_free.append(vz[eps >= 1.0].mean())
    return {
        "i0": i0, "drop": drop.mean(), "drop_ptp": np.ptp(drop), "U": np.mean(u_mean),
        "resistance": np.mean(resistance), "U_bed": np.mean(u_bed), "U_free": np.mean(u_free),
        "floor": t["floor"][late].mean(), "ceiling": t["ceiling"][late].mean(),
        "fluid_force": (t["drag[3]"] + t["drag[6]"])[late].mean(),
        "eps_grains": t["seen[1]"][late].mean(), "imbalance": t["drag[8]"],
        "v_bed": np.abs(t["vbed"][late]).max(),
    }


@pytest.fixture(scope="module")
def runs(isphdem_module, tmp_path_factory):
    base = tmp_path_factory.mktemp("fluidisation")
    results = [run(isphdem_module, base / f"run{k}", f * I_ONSET) for k, f in enumerate(FRACTIONS)]
    eps_b = 1 - N_GRAINS * V_S / (AREA * L_BED)
    print(f"\nfluidised bed: {N_GRAINS} grains, L_bed {L_BED} cm, porosity 1 - N V_s/(A L) "
          f"{eps_b:.4f}, mean grain porosity Eq. (45) {results[0]['eps_grains']:.4f}, "
          f"W'/A {BUOYANT_WEIGHT / AREA:.1f} dyn/cm2, onset gradient {I_ONSET:.4f}")
    print("   i0     U cm/s  U_bed/U_free  drop  Eq.(6-8) profile  Eq.(6-8) bulk   floor   ceiling "
          "(dyn/cm2, forces dyn)")
    a, b = coefficients(eps_b)
    for r in results:
        bulk = RHO * (a * r["U"] + b * r["U"] ** 2) * L_BED
        r["bulk"] = bulk
        print(f"  {r['i0']:.4f}  {r['U']:.4f}  {r['U_bed'] / r['U_free']:.3f}  {r['drop']:8.1f} "
              f"{r['resistance']:8.1f}  {bulk:8.1f}  {r['floor']:8.1f}  {r['ceiling']:8.1f}")
    return results


def test_steady(runs):
    for r in runs:
        # steady over the last 0.1 s: the drop varies by less than 1 % of the drive
        assert r["drop_ptp"] < 0.01 * RHO * G * r["i0"] * LZ
        assert r["v_bed"] < 0.01  # cm/s: the bed is at rest (on the floor or on the ceiling)


def test_pressure_drop_below_onset(runs):
    eps_b = 1 - N_GRAINS * V_S / (AREA * L_BED)
    for r in [r for r in runs if r["i0"] < I_ONSET]:
        # Eq. (6)-(8) summed over the water with each particle's Eq. (32) porosity and velocity:
        # 2 % covers the probes' kernel average and the two outputs standing for the last 0.1 s
        # (measured 0.1-0.3 %)
        assert abs(r["drop"] / r["resistance"] - 1) < 0.02
        # The bulk formula at the measured porosity: Eq. (32) smooths the bed's edges over one
        # kernel support r_e = 1.2 cm on each side of a 4 cm bed, and a(eps) is convex, so the
        # smoothed bed resists less; the bound is that measured bias plus 3 % (the bound above
        # and the bulk U, a mean over the column, against the bed's own v_D: U_bed/U_free
        # within 3 % at the default gamma, printed).
        bias = abs(r["resistance"] / (RHO * (coefficients(eps_b)[0] * r["U"] +
                                            coefficients(eps_b)[1] * r["U"] ** 2) * L_BED) - 1)
        assert abs(r["drop"] / r["bulk"] - 1) < bias + 0.03
        assert bias < 0.25  # the smoothing must stay a correction, not the answer
        # The floor carries what the water does not: W' - A drop (2 %: the buoyancy's kernel
        # average of the corrected pressure gradient, measured up to 0.7 %)
        assert abs(r["floor"] - (BUOYANT_WEIGHT - AREA * r["drop"])) < 0.02 * BUOYANT_WEIGHT
        assert r["ceiling"] == 0.0  # the bed has not lifted


def test_above_onset(runs):
    for r in [r for r in runs if r["i0"] > I_ONSET]:
        # the floor carries almost nothing: less than half the bottom layer's buoyant weight
        # (that layer sees the bed's smoothed edge, less drag than its weight, and stays down)
        assert r["floor"] < 0.5 * BUOYANT_WEIGHT / LAYERS
        # what the bed's weight holds levels off at W': the water's push A drop less what the
        # ceiling takes (F_ceiling < 0), with the floor's share; 3 %: as the drop's bound
        held = AREA * r["drop"] + r["ceiling"]
        assert abs(held + r["floor"] - BUOYANT_WEIGHT) < 0.03 * BUOYANT_WEIGHT
        # the pressed bed still resists by Eq. (6)-(8) (as below the onset)
        assert abs(r["drop"] / r["resistance"] - 1) < 0.02


def test_onset_velocity(runs):
    below = [r for r in runs if r["i0"] < I_ONSET]
    # floor force falls linearly with U (a U dominates b U^2 500:1 here): extrapolate the two runs
    # nearest the onset to F_floor = 0
    r1, r2 = below[-2], below[-1]
    onset = r2["U"] + (r2["U"] - r1["U"]) * (0.0 - r2["floor"]) / (r2["floor"] - r1["floor"])
    # prediction: W'/A = rho U sum_i V_i (a_i + b_i U) / A over the smoothed porosity, from the
    # resistance profile of the run nearest the onset (linear in U at this Re)
    per_u = r2["resistance"] / r2["U"]
    predicted = BUOYANT_WEIGHT / AREA / per_u
    eps_b = 1 - N_GRAINS * V_S / (AREA * L_BED)
    eps_g = below[0]["eps_grains"]
    bulk, grains = darcy_onset(eps_b), darcy_onset(eps_g)
    ergun = darcy_onset(eps_b, 150.0, 1.75)
    wen_yu = wen_yu_umf()
    print(f"\nonset: measured U {onset:.4f} cm/s; Eq. (6)-(8) over the smoothed porosity "
          f"{predicted:.4f} ({100 * (onset / predicted - 1):+.1f} %), at 1 - N V_s/(A L) = "
          f"{eps_b:.4f}: {bulk:.4f} ({100 * (onset / bulk - 1):+.1f} %), at the mean grain "
          f"porosity {eps_g:.4f}: {grains:.4f}; alpha 150, beta 1.75 at {eps_b:.4f}: {ergun:.4f}; "
          f"Wen-Yu u_mf correlation: {wen_yu:.4f} cm/s (report only: it assumes a random "
          f"packing, eps_mf ~ 0.4)")
    assert abs(onset / predicted - 1) < 0.10  # the bound
    # the bulk formula brackets: between the lattice porosity and the grains' mean porosity
    assert bulk < onset < grains


def test_momentum_conserved(runs):
    lifted = [r for r in runs if r["i0"] > I_ONSET][-1]
    # every thermo line is a fluid step (thermo every = every); round-off of the pairwise sum
    assert len(lifted["imbalance"]) > T_END / 1e-3
    assert np.abs(lifted["imbalance"]).max() < 1e-10


def wen_yu_umf():
    """Wen & Yu (1966) minimum fluidisation velocity from the shared formula table."""
    rows = [r for r in csv.DictReader(
        line for line in open(validation_file("porous_formulas_and_calibrated_coefficients.csv"))
        if not line.startswith("#"))]
    value = {(r["item"], r["quantity"]): float(r["value"]) for r in rows
             if r["item"] == "WenYu_Umf"}
    c1, c2 = value[("WenYu_Umf", "C1")], value[("WenYu_Umf", "C2")]
    archimedes = D**3 * RHO * (RHO_S - RHO) * G / (RHO * NU) ** 2
    return (math.sqrt(c1**2 + c2 * archimedes) - c1) * NU / D


@pytest.mark.full
def test_water_below_onset(isphdem, tmp_path):
    """The same bed in water (nu = 0.01, U ~ 5.7 cm/s at half the onset): fails today, but no
    longer by a breakdown. Before, the fluid particles that crossed the bed's edges (Eq. (32)'s
    porosity drops from 1 to 0.48 within a kernel support) jumped in volume and speed by 1/eps,
    a stretched layer at the bottom of the bed was flagged as free surface, and the probes jumped
    by ~3e4 dyn/cm2 from 0.25 s. Now the bed stays at rest (|v_bed| <= 0.02 cm/s after 0.1 s)
    and the time-mean drop equals the drive (+0.1 %), but it swings by 6-8 % peak to peak
    against the 1 % of the viscous runs. Measured (session 17, 1 s runs at 0.3 / 0.5 / 0.7 of
    the onset): the swing's main frequency is 8 / 10 / 14 Hz, U / r0 = 8.3 / 11.5 / 14.1 Hz, the
    passage of the water's particle layers across the bed's edges. The lattice's symmetry keeps
    the flow one-dimensional (lateral speeds 1e-5 cm/s), so water from the open column streams
    through the bed stretched along z, one layer of 36 particles per 1.05 cm (r0 / eps), four
    layers in the 4 cm bed, and Eq. (6)-(8) and the porosity are sampled on those few layers.
    The viscous runs do not see this: their water moves < 0.2 cm in a run."""
    i0 = 0.5 * I_ONSET
    run_script(isphdem, CASE, tmp_path, variables={
        "inputs": INPUTS, "i0": f"{i0:.6g}", "nu": 0.01, "t_end": 0.6, "out": "out",
        "output_every": 0})
    t = read_thermo(tmp_path / "log.run")
    late = t["Time"] >= 0.5  # ~6 relaxation times Lz/(L_bed (a + 2 b U)) = 0.06 s
    drop = t["water[11"][late] - t["water[12"][late] - RHO * G * (Z_ABOVE - Z_BELOW)
    print(f"\nwater: drop {drop.min():.1f}..{drop.max():.1f} dyn/cm2 (drive "
          f"{RHO * G * i0 * LZ:.1f}), bed speed up to {np.abs(t['vbed']).max():.3f} cm/s, "
          f"max water speed {t['water[4]'].max():.1f} cm/s")
    # the same bounds as in viscous fluid: steady drop, bed at rest on the floor
    assert np.ptp(drop) < 0.01 * RHO * G * i0 * LZ
    assert np.abs(t["vbed"][t["Time"] >= 0.1]).max() < 0.01


def carried_bed(isphdem, workdir, porosity_rate, v_b, t_end):
    """The bed carried up the still column at v_b (fix move, no drive): the Darcy velocity q_D,
    porosity and apparent density ratio of the water in 1 cm bins over z at the last output."""
    workdir.mkdir()
    run_script(isphdem, CASE, workdir, variables={
        "inputs": INPUTS, "i0": 0, "carry": v_b, "gap": 8.0, "every": 25, "thermo_every": 500,
        "t_end": t_end, "out": "out", "output_every": 25, "porosity_rate": porosity_rate})
    f = read_step(list_steps(workdir / "out", "fluid")[-1][2])
    water = f["kind"] == 0
    z, eps = f["position"][water, 2], f["porosity"][water]
    q, ratio = f["velocity"][water, 2], f["apparent_density"][water] / (RHO * eps)
    bins = np.digitize(z, np.arange(0.0, LZ + 1e-9, 1.0)) - 1
    return [(q[bins == b].mean(), eps[bins == b].mean(), ratio[bins == b].mean())
            for b in range(int(LZ)) if (bins == b).any()]


def test_bed_carried_through_the_water_moves_it_with_the_bed(isphdem, tmp_path):
    """Eq. (3) with moving grains (fix isph/porous porosity_rate implicit): the water's
    continuity d(eps)/dt + div(v_D) = 0 with the solids' makes the mixture's flux
    Q = v_D + (1 - eps) v_s divergence-free. In this periodic column (1-d) Q is then the same at
    every height, and once the resistance has stopped the relative flow (its time 1/a ~ 1e-4 s at
    100 x water's viscosity) the water moves with the bed: Q = v_b. With the porosity taken as
    steady within a step (porosity_rate off, the control) v_D is uniform instead, and the water
    is squeezed where the bed arrives and stretched where it leaves."""
    v_b, t_end = 5.0, 0.2
    rate = carried_bed(isphdem, tmp_path / "implicit", "implicit", v_b, t_end)
    steady = carried_bed(isphdem, tmp_path / "off", "off", v_b, t_end)
    for name, bins in (("implicit", rate), ("off", steady)):
        flux = [q + (1 - e) * v_b for q, e, _ in bins]
        print(f"\ncarried bed, porosity_rate {name}: Q / v_b {min(flux) / v_b:.4f}..{max(flux) / v_b:.4f}, "
              f"apparent density / (eps rho) {min(r for *_, r in bins):.4f}..{max(r for *_, r in bins):.4f}")
    # 1 % of v_b and of the density: the volume bound (measured: within 0.1 %)
    assert all(abs(q + (1 - e) * v_b - v_b) < 0.01 * v_b for q, e, _ in rate)
    assert all(abs(r - 1) < 0.01 for *_, r in rate)
    # The control misses both by far (measured: Q 0.85-1.03 v_b, density 0.83-1.13): the test
    # tells the two apart.
    assert max(abs(q + (1 - e) * v_b - v_b) for q, e, _ in steady) > 0.05 * v_b
    assert max(abs(r - 1) for *_, r in steady) > 0.05
