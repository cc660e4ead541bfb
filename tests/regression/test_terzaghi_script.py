"""fix terzaghi/density from input scripts: bad input is refused with a clear message, a piped
sphere's density and mass change together (its radius does not), and the quick-sand scene gives
the same thermo output on 1 and 2 ranks."""
import math
import re
import sys

import pytest

from conftest import GRANULAR_CONTACT, ROOT, run_script
from test_coupling_script import assert_thermo_agrees, thermo_table
from test_fluid_script import thermo_lines

sys.path.insert(0, str(ROOT / "scripts"))
from thermo import read_thermo  # noqa: E402

# One sphere (d = 0.5 cm, 2.63 g/cm3) held in a periodic column of water pushed upward by the mean
# pressure gradient: in clear water i_s = (0, 0, -i0) with i0 = -Gz/(rho g) - 1 = 0.2, while the
# lone sphere's porosity eps_s ~ 0.97 gives i_c = 1.63 (1 - eps_s) ~ 0.05 (Eq. 59): it pipes at
# the first fluid step, and as eps_s > eps_susp its density drops to rho_min (Eq. 64).
SCENE = """units cgs
atom_style granular
atom_modify map array sort 0 0
boundary p p p
communicate single cutoff 1.5 vel yes
newton off
region domain block 0 3 0 3 0 3
create_box 1 domain
create_atoms 1 single 1.25 1.25 1.25 units box
create_atoms 1 single 0.25 0.25 0.25 units box
set atom * diameter 0.5 density 2.63
group one id 1
{contact}
region water block INF INF INF INF INF INF units box
{fluid}
{porous}
{extra}
{coupling}
variable m equal mass(all)
compute rho all reduce sum f_pipe[10]
compute rad all property/atom radius
compute r all reduce sum c_rad
thermo_style custom step v_m c_rho c_r f_pipe[1] f_pipe[2] f_pipe[3] f_pipe[4] f_pipe[7]
thermo_modify norm no format float %.15g
timestep 1e-3
thermo 1
run 3
"""
FLUID = ("fix water all isph/fluid spacing 0.5 rho 1 nu 0.01 gravity 0 0 -981 fill water "
         "mean_pressure_gradient 0 0 -1177.2")
POROUS = "fix grains all isph/porous"


def run_scene(isphdem, tmp_path, coupling, porous=POROUS, fluid=FLUID, extra="", np=1):
    script = tmp_path / "in.test"
    script.write_text(SCENE.format(contact=GRANULAR_CONTACT, fluid=fluid, porous=porous, extra=extra, coupling=coupling))
    return run_script(isphdem, script, tmp_path, np=np, check=False)


@pytest.mark.parametrize("coupling, porous, extra, message", [
    ("fix pipe all terzaghi/density colour blue", POROUS, "",
     "fix terzaghi/density: unknown keyword 'colour' (known: Gs rho_min eps_ave eps_susp porous sign resultant)"),
    ("fix pipe all terzaghi/density", "", "",
     "fix terzaghi/density: needs a fix isph/porous (the spheres that may pipe) defined before the run"),
    ("fix pipe all terzaghi/density porous other", POROUS, "",
     "fix terzaghi/density: no fix isph/porous with ID 'other'"),
    ("fix pipe all terzaghi/density Gs 0.9", POROUS, "",
     "fix terzaghi/density: keyword 'Gs' expects a number > 1, got '0.9'"),
    ("fix pipe all terzaghi/density Gs", POROUS, "",
     "fix terzaghi/density: keyword 'Gs' expects value"),
    ("fix pipe all terzaghi/density eps_ave 0.9", POROUS, "",
     "fix terzaghi/density: eps_ave (0.9) must be below eps_susp (0.8), Eq. (64)"),
    ("fix pipe all terzaghi/density eps_susp 1.5", POROUS, "",
     "fix terzaghi/density: keyword 'eps_susp' expects a number in (0, 1], got '1.5'"),
    ("fix pipe all terzaghi/density sign inward", POROUS, "",
     "fix terzaghi/density: keyword 'sign' expects outward|absolute, got 'inward'"),
    ("fix pipe all terzaghi/density resultant -1", POROUS, "",
     "fix terzaghi/density: keyword 'resultant' expects a number in [0, 1], got '-1'"),
    ("fix pipe all terzaghi/density rho_min 3.0", POROUS, "",
     "fix terzaghi/density: rho_min 3 must be below the initial density 2.63 of atom 1"),
    ("fix pipe all terzaghi/density", "fix grains one isph/porous", "",
     "fix terzaghi/density: 1 atom(s) of group 'all' are not in the group of fix isph/porous grains"),
    ("fix pipe all terzaghi/density", POROUS, "fix body all rigid single",
     "fix terzaghi/density: 2 atom(s) of group 'all' belong to rigid bodies of fix body (rigid)"),
])
def test_bad_input_is_refused_with_a_clear_message(isphdem, tmp_path, coupling, porous, extra,
                                                   message):
    proc = run_scene(isphdem, tmp_path, coupling, porous=porous, extra=extra)
    assert proc.returncode != 0
    out = proc.stdout + proc.stderr
    assert message in out, out[-2000:]


