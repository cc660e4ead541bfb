"""Breakwater stage 1 (issue: the main job): the fixed mound under the fixed caisson with the two
water levels; the ISPH piezo head on the spheres against the steady Darcy (Laplace) solution of
scripts/seepage_reference.py for the same mound, caisson and levels."""
import json
import sys

import numpy as np
import pytest

from conftest import ROOT, run_script

sys.path.insert(0, str(ROOT / "cases" / "breakwater"))
import plot as breakwater  # noqa: E402
import stages  # noqa: E402

CASE = ROOT / "cases" / "breakwater" / "in.breakwater"


def head_errors(out_dir, **compare_options):
    """(|H - H_ref| / dh at the spheres the reference reaches, the share it reaches, spheres,
    geometry with the levels held) of a stage 1 run's output folder; compare_options go to
    plot.compare (resistance, mean_from)."""
    geometry = json.loads((ROOT / "cases" / "breakwater" / "geometry.json").read_text())
    spheres, head, ref, geo = breakwater.compare(out_dir, geometry, **compare_options)
    dh = geo["h_sea"] - geo["h_harbour"]
    ok = np.isfinite(ref)
    return np.abs(head - ref)[ok] / dh, ok.mean(), spheres, geo


def test_stage1_head_matches_darcy(isphdem, tmp_path):
    # 0.8 s: the free surfaces on both sides settle after ~0.6 s (gravity waves across the basins,
    # damped by nu = 1 cm2/s); the head inside the mound follows them at once.
    run_script(isphdem, CASE, tmp_path, variables={"t_end": 0.8, "out": "out"}, timeout=1500)
    err, reached, spheres, geo = head_errors(tmp_path / "out")
    assert reached > 0.8  # the reference reaches the spheres (nan only at the rim of the mound)
    share = (err < 0.05).mean()
    print(f"breakwater stage 1: levels {geo['h_sea']:.3f} / {geo['h_harbour']:.3f} cm, "
          f"{len(err)} spheres, |H - H_ref|/dh median {np.median(err):.4f}, 90th percentile "
          f"{np.percentile(err, 90):.4f}; within 5 % of dh: {share:.1%}")
    assert share >= 0.9  # the criterion: within 5 % of dh at 90 % of the spheres
    eps = spheres["f_seep[1]"]
    assert 0.45 < np.median(eps) < 0.5  # the simple cubic packing, 1 - pi/6 = 0.476, inside


# Table 1's viscosity: the basins held by the level zones of stages 2-3 with their sponge, the
# mound's surface test of session 18 (cases/breakwater/README.md, "Water's viscosity").
WATER = {"nu": 0.01, "t_end": 1.2, "dump_every": 20, "out": "out",
         "extra": "porous_surface connected level 0 10 26.5 level_damping 0.1"
                  " level 92.5 100 12 level_damping 0.1"}


@pytest.mark.full
def test_stage1_at_waters_viscosity_matches_forchheimer(isphdem, tmp_path):
    # At nu = 0.01 cm2/s the seepage is Forchheimer (b U^2 ~ a U), and the flow under the caisson
    # and out of the harbour crest stays unsteady (the piezometers swing by ~1 cm, 7 % of dh):
    # the steady reference is compared with the mean head over 0.6-1.2 s (31 outputs).
    run_script(isphdem, CASE, tmp_path, variables=WATER, timeout=2400)
    err, reached, _, geo = head_errors(tmp_path / "out", mean_from=0.6,
                                       resistance=dict(alpha=150.0, beta=0.5, nu=0.01, d=0.5, g=981.0))
    share = (err < 0.05).mean()
    print(f"breakwater stage 1 at nu = 0.01: levels {geo['h_sea']:.3f} / {geo['h_harbour']:.3f} cm, "
          f"{len(err)} spheres, |H - H_ref|/dh median {np.median(err):.4f}, 90th percentile "
          f"{np.percentile(err, 90):.4f}; within 5 % of dh: {share:.1%}")
    assert reached > 0.8  # the reference reaches the spheres (nan only at the rim of the mound)
    assert share >= 0.9  # the criterion: within 5 % of dh at 90 % of the spheres
    log = (tmp_path / "log.run").read_text(errors="replace")
    assert "damped (sponge time 0.1 at the box's side)" in log


MOVABLE = {"stage": 3, "inputs": ROOT / "liggghts_inputs",
           "mound_file": ROOT / "cases" / "breakwater" / "mound_seated.dump"}


