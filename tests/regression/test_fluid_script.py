"""fix isph/fluid from input scripts: bad input is refused with a clear message, and a fluid
scene agrees on 1, 2 and 4 ranks (decomposed)."""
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
    (GOOD + " ppe_solver magic", "keyword 'ppe_solver' expects one of isph-cg isph-ssor eigen-cg"),
    (GOOD + " closest_approach 1.2", "keyword 'closest_approach' expects 0 <= d/r0 < 1"),
    (GOOD + " unsaturated 1.2", "keyword 'unsaturated' expects 0 <= ratio < 1"),
    (GOOD + " added_mass_every 0", "keyword 'added_mass_every' expects N >= 1"),
    (GOOD + " level_damping 0.1", "keyword 'level_damping' must follow a 'level' keyword"),
    (GOOD + " level 0 0.02 0.05 level_damping 0", "keyword 'level_damping' expects a time > 0"),
    (GOOD + " porous_surface linked", "keyword 'porous_surface' expects local or connected, got 'linked'"),
    (GOOD + " gradient_correction some", "keyword 'gradient_correction' expects auto, all, surface or cut"),
    (GOOD.replace("gravity 0 -9.81 0", "gravity 0 -9.81 1"), "gz must be 0"),
    (GOOD + " checkpoint 10 ck", "keyword 'checkpoint' expects: checkpoint every N file PATH"),
    (GOOD + " checkpoint every -1 file ck", "keyword 'checkpoint' expects every N with N >= 0"),
    (GOOD + " probe_output every 0 file p.csv", "keyword 'probe_output' expects every N with N >= 1"),
    (GOOD + " probe_output every 5", "keyword 'probe_output' expects: probe_output every N file PATH"),
    (GOOD + " wave_gauge 0.5", "keyword 'wave_gauge': x 0.5 lies outside the box"),
    (GOOD.replace("gravity 0 -9.81 0", "gravity -9.81 0 0") + " wave_gauge 0.05",
     "keyword 'wave_gauge' needs gravity along -y (2-d) or -z (3-d)"),
])
def test_bad_input_is_refused_with_a_clear_message(isphdem, tmp_path, fix_args, message):
    proc = run_fix(isphdem, tmp_path, fix_args)
    assert proc.returncode != 0
    out = proc.stdout + proc.stderr
    assert "ERROR: fix isph/fluid: " in out
    assert message in out, out[-2000:]


def thermo_lines(log):
    lines, inside = [], False
    for line in open(log, errors="replace"):
        if line.split()[:1] == ["Step"]:
            inside = True
        elif line.startswith("Loop time"):
            inside = False
        if inside and not line.startswith("fix isph/fluid"):  # its timing and effects lines
            lines.append(line)
    return lines


def last_output(folder):
    """The last HDF5 output of a run, rows sorted by particle id (the row order depends on the
    rank count in a decomposed run)."""
    import sys
    sys.path.insert(0, str(ROOT / "scripts"))
    import isph_output
    step = isph_output.read_step(isph_output.list_steps(folder, "fluid")[-1][2])
    order = step["id"].argsort()
    return {k: (v[order] if hasattr(v, "shape") and v.shape[:1] == order.shape else v)
            for k, v in step.items()}


def test_fluid_scene_agrees_on_one_two_and_four_ranks(isphdem, tmp_path):
    # The dam break without coupling runs decomposed over LIGGGHTS's sub-domains at 2 and 4
    # ranks: the same particles (ids) in the last output, the surge front within 0.1 %, the
    # thermo columns to the PPE tolerance (the solves differ by partition, at 1e-8).
    case = ROOT / "cases" / "dambreak" / "in.dambreak"
    logs, outputs = {}, {}
    for np in (1, 2, 4):
        cwd = tmp_path / f"np{np}"
        cwd.mkdir()
        run_script(isphdem, case, cwd, np=np, variables={"res": 20, "T_end": 1.0, "out": "out"})
        logs[np] = thermo_lines(cwd / "log.run")
        outputs[np] = last_output(cwd / "out")
        text = (cwd / "log.run").read_text(errors="replace")
        if np > 1:
            assert f"parallel: fluid decomposed over {np} ranks" in text
    assert len(logs[1]) > 3
    reference = outputs[1]
    front = reference["position"][reference["kind"] == 0, 0].max()
    for np in (2, 4):
        out = outputs[np]
        assert out["step"] == reference["step"]
        assert (out["id"] == reference["id"]).all()
        assert (out["kind"] == reference["kind"]).all()
        np_front = out["position"][out["kind"] == 0, 0].max()
        print(f"np {np}: {len(out['id'])} particles, front {np_front:.6f} m against {front:.6f} m, "
              f"max |dx| {abs(out['position'] - reference['position']).max():.3e} m")
        assert abs(np_front - front) < 1e-3 * front
        assert len(logs[np]) == len(logs[1])
        for mine, theirs in zip(logs[np][1:], logs[1][1:]):  # after the header
            a, b = [float(v) for v in mine.split()], [float(v) for v in theirs.split()]
            assert a[:3] == b[:3]  # step, time, fluid particles
            for x, y in zip(a[3:5], b[3:5]):  # volume, kinetic energy
                assert abs(x - y) <= 1e-6 * max(abs(y), 1e-12), (mine, theirs)


