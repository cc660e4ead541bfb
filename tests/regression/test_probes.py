"""Flume instruments of fix isph/fluid (`piezometer`, `wave_gauge`, `outflow`, `probe_output`):
in a still tank the piezometers read the hydrostatic head and the gauges the still level; in a
dam break the gauges follow the particle surface and the flux through a plane adds up to the
water that crossed it. The CSV columns are the thermo globals f_ID[11...] in the same order."""
import csv
import sys

import numpy as np

from conftest import ISPHDEM, ROOT, run_script

sys.path.insert(0, str(ROOT / "scripts"))
from isph_output import list_steps, read_step  # noqa: E402

HEAD = """units si
dimension 2
atom_style atomic
atom_modify map array sort 0 0
boundary f f p
"""


def rows(path):
    return list(csv.DictReader(open(path)))


def test_still_tank_piezometers_read_the_hydrostatic_head(tmp_path):
    # 0.1 m wide, H = 0.2 m of water, r0 = 5 mm, 0.5 s at dt 1e-3 s.
    H, r0 = 0.2, 0.005
    script = tmp_path / "in.tank"
    script.write_text(HEAD + f"""region box block 0 0.1 0 0.25 -0.5 0.5
create_box 1 box
mass 1 1.0
region water block 0 0.1 0 {H} -0.5 0.5
timestep 1e-3
fix water all isph/fluid spacing {r0} rho 1000 nu 1e-6 gravity 0 -9.81 0 fill water &
    wall xlo xhi ylo piezometer 0.05 0.05 0 piezometer 0.05 0.1 0 wave_gauge 0.05 &
    wave_gauge 0.0125 outflow 0.05 probe 0.05 0.1 0 probe_output every 100 file sensors.csv
thermo_style custom step f_water[11] f_water[12] f_water[13] f_water[14] f_water[15] &
    f_water[16] f_water[17] f_water[18]
thermo_modify format float %.12g
thermo 500
run 500
""")
    run_script(ISPHDEM, script, tmp_path)
    table = rows(tmp_path / "sensors.csv")
    assert list(table[0]) == ["step", "time", "piezometer1_p", "piezometer1_head",
                              "piezometer2_p", "piezometer2_head", "wave_gauge1_elevation",
                              "wave_gauge2_elevation", "outflow1_flux", "probe1_p"]
    assert [int(r["step"]) for r in table] == [0, 100, 200, 300, 400, 500]
    last = table[-1]
    # The thermo globals f_water[11..18] are the CSV's columns in the same order.
    thermo = [line.split() for line in open(tmp_path / "log.run")]
    thermo = [r for r in thermo if len(r) == 9 and r[0] == "500"][-1]
    assert [float(v) for v in thermo[1:]] == [float(last[k]) for k in list(last)[2:]]
    # The head sits 0.6-0.8 % below the still level at r0 = 5 mm (+0.06 and -0.17 % at 2.5 mm):
    # p = 0 holds at the top row's centres, half a spacing below the water's top.
    g = 9.81
    for k, y in ((1, 0.05), (2, 0.1)):
        head = float(last[f"piezometer{k}_head"])
        p = float(last[f"piezometer{k}_p"])
        print(f"piezometer at y = {y}: head {head:.5f} m (still level {H}, "
              f"{100 * (head - H) / H:+.2f} %), p {p:.1f} Pa vs rho g d = {1000 * g * (H - y):.1f}")
        assert abs(head - H) <= 0.01 * H
        assert abs(head - (p / (1000 * g) + y)) < 1e-12  # Eq. (56) with head_datum 0
    assert float(last["probe1_p"]) == float(last["piezometer2_p"])
    for k in (1, 2):
        level = float(last[f"wave_gauge{k}_elevation"])
        print(f"wave gauge {k}: {level:.5f} m")
        assert abs(level - H) <= 0.1 * r0
    assert abs(float(last["outflow1_flux"])) < 1e-9  # still water, m^2/s