def test_pack_stage_runs(isphdem, tmp_path):
    # The packing of stage pack, cut to a few steps per settling phase: the deck's path through
    # liggghts_inputs/pack_mound.in and the write of the mound file (the full packing: ~6 min).
    run_script(isphdem, CASE, tmp_path, variables={
        "stage": "pack", "inputs": ROOT / "liggghts_inputs", "mound_file": "m.dump",
        "settle_chunk": 20, "settle_max": 1, "rest_steps": 20}, timeout=900)
    spheres, step = stages.read_dump(tmp_path / "m.dump")
    # Cut short, the bed has not settled and fewer grains lie in the trapezoid than the ~16 500
    # of the full packing; those written are the trimmed mound's (centres within d of the outline).
    g = json.loads((ROOT / "cases" / "breakwater" / "geometry.json").read_text())
    x, z = spheres["x"], spheres["z"]
    assert step == 0 and len(x) > 1000
    assert (x > g["x0"]).all() and (x < g["x3"]).all() and (z < g["Hm"] + 0.5).all()


def test_movable_stages_start(isphdem, tmp_path):
    # Stage 3 for a few steps of hold and of release: the packed mound is read, the caisson
    # built on its crest (fluid wall lattice and DEM shell in one rigid body), piping switched on.
    run_script(isphdem, CASE, tmp_path, variables=dict(MOVABLE, t_hold=0.004, t_consolidate=0.004,
                                                     t_run=0.004, out="out", dump_every=2),
               timeout=900)
    log = (tmp_path / "log.run").read_text(errors="replace")
    assert "caisson bottom face at z = " in log and "wall particles of fluid water" in log
    t = stages.thermo.read_thermo(tmp_path / "log.run")
    assert "pipe[7]" in t and np.isfinite(t["rotation"]).all()
    assert abs(t["settle"][-1]) < 0.05  # cm: 4 ms after the release the caisson has barely moved
    # The consolidation ran between hold and release; the release time is read back from the log.
    assert "breakwater: consolidated: caisson slide" in log
    assert stages.release_time(tmp_path / "log.run") == pytest.approx(0.008, abs=1e-9)


def test_stage3_restart_continues_the_run(isphdem, tmp_path):
    # The deck's long-run path (README.md of the case, "Long runs"): a run to fluid step 12 with a
    # checkpoint every 5 (the last at step 10, two steps after the release), continued with
    # -var restart 1 to step 16, against one run to step 16.
    short = dict(MOVABLE, t_hold=0.004, t_consolidate=0.004, out="out", dump_every=2)
    full, again = tmp_path / "full", tmp_path / "again"
    full.mkdir()
    again.mkdir()
    run_script(isphdem, CASE, full, variables=dict(short, t_run=0.008), timeout=900)
    run_script(isphdem, CASE, again, variables=dict(short, t_run=0.004, checkpoint_every=5),
               timeout=900)
    run_script(isphdem, CASE, again, variables=dict(short, t_run=0.008, restart=1), timeout=900)
    log = (again / "log.run").read_text(errors="replace")
    assert "breakwater: restarted from out/ck at DEM step 400" in log
    assert stages.release_time(again / "log.run") == pytest.approx(0.008, abs=1e-9)
    a = stages.thermo.read_thermo(full / "log.run", block=-1)
    b = stages.thermo.read_thermo(again / "log.run", block=-1)
    assert b["Step"][0] == 400 and b["Step"][-1] == a["Step"][-1] == 640
    # LIGGGHTS' clock continues from the checkpoint's time (its restart file does not hold it).
    assert b["Time"][0] == pytest.approx(0.010, abs=1e-12) and b["Time"][-1] == a["Time"][-1]
    print("restart at step 400, at step 640: rotation %.10f / %.10f deg, slide %.10f / %.10f cm, "
          "settlement %.10f / %.10f cm, spheres piped %d / %d" % (
              a["rotation"][-1], b["rotation"][-1], a["slide"][-1], b["slide"][-1],
              a["settle"][-1], b["settle"][-1], a["pipe[7]"][-1], b["pipe[7]"][-1]))
    # Not bit-identical (re-neighboured contact sums, README "Long runs"); measured after 6 fluid
    # steps: 1.4e-7 deg, 1.6e-8 cm (slide), 6.7e-8 cm (settlement), 1 of 793 piped spheres more
    # (a sphere at the threshold of Eq. (61)). The
    # bounds lie between that and the faults they catch: the contact history of the last
    # re-neighbouring in the checkpoint (before the mend in write_checkpoint) gave 1.2e-4 deg,
    # 1.3e-5 cm and 80 spheres more here; the spin rebuilt from the shell spheres (before
    # fix isph/wall's restore_body_spin) 0.039 deg and 141 spheres in 20 steps at 0.12 s.
    assert abs(b["rotation"][-1] - a["rotation"][-1]) < 1e-5
    assert abs(b["slide"][-1] - a["slide"][-1]) < 1e-6 and abs(b["settle"][-1] - a["settle"][-1]) < 1e-6
    assert abs(b["pipe[7]"][-1] - a["pipe[7]"][-1]) <= 2


