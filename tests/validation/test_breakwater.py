"""Breakwater stage 1 (issue: the main job): the fixed mound under the fixed caisson with the two
water levels; the ISPH piezo head on the spheres against the steady Darcy (Laplace) solution of
scripts/seepage_reference.py for the same mound, caisson and levels."""
import json
import sys

import numpy as np

from conftest import ROOT, run_script

sys.path.insert(0, str(ROOT / "cases" / "breakwater"))
import plot as breakwater  # noqa: E402

CASE = ROOT / "cases" / "breakwater" / "in.breakwater"


def test_stage1_head_matches_darcy(isphdem, tmp_path):
    # 0.8 s: the free surfaces on both sides settle after ~0.6 s (gravity waves across the basins,
    # damped by nu = 1 cm2/s); the head inside the mound follows them at once.
    run_script(isphdem, CASE, tmp_path, variables={"t_end": 0.8, "out": "out"}, timeout=1500)
    geometry = json.loads((ROOT / "cases" / "breakwater" / "geometry.json").read_text())
    spheres, head, ref, geo = breakwater.compare(tmp_path / "out", geometry)
    dh = geo["h_sea"] - geo["h_harbour"]
    ok = np.isfinite(ref)
    assert ok.mean() > 0.8  # the reference reaches the spheres (nan only at the rim of the mound)
    err = np.abs(head - ref)[ok] / dh
    share = (err < 0.05).mean()
    print(f"breakwater stage 1: levels {geo['h_sea']:.3f} / {geo['h_harbour']:.3f} cm, "
          f"{ok.sum()} spheres, |H - H_ref|/dh median {np.median(err):.4f}, 90th percentile "
          f"{np.percentile(err, 90):.4f}; within 5 % of dh: {share:.1%}")
    assert share >= 0.9  # the criterion: within 5 % of dh at 90 % of the spheres
    eps = spheres["f_seep[1]"]
    assert 0.45 < np.median(eps) < 0.5  # the simple cubic packing, 1 - pi/6 = 0.476, inside