def test_piped_sphere_loses_density_and_mass_together(isphdem, tmp_path):
    proc = run_scene(isphdem, tmp_path, "fix pipe all terzaghi/density rho_min 1.1")
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-3000:]
    t = read_thermo(tmp_path / "log.run")
    volume = math.pi / 6 * 0.5**3
    assert t["pipe[1]"][0] == 0 and t["pipe[3]"][0] == -1  # nothing before the first fluid step
    # after it: both spheres piped at once (eps_s > eps_susp: Eq. (64) gives rho_min)
    assert t["pipe[1]"][-1] == 2 and t["pipe[7]"][-1] == 2
    assert t["pipe[3]"][-1] == pytest.approx(1e-3)  # first piping at the first fluid step
    # rel 1e-12: the fix sets rho and rmass = rho V directly, thermo prints 15 digits
    assert t["rho"][-1] == pytest.approx(2 * 1.1, rel=1e-12)
    assert t["m"][0] == pytest.approx(2 * 2.63 * volume, rel=1e-12)
    assert t["m"][-1] == pytest.approx(2 * 1.1 * volume, rel=1e-12)  # rmass = rho 4/3 pi r^3
    assert t["pipe[2]"][-1] == pytest.approx(2 * (2.63 - 1.1) * volume, rel=1e-12)  # mass lost
    assert t["r"][-1] == pytest.approx(0.5, rel=1e-12)  # radii unchanged (2 x 0.25)
    log = (tmp_path / "log.run").read_text(errors="replace")
    assert "fix terzaghi/density: first piping at time 0.001 (step 1): 2 sphere(s)" in log


def test_density_law_reads_the_packing_not_the_floored_porosity(isphdem, tmp_path):
    # The lone spheres' packing porosity (~0.97) lies inside Eq. (64)'s band when it spans
    # 0.5-1.0; isph/porous floors the fluid's porosity at 0.999 above it. The density must follow
    # the packing (per-atom f_pipe[12]), as the law says how far the packing has loosened.
    scene = SCENE.replace("compute rad", "compute pk all reduce sum f_pipe[12]\ncompute rad").replace(
        "thermo_style custom step v_m c_rho", "thermo_style custom step v_m c_rho c_pk")
    script = tmp_path / "in.test"
    script.write_text(scene.format(contact=GRANULAR_CONTACT, fluid=FLUID,
                                   porous=POROUS + " porosity_min 0.999", extra="",
                                   coupling="fix pipe all terzaghi/density rho_min 1.1 eps_ave 0.5 eps_susp 1.0"))
    proc = run_script(isphdem, script, tmp_path, check=False)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-3000:]
    t = read_thermo(tmp_path / "log.run")
    packing, rho = t["pk"][1], t["rho"][1]  # step 1: both spheres piped at the first fluid step
    assert t["pipe[7]"][1] == 2
    assert 2 * 0.9 < packing < 2 * 0.999  # each below the floor, inside the band
    slope = (1.1 - 2.63) / (1.0 - 0.5)  # Eq. (64), linear in eps_s: the sum follows the sum
    # rel 1e-12: both sides are the same arithmetic on values thermo prints to 15 digits
    assert rho == pytest.approx(2 * 2.63 + slope * (packing - 2 * 0.5), rel=1e-12)
    assert rho > 2 * 2.63 + slope * (0.999 - 0.5) * 2 + 0.01  # not the floored reading