def test_dambreak_gauges_follow_the_particle_surface(tmp_path):
    # Water column a = 0.05 m, H = 0.1 m (H/a = 2) in a 0.2 m flume, r0 = 2.5 mm, 0.1 s.
    r0, gauges = 0.0025, (0.02, 0.06, 0.1)
    script = tmp_path / "in.dam"
    script.write_text(HEAD + f"""region box block 0 0.2 0 0.12 -0.5 0.5
create_box 1 box
mass 1 1.0
region water block 0 0.05 0 0.1 -0.5 0.5
timestep 5e-4
fix water all isph/fluid spacing {r0} rho 1000 nu 1e-6 gravity 0 -9.81 0 fill water &
    wall xlo xhi ylo {' '.join(f'wave_gauge {x}' for x in gauges)} outflow 0.05 &
    probe_output every 1 file dam.csv output_every 20 output_path out
run 200
""")
    run_script(ISPHDEM, script, tmp_path)
    table = {int(r["step"]): r for r in rows(tmp_path / "dam.csv")}
    worst, wet = 0.0, 0
    for step, _, path in list_steps(tmp_path / "out", "fluid"):
        d = read_step(path)
        x = d["position"][d["kind"] == 0]
        for k, xg in enumerate(gauges):
            # The particle surface: the top of the highest particle whose column holds x.
            column = np.abs(x[:, 0] - xg) <= 0.5 * r0 + 1e-12
            surface = x[column, 1].max() + 0.5 * r0 if column.any() else 0.0
            wet += bool(column.any())
            reading = float(table[step][f"wave_gauge{k + 1}_elevation"])
            worst = max(worst, abs(reading - surface))
    print(f"dam break: {wet} wet gauge readings, worst |gauge - particle surface| = "
          f"{worst:.5f} m = {worst / r0:.2f} r0")
    assert wet >= 15
    assert worst <= r0
    # Mass balance: the flux through x = 0.05 integrated over time is the water beyond it.
    t = np.array([float(r["time"]) for r in table.values()])
    q = np.array([float(r["outflow1_flux"]) for r in table.values()])
    crossed = np.sum(0.5 * (q[1:] + q[:-1]) * np.diff(t))
    final = read_step(list_steps(tmp_path / "out", "fluid")[-1][2])
    beyond = np.sum(final["position"][final["kind"] == 0][:, 0] > 0.05) * r0 * r0
    print(f"outflow through x = 0.05: integrated {crossed:.4e} m^2, water beyond {beyond:.4e} m^2 "
          f"({100 * (crossed - beyond) / beyond:+.1f} %)")
    assert abs(crossed - beyond) <= 0.03 * beyond


def test_sensor_file_is_the_same_on_two_ranks(tmp_path):
    # At 2 ranks the fluid is decomposed (the box is cut at y = 0.06) and every sensor is a sum
    # over the ranks: the probe's support, the gauge's line and the outflow plane straddle the
    # cut, so a missing reduction would show. Rank 0 writes the CSV.
    text = HEAD + """region box block 0 0.1 0 0.12 -0.5 0.5
create_box 1 box
mass 1 1.0
region water block 0 0.05 0 0.1 -0.5 0.5
timestep 5e-4
fix water all isph/fluid spacing 0.0025 rho 1000 nu 1e-6 gravity 0 -9.81 0 fill water &
    wall xlo xhi ylo piezometer 0.02 0.02 0 wave_gauge 0.03 outflow 0.05 probe 0.03 0.06 0 &
    probe_output every 10 file s.csv
run 60
"""
    tables = {}
    for ranks in (1, 2):
        cwd = tmp_path / f"np{ranks}"
        cwd.mkdir()
        (cwd / "in.s").write_text(text)
        run_script(ISPHDEM, cwd / "in.s", cwd, np=ranks)
        tables[ranks] = rows(cwd / "s.csv")
    assert "fluid decomposed over 2 ranks" in (tmp_path / "np2" / "log.run").read_text()
    one, two = tables[1], tables[2]
    assert len(one) == 7 and [r["step"] for r in one] == [r["step"] for r in two]
    for column in list(one[0])[2:]:
        a = np.array([float(r[column]) for r in one])
        b = np.array([float(r[column]) for r in two])
        # The runs differ only by the order of the sums and the CG iterates (relative residual
        # 1e-8): 1e-6 of each column's scale is far above that and far below any physical change.
        scale = np.abs(a).max()
        print(f"{column}: max |np2 - np1| = {np.abs(a - b).max():.3e} (scale {scale:.3e})")
        assert np.abs(a - b).max() <= 1e-6 * scale, column
