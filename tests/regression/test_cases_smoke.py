"""Every case folder doubles as a test: each cases/*/in.* is parsed and run a few steps (long
validations live in tests/validation, most behind --full)."""
import pathlib

import pytest

from conftest import ROOT, run_script

# Variables that shorten each case to a few steps; a case not listed here fails this test, so a
# new case cannot be added without a smoke run.
SHORT = {
    "archimedes": {"t_end": 0.003},
    "breakwater": {"t_end": 0.002},
    "dambreak": {"T_end": 0.02, "res": 20},
    "seepage_block": {"t_end": 0.003},
    "settling": {"t_end": 0.003},
    "dambreak3d": {"n": 10, "steps": 2},
    "dambreak_porous": {"t_end": 0.002},
    "floating_box": {"t_end": 0.003, "inputs": str(ROOT / "liggghts_inputs")},
    "caisson_drop": {"t_end": 0.003, "inputs": str(ROOT / "liggghts_inputs")},
    "darcy_channel": {"cycles": 0.02},
    "porous_channel": {"t_end": 0.006},
    "hydrostatic": {"t_end": 0.005},
    "hydrostatic_porous": {"t_end": 0.005},
    "lobovsky": {"t_star": 0.02, "res": 30},
    "fluidised_bed": {"t_end": 0.003, "inputs": ROOT / "liggghts_inputs"},
    "quicksand": {"t_end": 0.003},
    "smagorinsky_channel": {"t_end": 0.0005},
    "fine_sand": {"steps": 5},
    "dem_mound": None,  # DEM only: run in full by tests/regression/test_dem_mound.py
}
CASES = sorted(p.parent.name for p in (ROOT / "cases").glob("*/in.*"))


def test_every_case_has_a_smoke_run():
    assert set(CASES) == set(SHORT), "update SHORT for new or removed cases"


@pytest.mark.parametrize("case", [c for c in CASES if SHORT.get(c) is not None])
def test_case_runs_a_few_steps(isphdem, tmp_path, case):
    script = ROOT / "cases" / case / f"in.{case}"
    variables = dict(SHORT[case], out="out")
    run_script(isphdem, script, tmp_path, variables=variables, timeout=300)
    log = (tmp_path / "log.run").read_text(errors="replace")
    assert "Loop time" in log and "ERROR" not in log