def test_porous_dam_break_agrees_on_one_and_two_ranks(isphdem, tmp_path):
    # cases/dambreak_porous (Liu et al. 1999: a column onto a porous dam, fixed porous zones and
    # variable smoothing) at r0 = 1 cm for 0.6 s: decomposed at 2 ranks it follows the serial
    # run to the PPE tolerance. The water enters the dam from 0.1 s; at 0.55 s a pair beyond its
    # own support 2 h_ij joined interior clusters that the serial test keeps apart, which threw
    # the run off by 0.5 r0 at 0.6 s (FluidSolver::clusters_linked). The same run with another
    # cell-sort interval (round-off only) differs by 1e-6 r0 at 0.6 s and 0.1 r0 at 0.8 s: the
    # splash amplifies any difference, hence 0.6 s. The default PPE backend, isph-ssor, is block
    # SSOR over the ranks, so the two runs take different iterates to the same tolerance: each
    # step's pressures differ by up to the solver's error, and the splash amplifies that. Measured
    # at 0.6 s, max |dx| / r0 (max |dp| / rho g H): 2.1e-3 (1.0e-3) at ppe_tol 1e-8, 2.6e-4
    # (1.2e-4) at 1e-9, 6.8e-6 (1.2e-6) at 1e-10; the difference follows the tolerance, so at
    # 1e-10 it sits near round-off's and any decomposition error (a missed ghost, a cluster
    # joined differently, as above) stands out against 1e-3 r0 and 1 % of rho g H.
    case = ROOT / "cases" / "dambreak_porous" / "in.dambreak_porous"
    r0, rho_g_H = 1.0, 1.0 * 981 * 24.0  # cgs, the column's height
    logs, outputs = {}, {}
    for np in (1, 2):
        cwd = tmp_path / f"np{np}"
        cwd.mkdir()
        run_script(isphdem, case, cwd, np=np,
                   variables={"r0": r0, "dt": 4e-4, "t_end": 0.6, "ppe_tol": 1e-10, "out": "out"})
        logs[np] = thermo_lines(cwd / "log.run")
        outputs[np] = last_output(cwd / "out")
        if np > 1:
            assert f"parallel: fluid decomposed over {np} ranks" in (cwd / "log.run").read_text(errors="replace")
    a, b = outputs[1], outputs[2]
    assert b["step"] == a["step"] == 1500
    assert (a["id"] == b["id"]).all() and (a["kind"] == b["kind"]).all()
    fluid = a["kind"] == 0
    assert a["porosity"][fluid].min() < 0.5  # water inside the dam
    dx = abs(a["position"] - b["position"]).max()
    dp = abs(a["pressure"][fluid] - b["pressure"][fluid]).max()
    print(f"porous dam break, np 2 against np 1 at step 1500: max |dx| {dx / r0:.3e} r0, "
          f"max |dp| {dp / rho_g_H:.3e} rho g H")
    assert dx < 1e-3 * r0
    assert dp < 1e-2 * rho_g_H
    assert (a["free_surface"] == b["free_surface"]).all()
    assert len(logs[2]) == len(logs[1]) > 3
    for mine, theirs in zip(logs[2][1:], logs[1][1:]):  # after the header
        x, y = [float(v) for v in mine.split()], [float(v) for v in theirs.split()]
        assert x[:3] == y[:3]  # step, time, fluid particles
        assert abs(x[3] - y[3]) <= 1e-6 * y[3], (mine, theirs)  # volume
        assert abs(x[4] - y[4]) <= 1e-3 * max(y[4], 1e-9), (mine, theirs)  # max speed