def test_quicksand_same_on_one_and_two_ranks(isphdem, tmp_path):
    case = ROOT / "cases" / "quicksand" / "in.quicksand"
    logs, tables = {}, {}
    for np in (1, 2):
        cwd = tmp_path / f"np{np}"
        cwd.mkdir()
        run_script(isphdem, case, cwd, np=np,
                   variables={"ratio": 1.3, "t_end": 0.01, "every": 10, "dt": 5e-4})
        text = (cwd / "log.run").read_text(errors="replace")
        if np == 2:
            assert "parallel: fluid decomposed over 2 ranks" in text
        logs[np] = [re.sub(r"most critical atom \d+ at \S+ \S+", "most critical atom", line)
                    for line in text.splitlines() if "first piping" in line]
        tables[np] = thermo_table(cwd / "log.run")
    # The spheres are gathered and sorted by atom ID on every rank, and the fluid is decomposed:
    # the grains' hydraulic gradients agree to the PPE tolerance (test_coupling_script), far
    # from the verdict's threshold at i_b = 1.3 i_c, so the same spheres pipe at the same step.
    # The most critical sphere is one of a symmetric layer's equal ties, which round-off picks.
    assert logs[1] and logs[1] == logs[2]
    assert_thermo_agrees(tables[1], tables[2])


@pytest.mark.parametrize("np", [1, 2, 4])
def test_normals_point_out_of_the_bed_across_periodic_sides(isphdem, tmp_path, np):
    """Eq. (62) on the quick-sand bed (5 x 5 spheres periodic in x and y, 10 layers): down under
    the bottom layer, up over the top one, and up (Eq. (60), the normal undefined) inside, for
    the spheres at the periodic sides as for the central ones (their neighbours come as images).
    On 2 and 4 ranks LIGGGHTS cuts the bed into layers (1 x 1 x N), and each rank computes the
    normals of its own spheres from the points within r_e of them: the same normals."""
    case = ROOT / "cases" / "quicksand" / "in.quicksand"
    run_script(isphdem, case, tmp_path, np=np, variables={"ratio": 0.5, "free": 0, "every": 1,
                                                          "t_end": 0.002, "dump": 1, "out": "out"})
    if np > 1:
        assert f"1 by 1 by {np} MPI processor grid" in (tmp_path / "log.run").read_text(errors="replace")
    lines = (tmp_path / "out" / "spheres.2.txt").read_text().splitlines()
    header = lines[8].split()[2:]
    rows = [dict(zip(header, map(float, line.split()))) for line in lines[9:]]
    assert len(rows) == 250
    bottom, top = min(r["z"] for r in rows), max(r["z"] for r in rows)
    for r in rows:
        normal = (r["f_pipe[4]"], r["f_pipe[5]"], r["f_pipe[6]"])
        expected = (0, 0, -1) if r["z"] == bottom else (0, 0, 1)
        # a lattice slab's normal: exact to round-off (measured 2e-16)
        assert normal == pytest.approx(expected, abs=1e-9), r
        # -i_s.n_s against the dumped i_s: the dump prints 6 significant digits
        assert r["f_pipe[7]"] == pytest.approx(-r["f_pipe[3]"] * expected[2], rel=1e-5), r
        assert r["f_pipe[8]"] > 0 and r["f_pipe[9]"] == 0 and r["f_pipe[10]"] == 2.63
    assert top - bottom == pytest.approx(4.5)


def test_verdicts_do_not_depend_on_the_order_of_the_fix_commands(isphdem, tmp_path):
    """The fix reads this step's i_s and eps_s from the solver, so defining it before the porous
    fix (it then joins the fluid's couplers first and runs first) changes nothing."""
    logs = []
    for order in ("after", "before"):
        cwd = tmp_path / order
        cwd.mkdir()
        coupling = "fix pipe all terzaghi/density"
        if order == "after":
            proc = run_scene(isphdem, cwd, coupling)
        else:  # the porous fix's line moves below this fix's
            proc = run_scene(isphdem, cwd, POROUS, porous=coupling)
        assert proc.returncode == 0, (proc.stdout + proc.stderr)[-3000:]
        logs.append(thermo_lines(cwd / "log.run"))
    assert any("first piping at time 0.001" in line for line in logs[0])
    assert logs[0] == logs[1]