@pytest.fixture(scope="module")
def stage3(isphdem_module, tmp_path_factory):
    """Stage 3 at the default settings of cases/breakwater/run.sh (dt 1e-3 s, 40 DEM steps of
    2.5e-5 s each: on the dense mound the grains' explicit drag flips sign every step and grows
    at dt 2e-3 s): hold 0.35 s, consolidation 0.15 s, release 1 s. ~25-60 min on this machine,
    by its load."""
    tmp = tmp_path_factory.mktemp("stage3")
    run_script(isphdem_module, CASE, tmp, variables=dict(MOVABLE, out="out", dt=1e-3, every=40,
                                                          dump_every=10), timeout=4 * 3600)
    geometry = json.loads((ROOT / "cases" / "breakwater" / "geometry.json").read_text())
    summary = stages.summarise(tmp / "log.run", tmp / "out", geometry, dt_dem=2.5e-5)
    print("breakwater stage 3:", json.dumps(summary))
    return geometry, summary


@pytest.mark.full
def test_stage3_piping_starts_harbour_side_and_spreads_seaward(stage3):
    geometry, summary = stage3
    xmid = 0.5 * (geometry["xc0"] + geometry["xc1"])
    first = summary["first_piping"]
    # Piping begins beneath the caisson on the harbour side: the first piping sphere lies between
    # the caisson's centre line and the crest's harbour edge, in the top 2 cm of the mound.
    assert xmid < first["x_cm"] < geometry["x2"] and first["z_cm"] > geometry["Hm"] - 2.0
    # ... and spreads backward, toward the sea, beneath the caisson (the issue: "front moving
    # seaward"; the paper: "backward erosion propagating beneath the caisson block in the
    # opposite direction to the seepage flow"): by the end the band that the first piping
    # starts (stages.connected_front: piped spheres in the top 2 cm, gaps of at most two grains)
    # reaches more than two grain diameters (2 x 0.5 cm, Table 1) under the base, seaward of
    # the caisson's harbour face. Not the seaward-most piped sphere: groups that pipe apart from
    # the band (under the caisson's sea edge at water's viscosity, on the sea slope at
    # r0 = 0.5 cm) would pass it.
    front = summary["front"]
    assert front[-1]["x_connected_cm"] < geometry["xc1"] - 2 * 0.5
    # The caisson rotates clockwise (harbour face down) and settles.
    assert summary["rotation_deg"] > 0.0 and summary["settlement_cm"] > 0.0


@pytest.mark.full
@pytest.mark.xfail(strict=True, reason="the model's piping front stops under the caisson's harbour "
                   "half (57-59 cm at r0 = 1 and 0.5 cm, with Eq. (64)'s mass loss or without it): "
                   "cases/breakwater/README.md, 'How far the front can run'")
def test_stage3_front_passes_the_centre_line(stage3):
    geometry, summary = stage3
    xmid = 0.5 * (geometry["xc0"] + geometry["xc1"])
    first = summary["first_piping"]
    # The stronger reading, kept as a known shortfall: the band reaches the sea side of the
    # caisson's centre line, 10 cm (20 grains) seaward of the start, as a pipe conducting the
    # harbour's head would carry it (front_limit.py). Strict: a model that gets there fails
    # the suite until this marker goes.
    assert summary["front"][-1]["x_connected_cm"] < min(xmid, first["x_cm"] - 10.0)


@pytest.mark.full
def test_stage3_levels_held(stage3):
    geometry, summary = stage3
    # The levels the zones hold (water volume over the zone's plan area) within the issue's
    # 2 mm, from 0.3 s (after the first basin oscillation) to the end. Measured (session 8, the
    # zones' sites tried over all columns): 1.0 mm (sea) and 0.95 mm (harbour); before, when
    # the harbour zone tried only its lowest columns' sites, 1.4 and 2.1 mm.
    assert summary["sea_zone_error_cm"] < 0.2 and summary["harbour_zone_error_cm"] < 0.2
