"""fix isph/porous and fix isph/wall from input scripts: bad input is refused with a clear message,
and a coupled scene gives the same thermo output on 1 and 2 ranks."""
import pytest

from conftest import ROOT, run_script
from test_fluid_script import thermo_lines

SCENE = """units cgs
atom_style granular
atom_modify map array sort 0 0
boundary p p f
{communicate}
region domain block 0 3 0 3 0 6
create_box 1 domain
create_atoms 1 single 1.6 1.4 3.0 units box
set atom 1 diameter 0.5 density 2.65
region water block 0 3 0 3 0 5
{fluid}
{coupling}
timestep 1e-4
run 20
"""
FLUID = "fix water all isph/fluid spacing 0.5 rho 1 nu 0.01 gravity 0 0 -981 fill water wall zlo every 10"
CUTOFF = "communicate single cutoff 1.5 vel yes"


def run_scene(isphdem, tmp_path, coupling, fluid=FLUID, communicate=CUTOFF, np=1):
    script = tmp_path / "in.test"
    script.write_text(SCENE.format(communicate=communicate, fluid=fluid, coupling=coupling))
    return run_script(isphdem, script, tmp_path, np=np, check=False)


@pytest.mark.parametrize("coupling, fluid, np, message", [
    ("fix c all isph/porous", "", 1, "fix isph/porous: needs a fix isph/fluid defined before the run"),
    ("fix c all isph/porous colour blue", FLUID, 1, "unknown keyword 'colour' (known: fluid exchange porosity_min)"),
    ("fix c all isph/porous exchange fast", FLUID, 1, "keyword 'exchange' expects pairwise|paper, got 'fast'"),
    ("fix c all isph/porous porosity_min 1.5", FLUID, 1, "keyword 'porosity_min' expects a number in [0, 1)"),
    ("fix c all isph/porous fluid other", FLUID, 1, "no fix isph/fluid with ID 'other'"),
    ("fix c all isph/wall", "", 1, "fix isph/wall: needs a fix isph/fluid defined before the run"),
    ("fix c all isph/wall size 2", FLUID, 1, "fix isph/wall: unknown keyword 'size'"),
    ("fix c all isph/wall body", FLUID, 1, "fix isph/wall: keyword 'body' expects group-ID"),
    ("fix c all isph/wall body hull", FLUID, 1, "fix isph/wall: body group 'hull' does not exist"),
    ("group hull id 2\nfix c all isph/wall body hull", FLUID, 1,
     "isph/wall: 1 atoms of the group are not in the body group 'hull'"),
])
def test_bad_input_is_refused_with_a_clear_message(isphdem, tmp_path, coupling, fluid, np, message):
    proc = run_scene(isphdem, tmp_path, coupling, fluid=fluid, np=np)
    assert proc.returncode != 0
    out = proc.stdout + proc.stderr
    assert message in out, out[-2000:]


def test_ghost_cutoff_shorter_than_the_kernel_is_refused_in_parallel(isphdem, tmp_path):
    proc = run_scene(isphdem, tmp_path, "fix c all isph/porous", communicate="", np=2)
    assert proc.returncode != 0
    out = proc.stdout + proc.stderr
    assert "less than the kernel support r_e = 1.2; add 'communicate single cutoff 1.2'" in out, out[-2000:]


@pytest.mark.parametrize("style", ["isph/porous", "isph/wall"])
def test_coupled_scene_same_on_one_and_two_ranks(isphdem, tmp_path, style):
    case = ROOT / "cases" / ("settling" if style == "isph/porous" else "archimedes") / \
        ("in.settling" if style == "isph/porous" else "in.archimedes")
    variables = {"t_end": 0.05} if style == "isph/porous" else {"t_end": 0.05, "box": 1}
    logs = {}
    for np in (1, 2):
        cwd = tmp_path / f"np{np}"
        cwd.mkdir()
        run_script(isphdem, case, cwd, np=np, variables=dict(variables, out="out"))
        logs[np] = thermo_lines(cwd / "log.run")
    assert len(logs[1]) > 3
    # The grains are gathered and sorted by atom ID on every rank, so each rank computes the same
    # fluid and the same forces: equal to the last digit.
    assert logs[1] == logs[2]
