"""The caisson block (liggghts_inputs/caisson.in): fix rigid in parallel, fix multisphere serial only.

isphdem refuses `fix multisphere` on more than one rank (LIGGGHTS-PUBLIC 3.8 loses bodies at
sub-domain boundaries, DESIGN.md) and must say so; on one rank it runs. Either way the block
dropped on the bed comes to rest on its bottom face with the full block's mass.
"""
import json

import pytest

from conftest import ISPHDEM, ROOT, run_script

SCRIPT = ROOT / "liggghts_inputs" / "drop_caisson.in"
INPUTS = ROOT / "liggghts_inputs"
SMALL = dict(inputs=INPUTS, caisson_h=3, caisson_b=2.5, drop_steps=30000)
REFUSAL = "isphdem: fix multisphere refused on more than one MPI rank"


def _rest_height_ok(out, h, b, w=5.0, vz_tol=1e-6):
    """Centre at h/2 less the static overlap M g/(n_bottom k): Table 1 k = 1e8 dyn/cm."""
    mass = 2.03 * h * b * w
    n_bottom = round(b / 0.5) * round(w / 0.5)
    overlap = mass * 981.0 / (n_bottom * 1.0e8)
    assert out["body_mass_g"] == pytest.approx(mass, rel=1e-12)
    assert out["z_centre_cm"] == pytest.approx(h / 2 - overlap, abs=0.05 * overlap)
    assert abs(out["vz_cm_s"]) < vz_tol


def test_multisphere_refused_on_two_ranks(isphdem, tmp_path):
    proc = run_script(isphdem, SCRIPT, tmp_path, np=2, check=False,
                      variables=dict(SMALL, caisson_body="multisphere"))
    assert proc.returncode != 0
    text = proc.stdout + proc.stderr
    log = tmp_path / "log.run"
    if log.exists():
        text += log.read_text(errors="replace")  # LIGGGHTS tip of the day: not always UTF-8
    assert "multisphere refused on more than one MPI rank" in text
    assert REFUSAL in text


def test_multisphere_runs_on_one_rank(isphdem, tmp_path):
    run_script(isphdem, SCRIPT, tmp_path, np=1,
               variables=dict(SMALL, caisson_body="multisphere", caisson_ntry=20000))
    out = json.loads((tmp_path / "drop_caisson.json").read_text())
    assert out["caisson_body"] == "multisphere"
    assert out["n_spheres"] == 204  # 5 x 10 x 6 sites, outer layer only
    _rest_height_ok(out, 3.0, 2.5)


@pytest.mark.parametrize("np", [1, 2])
def test_rigid_caisson_lands_on_two_ranks_too(isphdem, tmp_path, np):
    run_script(isphdem, SCRIPT, tmp_path, np=np, variables=SMALL)
    out = json.loads((tmp_path / "drop_caisson.json").read_text())
    assert out["caisson_body"] == "rigid"
    # sum of the shell spheres' masses = the FULL block's mass (shell density scaled up)
    assert out["atom_mass_sum_g"] == pytest.approx(out["body_mass_g"], rel=1e-12)
    _rest_height_ok(out, 3.0, 2.5)
    # fix rigid read the block's (not the shell's) mass and inertia from the infile
    infile = (tmp_path / "drop_caisson.rigid").read_text().split("\n")
    values = [float(v) for v in infile[2].split()]
    m, lx, ly, lz = 2.03 * 3 * 2.5 * 5, 2.5, 5.0, 3.0
    assert values[1] == pytest.approx(m)
    assert values[5:8] == pytest.approx([m / 12 * (ly**2 + lz**2), m / 12 * (lx**2 + lz**2),
                                         m / 12 * (lx**2 + ly**2)])


@pytest.mark.full
def test_paper_caisson_rigid_and_multisphere(tmp_path):
    """The Table 1 block, 4070 surface spheres: rigid on 2 ranks and multisphere on 1 agree."""
    heights = {}
    for body, np in (("rigid", 2), ("multisphere", 1)):
        folder = tmp_path / body
        folder.mkdir()
        run_script(ISPHDEM, SCRIPT, folder, np=np,
                   variables=dict(inputs=INPUTS, caisson_body=body, drop_steps=40000))
        out = json.loads((folder / "drop_caisson.json").read_text())
        assert out["n_spheres"] == 4070
        _rest_height_ok(out, 19.5, 18.5, vz_tol=1e-3)
        heights[body] = out["z_centre_cm"]
    assert heights["rigid"] == pytest.approx(heights["multisphere"], abs=1e-6)


def test_caisson_push_deck_runs(isphdem, tmp_path):
    """cases/breakwater/caisson_push.in (issue 7's dry check of the seated caisson) for a few
    steps: the seated mound and the caisson are read and built, a ramped push on the bottom
    layer and the uplift are applied, and the motion columns are written."""
    case = ROOT / "cases" / "breakwater"
    run_script(isphdem, case / "caisson_push.in", tmp_path, timeout=600, variables=dict(
        inputs=INPUTS, mound_file=case / "mound_seated.dump", t_run=0.0005, thermo_every=5,
        F_push=7.3e5, t_ramp=0.001, F_lift=9e5, push_at="base", out="push"))
    rows = (tmp_path / "push.csv").read_text().split("\n")
    cols = rows[0].lstrip("# ").split()
    assert cols[:5] == ["t", "push", "slide", "settle", "rotation"]
    last = [float(v) for v in rows[-2].split()]
    assert 0.0 < last[1] <= 7.3e5 and abs(last[2]) < 0.01  # cm: 0.5 ms in, barely moved


@pytest.mark.parametrize("mu_sc, holds", [(0.752, True), (0.0, False)])
def test_rigid_body_pair_contacts_carry_friction(isphdem, tmp_path, mu_sc, holds):
    """liggghts_inputs/push_on_grains.in: the small caisson on fixed grains pushed by half its
    weight holds with Table 1's mu_s (measured 0.012 cm in 0.2 s) and slides away frictionless."""
    proc = run_script(isphdem, INPUTS / "push_on_grains.in", tmp_path, timeout=600,
                      variables=dict(inputs=INPUTS, bp_F=0.5, mu_sc=mu_sc))
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("push_on_grains:")][-1]
    slide = abs(float(line.split("slide")[1].split()[0]))
    assert (slide < 0.05) if holds else (slide > 1.0)
