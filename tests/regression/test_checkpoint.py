"""Checkpoint and restart (fix isph/fluid `checkpoint every N file PATH`, `restart PATH`).

A small 2-d dam break (400 water particles, r0 = 2.5 mm, dt_ISPH = 2 x 1e-4 s, 0.02 s per half): a run of 2M
DEM steps against a run of M, a restart from its checkpoint and M more steps; a checkpoint
killed between writing and committing; checkpoints of other scenes refused.
"""
import os
import signal
import subprocess
import sys

import h5py
import numpy as np
import pytest

from conftest import GRANULAR_CONTACT, ISPHDEM, MPI_ENV, ROOT, run_script

sys.path.insert(0, str(ROOT / "scripts"))
from isph_output import read_checkpoint, read_xdmf  # noqa: E402

M = 200  # DEM steps = 100 fluid steps
EVERY = 40  # DEM steps between checkpoints (20 fluid steps)

HEAD = """units si
dimension 2
atom_style atomic
atom_modify map array sort 0 0
boundary f f p
"""
BOX = """region box block 0 0.1 0 0.1 -0.5 0.5
create_box 1 box
mass 1 1.0
"""
FLUID = """timestep 1e-4
region water block 0 ${wx} 0 0.05 -0.5 0.5
fix water all isph/fluid spacing ${r0} rho 1000 nu 1e-6 gravity 0 -9.81 0 fill water &
    wall xlo xhi ylo every 2 checkpoint every 20 file ${ck} ${extra}
thermo_style custom step f_water[1] f_water[3] f_water[5] f_water[7]
thermo 20
run ${steps}
"""
FRESH = HEAD + BOX + FLUID
RESTART = HEAD + "read_restart ${from}/liggghts.restart\n" + FLUID


