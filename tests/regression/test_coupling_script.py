"""fix isph/porous and fix isph/wall from input scripts: bad input is refused with a clear message,
and a coupled scene gives the same thermo output on 1 and 2 ranks (to the PPE tolerance)."""
import pytest

from conftest import ROOT, run_script
from test_fluid_script import last_output, thermo_lines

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
    ("fix c all isph/porous colour blue", FLUID, 1, "unknown keyword 'colour' (known: fluid exchange porosity_min solid_scale porosity_rate)"),
    ("fix c all isph/porous exchange fast", FLUID, 1, "keyword 'exchange' expects pairwise|paper, got 'fast'"),
    ("fix c all isph/porous porosity_min 1.5", FLUID, 1, "keyword 'porosity_min' expects a number in [0, 1)"),
    ("fix c all isph/porous solid_scale 0", FLUID, 1, "keyword 'solid_scale' expects a number in (0, 1], got '0'"),
    ("fix c all isph/porous porosity_rate yes", FLUID, 1, "keyword 'porosity_rate' expects off|implicit, got 'yes'"),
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


def thermo_table(log):
    """The thermo rows of a log as {column name: [values]}."""
    lines = thermo_lines(log)
    names = lines[0].split()
    rows = [[float(v) for v in line.split()] for line in lines[1:] if len(line.split()) == len(names)]
    return {name: [row[k] for row in rows] for k, name in enumerate(names)}


def assert_thermo_agrees(one, two, relative=1e-6):
    """Every column of two thermo tables within `relative` of its scale: its largest magnitude,
    but at least 1e-3 of the largest of its fix vector (f_bed[1..3]: the horizontal parts are
    round-off about 0). A PPE iteration count (water[5]) is not a result but the solver's path to
    it, partition-dependent with block SSOR: test_ppe_iterations_across_ranks checks it."""
    assert len(one["Step"]) > 3 and one.keys() == two.keys() and one["Step"] == two["Step"]
    groups = {}
    for name, values in one.items():
        groups[name.split("[")[0]] = max([groups.get(name.split("[")[0], 0.0)] + [abs(v) for v in values])
    for name, values in one.items():
        if name == "water[5]":  # PPE iterations
            continue
        scale = max(max(abs(v) for v in values), 1e-3 * groups[name.split("[")[0]])
        worst = max(abs(a - b) for a, b in zip(values, two[name]))
        assert worst <= relative * scale, (name, worst, scale, values, two[name])


def iterations_within_one(serial, decomposed):
    # isph-cg's Jacobi preconditioner is one row's diagonal: its iterates do not depend on the
    # partition, so neither does the count, up to round-off deciding the last iteration.
    assert all(abs(a - b) <= 1 for a, b in zip(serial, decomposed)), (serial, decomposed)


@pytest.mark.parametrize("style", ["isph/porous", "isph/wall"])
def test_coupled_scene_same_on_one_and_two_ranks(isphdem, tmp_path, style):
    case = ROOT / "cases" / ("settling" if style == "isph/porous" else "archimedes") / \
        ("in.settling" if style == "isph/porous" else "in.archimedes")
    variables = {"t_end": 0.05} if style == "isph/porous" else {"t_end": 0.05, "box": 1}
    tables = {}
    for np in (1, 2):
        cwd = tmp_path / f"np{np}"
        cwd.mkdir()
        run_script(isphdem, case, cwd, np=np, variables=dict(variables, out="out"))
        log = (cwd / "log.run").read_text(errors="replace")
        if np == 2:  # the coupling runs on the decomposed fluid, not replicated
            assert "parallel: fluid decomposed over 2 ranks" in log, log[-3000:]
        tables[np] = thermo_table(cwd / "log.run")
    # The fluid is split over the ranks (isph/PARALLEL.md): the sums run in another order and the
    # PPE is solved on another partition, so the runs agree to the PPE tolerance (1e-8 relative
    # residual, condition number ~(H / r0)^2 ~ 100 here), not bit for bit: 1e-6 of a column's
    # scale is that bound with a margin of 100. The default PPE backend, isph-ssor, is block SSOR
    # over the ranks: its iterations depend on the partition (test_ppe_iterations_across_ranks).
    assert_thermo_agrees(tables[1], tables[2])


