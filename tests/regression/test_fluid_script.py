"""fix isph/fluid from input scripts: bad input is refused with a clear message, and a fluid
scene gives the same thermo output on 1 and 2 ranks."""
import subprocess

import pytest

from conftest import ROOT, run_script

BOX = """units si
dimension 2
atom_style atomic
atom_modify map array sort 0 0
boundary f f p
region box block 0 0.1 0 0.1 -0.5 0.5
create_box 1 box
mass 1 1.0
region water block 0 0.05 0 0.05 -0.5 0.5
timestep 1e-4
"""
GOOD = "spacing 0.005 rho 1000 nu 1e-6 gravity 0 -9.81 0 fill water wall xlo xhi ylo"


def run_fix(isphdem, tmp_path, fix_args, np=1):
    script = tmp_path / "in.test"
    script.write_text(BOX + f"fix water all isph/fluid {fix_args}\nrun 2\n")
    return run_script(isphdem, script, tmp_path, np=np, check=False)


@pytest.mark.parametrize("fix_args, message", [
    ("colour blue " + GOOD, "unknown keyword 'colour'; valid keywords: spacing"),
    (GOOD.replace("spacing 0.005", "spacing 0.003"), "spacing 0.003000 does not divide the box"),
    (GOOD.replace("fill water", "fill nowhere"), "region 'nowhere' does not exist"),
    (GOOD.replace("rho 1000 ", ""), "keyword 'rho' is required"),
    (GOOD + " gamma", "keyword 'gamma' is missing its value"),
    (GOOD + " gamma lots", "keyword 'gamma' expects a number, got 'lots'"),
    (GOOD + " wall top", "keyword 'wall' expects faces among xlo xhi ylo yhi zlo zhi"),
    (GOOD + " ppe_solver magic", "keyword 'ppe_solver' expects one of isph-cg eigen-cg"),
    (GOOD.replace("gravity 0 -9.81 0", "gravity 0 -9.81 1"), "gz must be 0"),
])
def test_bad_input_is_refused_with_a_clear_message(isphdem, tmp_path, fix_args, message):
    proc = run_fix(isphdem, tmp_path, fix_args)
    assert proc.returncode != 0
    out = proc.stdout + proc.stderr
    assert "ERROR: fix isph/fluid: " in out
    assert message in out, out[-2000:]


def thermo_lines(log):
    lines, inside = [], False
    for line in open(log):
        if line.split()[:1] == ["Step"]:
            inside = True
        elif line.startswith("Loop time"):
            inside = False
        if inside and not line.startswith("fix isph/fluid timing"):  # wall-clock figures
            lines.append(line)
    return lines


def test_fluid_scene_same_on_one_and_two_ranks(isphdem, tmp_path):
    case = ROOT / "cases" / "dambreak" / "in.dambreak"
    logs = {}
    for np in (1, 2):
        cwd = tmp_path / f"np{np}"
        cwd.mkdir()
        run_script(isphdem, case, cwd, np=np, variables={"res": 20, "T_end": 0.5, "out": "out"})
        logs[np] = thermo_lines(cwd / "log.run")
    assert len(logs[1]) > 3
    # The fluid is not yet decomposed: every rank computes it whole, so the output is the same
    # to the last digit.
    assert logs[1] == logs[2]