def scene(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def run(tmp_path, name, text, np=1, check=True, **variables):
    values = {"r0": 0.0025, "wx": 0.05, "extra": "", "steps": M}
    values.update(variables)
    if "from" in values and values["extra"] == "":
        values["extra"] = f"restart {values['from']}"
    return run_script(ISPHDEM, scene(tmp_path, name, text), tmp_path, np=np, variables=values,
                      check=check)


def state(path):
    with h5py.File(path, "r") as f:
        return {k: f["particles"][k][()] for k in f["particles"]}, dict(f.attrs)


def test_python_reader_reads_a_checkpoint(tmp_path):
    run(tmp_path, "in.half", FRESH, ck="half/ck", steps=EVERY)
    c = read_checkpoint(tmp_path / "half" / "ck")
    fields, attrs = state(tmp_path / "half" / "ck" / "fluid.h5")
    assert all(np.array_equal(c[k], fields[k]) for k in fields)
    assert (c["steps"], c["dem_step"], c["next_id"]) == (EVERY // 2, EVERY, len(c["id"]))
    assert c["time"] == pytest.approx(EVERY * 1e-4)


def last_thermo(log):
    rows = [line.split() for line in open(log, errors="replace")]
    return [r for r in rows if len(r) == 5 and r[0].isdigit()][-1]


# A level-control zone over the reservoir (x < 2 cm) holds it at 10 cm by adding particles as
# the column collapses: the checkpoint carries the particles it added and the next ID.
LEVEL = "level 0 0.02 0.1"


# At 2 ranks the fluid is decomposed (LIGGGHTS's sub-domains meet at x = 5 cm, through the
# column): each rank writes its owned particles into the one file, and a restart at 2 ranks
# gives each rank back the rows it wrote, in their order, so the run continues bit for bit.
@pytest.mark.parametrize("ranks, extra", [(1, ""), (2, ""), (1, LEVEL), (2, LEVEL)])
def test_restart_continues_bit_identical(tmp_path, ranks, extra):
    run(tmp_path, "in.full", FRESH, np=ranks, ck="full/ck", steps=2 * M, extra=extra)
    full_thermo = last_thermo(tmp_path / "log.run")
    if ranks > 1:
        assert f"parallel: fluid decomposed over {ranks} ranks" in (tmp_path / "log.run").read_text()
    run(tmp_path, "in.half", FRESH, np=ranks, ck="half/ck", extra=extra)
    assert os.readlink(tmp_path / "half" / "ck") == f"ck.{M}"
    run(tmp_path, "in.restart", RESTART, np=ranks, ck="again/ck",
        **{"from": "half/ck", "extra": f"{extra} restart half/ck"})
    assert last_thermo(tmp_path / "log.run") == full_thermo
    full, full_attrs = state(tmp_path / "full" / "ck" / "fluid.h5")
    again, again_attrs = state(tmp_path / "again" / "ck" / "fluid.h5")
    assert sorted(full) == sorted(again)
    differ = [k for k in full if not np_equal(full[k], again[k])]
    assert not differ, f"fields differ after the restart: {differ}"
    assert full_attrs["time"] == again_attrs["time"]
    assert list(full_attrs["counters"]) == list(again_attrs["counters"])
    half, _ = state(tmp_path / "half" / "ck" / "fluid.h5")
    common = np.intersect1d(full["id"], half["id"])
    def at(s):  # positions of the particles both states hold, by ID
        return s["position"][np.argsort(s["id"])][np.isin(np.sort(s["id"]), common)]
    moved = np.linalg.norm(at(full) - at(half), axis=1)
    print(f"np {ranks} {extra}: {int((full['kind'] == 0).sum())} water particles "
          f"({full_attrs['counters'][3]} added by level control), moved up to "
          f"{moved.max():.3g} m in the second half; every field bit-identical after the restart")


def by_id(fields):
    order = np.argsort(fields["id"])
    return {k: v[order] for k, v in fields.items()}


# A checkpoint of a decomposed run restarted at another rank count (2 -> 1, 1 -> 2): the file
# has the serial layout, each rank keeps the particles it owns; the continuation is the other
# rank count's run, which agrees with the uninterrupted one to the PPE tolerance, not bit for
# bit (the SPH sums and the level's sum are added in another order, the PPE is partitioned
# otherwise): the same ids and counters, positions within 1e-3 r0, pressures within 1 % of
# rho g H (the relative residual 1e-8 times the condition number ~(H / r0)^2 = 400 of the PPE
# bounds a step's difference by ~4e-6 rho g H), as between any two rank counts.
@pytest.mark.parametrize("write_ranks, read_ranks", [(2, 1), (1, 2)])
def test_restart_at_another_rank_count_agrees_to_round_off(tmp_path, write_ranks, read_ranks):
    r0, rho_g_H = 0.0025, 1000 * 9.81 * 0.05
    run(tmp_path, "in.full", FRESH, np=write_ranks, ck="full/ck", steps=2 * M, extra=LEVEL)
    run(tmp_path, "in.half", FRESH, np=write_ranks, ck="half/ck", extra=LEVEL)
    run(tmp_path, "in.restart", RESTART, np=read_ranks, ck="again/ck",
        **{"from": "half/ck", "extra": f"{LEVEL} restart half/ck"})
    log = (tmp_path / "log.run").read_text()
    if read_ranks > 1:
        assert f"parallel: fluid decomposed over {read_ranks} ranks" in log
    full, full_attrs = state(tmp_path / "full" / "ck" / "fluid.h5")
    again, again_attrs = state(tmp_path / "again" / "ck" / "fluid.h5")
    assert list(full_attrs["counters"])[:5] == list(again_attrs["counters"])[:5]  # steps, ids, counts
    a, b = by_id(full), by_id(again)
    assert np.array_equal(a["id"], b["id"]) and np.array_equal(a["kind"], b["kind"])
    fluid = a["kind"] == 0
    dx = np.abs(a["position"] - b["position"]).max()
    dp = np.abs(a["pressure"][fluid] - b["pressure"][fluid]).max()
    print(f"checkpoint of {write_ranks} rank(s) restarted at {read_ranks}: "
          f"{int(fluid.sum())} water particles ({full_attrs['counters'][3]} added), "
          f"max |dx| {dx / r0:.3e} r0, max |dp| {dp / rho_g_H:.3e} rho g H")
    assert dx < 1e-3 * r0
    assert dp < 1e-2 * rho_g_H


def np_equal(a, b):
    return a.shape == b.shape and a.dtype == b.dtype and np.array_equal(a, b)


def test_checkpoint_killed_before_its_commit_leaves_the_previous_one(tmp_path):
    run(tmp_path, "in.full", FRESH, ck="full/ck", steps=2 * M)
    # Kill -9 the run while its second checkpoint (step 2M) is written but not committed.
    script = scene(tmp_path, "in.killed", FRESH)
    cmd = [str(ISPHDEM), "-in", str(script), "-log", "log.killed", "-echo", "none",
           "-var", "r0", "0.0025", "-var", "wx", "0.05", "-var", "extra", "",
           "-var", "ck", "killed/ck", "-var", "steps", str(3 * M)]
    env = dict(os.environ, **MPI_ENV, ISPHDEM_CHECKPOINT_PAUSE=f"{2 * M} 60")
    proc = subprocess.Popen(cmd, cwd=tmp_path, env=env, stdout=subprocess.PIPE, text=True,
                            errors="replace")
    for line in proc.stdout:
        if "pausing before the commit" in line:
            proc.send_signal(signal.SIGKILL)
            break
    proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    killed = tmp_path / "killed"
    previous = 2 * M - EVERY
    assert os.readlink(killed / "ck") == f"ck.{previous}"  # the link still names the previous one
    assert (killed / f"ck.{2 * M}").is_dir()  # the uncommitted folder is left behind
    _, attrs = state(killed / "ck" / "fluid.h5")
    assert attrs["counters"][7] == previous  # the DEM step
    # The previous checkpoint restarts and continues to the uninterrupted result.
    run(tmp_path, "in.restart", RESTART, ck="again/ck", steps=EVERY, **{"from": "killed/ck"})
    full, _ = state(tmp_path / "full" / "ck" / "fluid.h5")
    again, _ = state(tmp_path / "again" / "ck" / "fluid.h5")
    assert all(np_equal(full[k], again[k]) for k in full)


@pytest.mark.parametrize("change, message", [
    ({"r0": 0.005}, "is of another scene: spacing 0.002500 there, 0.005000 here"),
    ({"wx": 0.04}, "the checkpoint has 400 fluid particles, this scene fills 320"),
    ({"extra": "restart half/ck.missing"}, "'half/ck.missing' is not an HDF5 file"),
    ({"extra": "restart other/ck"}, f"holds DEM step {2 * M}, LIGGGHTS is at step {M}"),
])
def test_checkpoint_of_another_scene_is_refused(tmp_path, change, message):
    run(tmp_path, "in.half", FRESH, ck="half/ck")
    run(tmp_path, "in.other", FRESH, ck="other/ck", steps=2 * M)
    proc = run(tmp_path, "in.restart", RESTART, check=False, ck="again/ck",
               **{"from": "half/ck", **change})
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0
    assert "ERROR: fix isph/fluid: restart: " in out, out[-2000:]
    assert message in out, out[-2000:]


# Coupled: five spheres (d = 0.5 cm, 2.65 g/cm3) sinking in 4 cm of water of a 3-d periodic
# column (r0 = 0.5 cm, 10 DEM steps per fluid step), the last two in contact at the start
# (granular contact law with history), with fix isph/porous and fix terzaghi/density.
CONTACT = GRANULAR_CONTACT
COUPLED_HEAD = """units cgs
atom_style granular
atom_modify map array sort 0 0
boundary p p f
communicate single cutoff 1.5 vel yes
newton off
"""
COUPLED_ATOMS = """region domain block 0 3 0 3 0 6
create_box 1 domain
create_atoms 1 single 1.1 1.3 3.0 units box
create_atoms 1 single 2.1 1.6 2.5 units box
create_atoms 1 single 1.5 2.2 3.5 units box
create_atoms 1 single 0.6 0.7 2.0 units box
create_atoms 1 single 0.6 0.7 2.48 units box
set atom * diameter 0.5 density 2.65
"""
COUPLED = CONTACT + """region water block 0 3 0 3 0 4
fix water all isph/fluid spacing 0.5 rho 1 nu 0.01 gravity 0 0 -981 fill water wall zlo &
    every 10 checkpoint every 10 file ${ck} ${extra}
fix drag all isph/porous
fix pipe all terzaghi/density
fix grav all gravity 981 vector 0 0 -1
fix move all nve/sphere
timestep 1e-4
variable x1 equal x[1]
variable z1 equal z[1]
variable x5 equal x[5]
variable z5 equal z[5]
variable vz5 equal vz[5]
compute seen all reduce sum f_drag[7]
thermo_style custom step v_x1 v_z1 v_x5 v_z5 v_vz5 f_pipe[8] f_water[3] f_drag[6] c_seen
thermo_modify norm no format float %.17g
thermo 100
run ${steps}
"""


def coupled_restart(tmp_path, atoms, scene, ranks):
    """Runs scene for 2M steps, and for M + restart + M; returns the last thermo rows of both,
    the largest difference of the fluid particles' positions, the restart's output and the steps
    whose thermo lines differ (printed)."""
    fresh = COUPLED_HEAD + atoms + scene
    again = COUPLED_HEAD + "read_restart ${from}/liggghts.restart\n" + scene
    run(tmp_path, "in.full", fresh, np=ranks, ck="full/ck", steps=2 * M)
    full_rows = coupled_thermo(tmp_path / "log.run")
    full_row = [float(v) for v in last_coupled_thermo(tmp_path / "log.run")]
    run(tmp_path, "in.half", fresh, np=ranks, ck="half/ck")
    proc = run(tmp_path, "in.restart", again, np=ranks, ck="again/ck", **{"from": "half/ck"})
    again_rows = coupled_thermo(tmp_path / "log.run")
    again_row = [float(v) for v in last_coupled_thermo(tmp_path / "log.run")]
    # The restart's own first thermo line (step M, printed by its setup) included.
    differ = [step for step in again_rows if again_rows[step] != full_rows.get(step)]
    for step in differ:
        print(f"step {step}: {' '.join(full_rows[step])}\n    restart: {' '.join(again_rows[step])}")
    assert full_row[0] == again_row[0] == 2 * M
    full, _ = state(tmp_path / "full" / "ck" / "fluid.h5")
    back, _ = state(tmp_path / "again" / "ck" / "fluid.h5")
    water = np.abs(full["position"] - back["position"]).max()
    return full_row, again_row, water, proc.stdout, differ


@pytest.mark.parametrize("ranks", [1, 2])
def test_coupled_restart_agrees(tmp_path, ranks):
    full_row, again_row, water, out, differ = coupled_restart(tmp_path, COUPLED_ATOMS, COUPLED, ranks)
    assert not differ  # every thermo line, the restart step's own included
    # The coupling fixes' state comes back through LIGGGHTS's restart.
    assert "Resetting per-atom state of Fix drag Style isph/porous" in out
    assert "Resetting global state of Fix pipe Style terzaghi/density" in out
    r0 = 0.5
    atoms = max(abs(a - b) for a, b in zip(full_row[1:5], again_row[1:5]))
    print(f"np {ranks}: after {M} DEM steps past the restart, sphere positions differ by "
          f"{atoms:.3g} cm, water positions by {water:.3g} cm (r0 = {r0} cm); "
          f"sphere 5 moved {abs(full_row[4] - 2.48):.3g} cm")
    assert atoms <= 1e-3 * r0 and water <= 1e-3 * r0


def coupled_thermo(log):
    """The thermo rows of a coupled scene's log, by step (the last printed wins)."""
    def numbers(row):
        try:
            return [float(v) for v in row]
        except ValueError:
            return None
    rows = [line.split() for line in open(log, errors="replace")]
    return {int(r[0]): r for r in rows if len(r) in (8, 10) and r[0].isdigit() and numbers(r)}


def last_coupled_thermo(log):
    rows = coupled_thermo(log)
    return rows[max(rows)]


def test_restarted_output_series_stays_whole(tmp_path):
    out = "output_every 20 output_path {}"
    run(tmp_path, "in.full", FRESH, ck="full/ck", steps=2 * M, extra=out.format("o_full"))
    run(tmp_path, "in.half", FRESH, ck="half/ck", extra=out.format("o"))
    run(tmp_path, "in.restart", RESTART, ck="again/ck",
        **{"from": "half/ck", "extra": out.format("o") + " restart half/ck"})
    full = [(step, time) for step, time, _ in read_xdmf(tmp_path / "o_full" / "fluid.xdmf")]
    again = [(step, time) for step, time, _ in read_xdmf(tmp_path / "o" / "fluid.xdmf")]
    assert len(full) == 2 * M // 2 // 20 + 1
    assert again == full
    assert (tmp_path / "o_full" / "fluid.xdmf").read_text() == (tmp_path / "o" / "fluid.xdmf").read_text()


# Resolved coupling: a 1.5 cm block of 27 spheres (fix isph/wall + fix rigid single, 0.5 g/cm3)
# dropped onto 3 cm of water in a periodic column. Gravity is defined before isph/wall, so that
# the setup of a run scales it too (with the order reversed the restart ends 4e-4 cm off).
WALL_ATOMS = """region domain block 0 3 0 3 0 6
create_box 1 domain
lattice sc 0.5 origin 0.5 0.5 0.5
region block block 0.75 2.2 0.75 2.2 3.25 4.7 units box
create_atoms 1 region block
set atom * diameter 0.5 density 0.955
"""
WALL = CONTACT + """neigh_modify exclude type 1 1
region water block 0 3 0 3 0 3
fix water all isph/fluid spacing 0.5 rho 1 nu 0.01 gravity 0 0 -981 fill water wall zlo &
    every 10 checkpoint every 10 file ${ck} ${extra}
fix grav all gravity 981 vector 0 0 -1
fix walls all isph/wall
fix body all rigid single
timestep 1e-4
variable zc equal xcm(all,z)
variable xc equal xcm(all,x)
variable vz equal vcm(all,z)
variable omx equal omega(all,x)
thermo_style custom step v_xc v_zc v_vz v_omx f_walls[3] f_walls[5] f_water[3]
thermo_modify norm no format float %.17g
thermo 100
run ${steps}
"""


@pytest.mark.parametrize("ranks", [1, 2])
def test_wall_body_restart_agrees(tmp_path, ranks):
    full_row, again_row, water, out, _ = coupled_restart(tmp_path, WALL_ATOMS, WALL, ranks)
    assert "Resetting global state of Fix walls Style isph/wall" in out
    r0 = 0.5
    body = max(abs(a - b) for a, b in zip(full_row[1:3], again_row[1:3]))
    print(f"np {ranks}: after {M} DEM steps past the restart, the block's centre differs by "
          f"{body:.3g} cm, water and wall particles by {water:.3g} cm (r0 = {r0} cm); "
          f"its centre sank {3.75 - full_row[2]:.3g} cm, pressure force {full_row[5]:.4g} dyn")
    assert body <= 1e-3 * r0 and water <= 1e-3 * r0


def test_wall_checkpoint_needs_its_wall_fix(tmp_path):
    run(tmp_path, "in.half", COUPLED_HEAD + WALL_ATOMS + WALL, ck="half/ck", steps=100)
    again = COUPLED_HEAD + "read_restart ${from}/liggghts.restart\n" + \
        WALL.replace("fix walls all isph/wall\n", "").replace(" f_walls[3] f_walls[5]", "")
    proc = run(tmp_path, "in.restart", again, check=False, ck="again/ck", steps=20,
               **{"from": "half/ck"})
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0
    assert "the checkpoint holds 1 moving-wall blocks (fix isph/wall), this scene moves 0" in out, \
        out[-2000:]


def test_piping_state_restarts(tmp_path):
    # The quick-sand sphere of test_terzaghi_script pipes at the first fluid step: its density
    # falls (Eq. 64) and the totals count it; all of that must come back from the restart file.
    from test_terzaghi_script import FLUID as PIPE_FLUID, POROUS, SCENE as PIPE_SCENE
    fluid = PIPE_FLUID + " checkpoint every 3 file ${ck}"
    fresh = PIPE_SCENE.format(contact=GRANULAR_CONTACT, fluid=fluid, porous=POROUS, extra="",
                              coupling="fix pipe all terzaghi/density").replace("run 3", "run ${steps}")
    start, end = fresh.index("region domain"), fresh.index("group one")
    again = fresh[:start] + "read_restart ${from}/liggghts.restart\n" + fresh[end:]
    rows = {}
    for name, text, steps, extra in (("full", fresh, 6, {}), ("half", fresh, 3, {}),
                                     ("again", again, 3, {"from": "half/ck"})):
        script = scene(tmp_path, f"in.{name}", text.replace("${from}", extra.get("from", "")))
        proc = run_script(ISPHDEM, script, tmp_path, variables={"ck": f"{name}/ck", "steps": steps})
        table = [line.split() for line in proc.stdout.splitlines()]
        rows[name] = [r for r in table if len(r) == 9 and r[0].isdigit()][-1]
    assert rows["full"][0] == rows["again"][0] == "6"
    # mass, summed density, radii, piping now, mass lost, time and place of the first piping,
    # spheres that have piped
    assert rows["again"] == rows["full"]
    assert float(rows["full"][6]) > 0.0 and float(rows["full"][8]) == 2  # both spheres piped
    print("piping restart: thermo at step 6 identical:", " ".join(rows["full"]))