def test_ppe_iterations_across_ranks(isphdem, tmp_path):
    # The floating box of cases/archimedes, 0.05 s, on 1, 2 and 4 ranks with both CG backends.
    # isph-cg: the same count at any N. isph-ssor is SSOR on each rank's block of rows, Jacobi
    # between the blocks: at N = 1 it is full SSOR, and as the blocks shrink it loses the coupling
    # across their seams, so its count grows with N, but stays at most Jacobi's (isph-cg), which
    # has no coupling at all; a broken block or seam would break either bound. Measured: isph-cg 35 at N = 1, 2, 4; isph-ssor 14, 18-19, 19-20.
    case = ROOT / "cases" / "archimedes" / "in.archimedes"
    counts = {}
    for solver in ("isph-cg", "isph-ssor"):
        for np in (1, 2, 4):
            cwd = tmp_path / f"{solver}_np{np}"
            cwd.mkdir()
            run_script(isphdem, case, cwd, np=np, variables={
                "t_end": 0.05, "box": 1, "out": "out", "ppe_solver": solver})
            counts[solver, np] = thermo_table(cwd / "log.run")["water[5]"][1:]  # step 0: no solve
    print(counts)
    assert min(counts["isph-ssor", 1]) > 0
    for np in (2, 4):
        iterations_within_one(counts["isph-cg", 1], counts["isph-cg", np])
        # One iteration of slack each way: round-off decides the last one (as for isph-cg).
        for i, jacobi in enumerate(counts["isph-cg", np]):
            fewer_blocks = counts["isph-ssor", np // 2][i]
            assert fewer_blocks - 1 <= counts["isph-ssor", np][i] <= jacobi + 1, (np, i, counts)


@pytest.mark.parametrize("porosity_rate", ["off", "implicit"])
def test_fluidised_bed_agrees_on_one_two_and_four_ranks(isphdem, tmp_path, porosity_rate):
    # The coupled fluidised bed (cases/fluidised_bed: 288 DEM spheres, 1152 water particles, a
    # column periodic along x, y and z) driven at i0 = 0.9, which lifts the bed onto its ceiling,
    # for 200 fluid steps (4000 DEM steps) on 1, 2 and 4 ranks. LIGGGHTS cuts the column along z
    # (1 x 1 x N), so at 4 ranks the water crosses the periodic seam between the top and bottom
    # sub-boxes (before migrate() took a wrapped position's nearest image, the 4-rank run stopped
    # at the first crossing). Tolerances, from the PPE's (relative residual 1e-8, condition
    # number ~(Lz / r0)^2 = 1e3): a step's pressures differ by ~1e-5 of rho g Lz, so 1 % of
    # rho g Lz is that bound with a margin of 1000, and 1e-3 r0 in the positions bounds the drift
    # over 200 steps as in tests/unit/isph_mpi/test_fluid_decomposed.cpp; the DEM columns (bed
    # height and speed, the contact force on the ceiling, the drag) within 1e-6 of their scale.
    # With porosity_rate implicit the grains' Schur-complement rows reach rows on other ranks
    # beyond the ghost layer (gathered every step).
    case = ROOT / "cases" / "fluidised_bed" / "in.fluidised_bed"
    r0, rho_g_Lz = 0.5, 1.0 * 981.0 * 16.0
    tables, outputs = {}, {}
    for np in (1, 2, 4):
        cwd = tmp_path / f"np{np}"
        cwd.mkdir()
        run_script(isphdem, case, cwd, np=np, variables={
            "inputs": ROOT / "liggghts_inputs", "i0": 0.9, "t_end": 0.2, "output_every": 200,
            "out": "out", "porosity_rate": porosity_rate})
        log = (cwd / "log.run").read_text(errors="replace")
        if np > 1:
            assert f"parallel: fluid decomposed over {np} ranks" in log, log[-3000:]
        tables[np] = thermo_table(cwd / "log.run")
        outputs[np] = last_output(cwd / "out")
    reference, one = outputs[1], tables[1]
    assert min(one["ceiling"]) < 0.0  # the bed was lifted onto the ceiling
    for np in (2, 4):
        out, table = outputs[np], tables[np]
        assert (out["id"] == reference["id"]).all() and (out["kind"] == reference["kind"]).all()
        dx = abs(out["position"] - reference["position"]).max()
        dp = abs(out["pressure"] - reference["pressure"]).max()
        print(f"np {np}: max |dx| {dx / r0:.3e} r0, max |dp| {dp / rho_g_Lz:.3e} rho g Lz")
        assert dx < 1e-3 * r0
        assert dp < 1e-2 * rho_g_Lz
        assert table["Step"] == one["Step"]
        for name in ("zbed", "vbed", "ceiling", "drag[3]", "drag[6]", "seen[1]", "seen[2]"):
            scale = max(abs(v) for v in one[name])
            worst = max(abs(a - b) for a, b in zip(one[name], table[name]))
            assert worst <= 1e-6 * scale, (np, name, worst, scale)


@pytest.mark.parametrize("hold, answering", [({}, 288), ({"carry": 5.0}, 0), ({"freeze": 1}, 0)])
def test_porosity_rate_counts_the_grains_that_answer_the_pressure(isphdem, tmp_path, hold, answering):
    # With porosity_rate implicit only grains the water's force accelerates get a response term
    # in the PPE: the fluidised bed with its integrator (fix nve/sphere) answers; carried by fix
    # move, or held by fix freeze with nve/sphere still on, it does not. Three fluid steps each.
    run_script(isphdem, ROOT / "cases" / "fluidised_bed" / "in.fluidised_bed", tmp_path, variables={
        "inputs": ROOT / "liggghts_inputs", "t_end": 0.003, "output_every": 0, "out": "out",
        "porosity_rate": "implicit", **hold})
    log = (tmp_path / "log.run").read_text(errors="replace")
    assert f"porosity_rate: {answering} of 288 grains answer the pressure" in log, log[-2000:]


@pytest.mark.parametrize("every", [1, 4])
def test_added_mass_estimated_every_n_fluid_steps(isphdem, tmp_path, every):
    """fix isph/fluid added_mass_every N: the moving block's added mass (f_walls[4], thermo after
    each fluid step) is estimated at fluid steps 1, N + 1, 2 N + 1, ... and kept in between; with
    N = 1 it is new every step. The floating box of cases/floating_box, dropped from the surface."""
    deck = (ROOT / "cases" / "floating_box" / "in.floating_box").read_text()
    deck = deck.replace("output_path ${out}", f"output_path ${{out}} added_mass_every {every}")
    deck = deck.replace("thermo          100", "thermo          10")  # every fluid step
    script = tmp_path / "in.box"
    script.write_text(deck)
    run_script(isphdem, script, tmp_path, variables={
        "inputs": ROOT / "liggghts_inputs", "t_end": 0.02, "drop": 0.0, "oe": 0, "out": "out"})
    log = (tmp_path / "log.run").read_text(errors="replace")
    assert (f"added mass estimated every {every} fluid steps" in log) == (every > 1)
    table = thermo_table(tmp_path / "log.run")
    steps, mass = table["Step"], table["walls[4]"]
    fluid_step = [int(s) // 10 for s in steps]
    kept = changed = 0
    for k in range(1, len(mass)):
        n = fluid_step[k]
        if n < 2:
            continue
        if (n - 1) % every == 0:
            changed += mass[k] != mass[k - 1]
        else:
            assert mass[k] == mass[k - 1], (n, mass[k - 1], mass[k])
            kept += 1
    print(f"added_mass_every {every}: {changed} new estimates, {kept} steps kept; M_a {mass[1]:.4g} .. {mass[-1]:.4g} g")
    assert changed >= (19 // every) - 1  # each new estimate differs from the last (the block sinks)
    assert kept == (0 if every == 1 else sum(1 for n in range(2, 21) if (n - 1) % every))