def test_level_control_agrees_on_one_and_two_ranks(isphdem, tmp_path):
    # Level control decomposed (FluidSolver::control_levels): the 5 cm dam break at r0 = 2.5 mm
    # with the reservoir's back (x < 2 cm) held at a level rising from 5 to 5.5 cm, and the
    # band 4 - 6 cm held at 4.5 cm (it loses its top layers, then gets water as the column
    # drains); LIGGGHTS's sub-domains meet at x = 5 cm, in the band. Every choice (how many,
    # which, where, which id) is the serial one: the same fluid particle count at each thermo
    # row, the same ids at the end, the levels to round-off; positions and pressures to the PPE
    # tolerance (1e-8 relative residual, condition number ~(H / r0)^2 = 400: ~1e-5 rho g H a
    # step, 1 % leaves a wide margin; positions follow it to far below 1e-3 r0).
    r0, rho_g_H = 0.0025, 1000 * 9.81 * 0.05
    fix = (GOOD.replace("spacing 0.005", f"spacing {r0}") +
           " level 0 0.02 0.05 level_rate 0.5 0.055 level 0.04 0.06 0.045"
           " output_every 100 output_path out")
    logs, outputs = {}, {}
    for np in (1, 2):
        cwd = tmp_path / f"np{np}"
        cwd.mkdir()
        script = cwd / "in.level"
        script.write_text(BOX + f"fix water all isph/fluid {fix}\n"
                          "thermo_style custom step f_water[1] f_water[11] f_water[12]\n"
                          "thermo_modify format float %.15g\nthermo 20\nrun 400\n")
        run_script(isphdem, script, cwd, np=np)
        logs[np] = thermo_lines(cwd / "log.run")
        outputs[np] = last_output(cwd / "out")
        if np > 1:
            assert "parallel: fluid decomposed over 2 ranks" in (cwd / "log.run").read_text(errors="replace")
    a, b = outputs[1], outputs[2]
    assert b["step"] == a["step"] == 400
    assert (a["id"] == b["id"]).all() and (a["kind"] == b["kind"]).all()
    assert a["id"].max() >= 400  # level control added particles
    fluid = a["kind"] == 0
    dx = abs(a["position"] - b["position"]).max()
    dp = abs(a["pressure"][fluid] - b["pressure"][fluid]).max()
    counts = [float(line.split()[1]) for line in logs[1][1:]]
    print(f"level control, np 2 against np 1 at step 400: fluid particles {counts[0]:.0f} -> "
          f"{counts[-1]:.0f}, max |dx| {dx / r0:.3e} r0, max |dp| {dp / rho_g_H:.3e} rho g H")
    assert dx < 1e-3 * r0
    assert dp < 1e-2 * rho_g_H
    assert len(logs[2]) == len(logs[1]) > 3
    for mine, theirs in zip(logs[2][1:], logs[1][1:]):  # after the header
        x, y = [float(v) for v in mine.split()], [float(v) for v in theirs.split()]
        assert x[:2] == y[:2]  # step, fluid particles
        assert max(abs(x[2] - y[2]), abs(x[3] - y[3])) <= 1e-9, (mine, theirs)  # levels


def test_progress_globals_report_rate_and_time_left(isphdem, tmp_path):
    script = tmp_path / "in.test"
    script.write_text(BOX + f"fix water all isph/fluid {GOOD}\n"
                      "thermo_style custom step f_water[9] f_water[10]\nthermo 10\nrun 40\n")
    run_script(isphdem, script, tmp_path)
    rows = []
    for line in open(tmp_path / "log.run", errors="replace"):
        words = line.split()
        if len(words) == 3 and words[0].isdigit():
            rows.append([float(w) for w in words])
    assert [r[0] for r in rows] == [0, 10, 20, 30, 40]
    rates = [r[1] for r in rows[1:]]
    left = [r[2] for r in rows[1:]]
    assert all(rate > 0 for rate in rates)
    # Time left shrinks to zero at the last step and matches steps left / rate before it.
    assert left[-1] == 0.0
    for (step, rate, seconds) in rows[1:-1]:
        assert abs(seconds - (40 - step) / rate) <= 1e-6 * max(1.0, seconds)


def test_ppe_that_does_not_converge_warns_or_stops(isphdem, tmp_path):
    proc = run_fix(isphdem, tmp_path, GOOD + " ppe_maxiter 1")
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-2000:]
    assert "WARNING: fix isph/fluid: the PPE did not converge at fluid step 1: residual" in out
    proc = run_fix(isphdem, tmp_path, GOOD + " ppe_maxiter 1 ppe_check error")
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0
    assert "ERROR on proc 0: fix isph/fluid: the PPE did not converge at fluid step 1" in out


@pytest.mark.parametrize("checkpoint, note", [
    ("", "; no checkpoints (keyword 'checkpoint')"),
    ("checkpoint every 10 file ck", "; last checkpoint: ck (ck.30, DEM step 30, fluid time 0.03"),
])
def test_particle_leaving_the_domain_stops_the_run(isphdem, tmp_path, checkpoint, note):
    # Gravity upwards and no wall at the top: the water falls out through the top face.
    script = tmp_path / "in.test"
    fix = GOOD.replace("gravity 0 -9.81 0", "gravity 0 98.1 0")
    script.write_text(BOX.replace("timestep 1e-4", "timestep 1e-3") +
                      f"fix water all isph/fluid {fix} dt_check off {checkpoint}\nrun 400\n")
    proc = run_script(isphdem, script, tmp_path, check=False)
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0
    assert "left the fluid domain at (" in out, out[-2000:]
    assert note in out, out[-2000:]


def test_progress_line_every_n_fluid_steps(isphdem, tmp_path):
    proc = run_fix(isphdem, tmp_path, GOOD + " progress 1")
    lines = [l for l in proc.stdout.splitlines() if l.startswith("fix isph/fluid progress:")]
    assert len(lines) == 2, proc.stdout[-2000:]
    assert lines[-1].startswith("fix isph/fluid progress: DEM step 2 of 2, fluid step 2, "
                                "time 0.0002 of 0.0002, ")
    assert lines[-1].endswith(" fluid steps/s, 0 s left")
