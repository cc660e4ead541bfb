"""scripts/accuracy_cost: its Pareto front, recommendations and convergence order on hand-made
runs whose answers are known, a --quick sweep of the cheapest case (the JSON it writes), and the
README section in step with the committed docs/accuracy_cost.json."""
import importlib.machinery
import importlib.util
import json
import math
import os
import subprocess
import sys

import pytest

from conftest import ROOT, MPI_ENV

SCRIPT = ROOT / "scripts" / "accuracy_cost"
_loader = importlib.machinery.SourceFileLoader("accuracy_cost", str(SCRIPT))
_spec = importlib.util.spec_from_loader("accuracy_cost", _loader)
acc = importlib.util.module_from_spec(_spec)
_loader.exec_module(acc)


def run(id_, wall, error):
    return {"id": id_, "case": "c", "wall_s": wall, "error": error}


# wall s / error: 0 and 1 are beaten by 2 (faster and better), 4 by 3 (as fast, better);
# 5 ties 3 exactly and is kept; 6 failed (no error) and is never on the front.
RUNS = [run(0, 10.0, 0.08), run(1, 12.0, 0.05), run(2, 9.0, 0.04), run(3, 20.0, 0.015),
        run(4, 20.0, 0.03), run(5, 20.0, 0.015), run(6, 1.0, None), run(7, 100.0, 0.001),
        run(8, 3.0, 0.30)]


def test_pareto_front_on_known_runs():
    assert [r["id"] for r in acc.pareto(RUNS)] == [8, 2, 3, 5, 7]


def test_cheapest_run_per_bound():
    assert acc.cheapest(RUNS, 0.05)["id"] == 2      # 9 s at 4 %, not 12 s at 5 %
    assert acc.cheapest(RUNS, 0.02)["id"] in (3, 5)  # 20 s at 1.5 %
    assert acc.cheapest(RUNS, 0.0005) is None       # none reached
    assert acc.cheapest([run(0, 1.0, None)], 0.05) is None


def test_convergence_order_of_power_laws():
    r0 = [1.0, 0.5, 0.25]
    assert acc.convergence_order(r0, [3 * a ** 2 for a in r0]) == pytest.approx(2.0)
    assert acc.convergence_order(r0, [0.1 * a for a in r0]) == pytest.approx(1.0)
    # least squares through noisy points: errors 4 e, e, e / 4 * 1.1
    assert acc.convergence_order(r0, [0.4, 0.1, 0.0275]) == pytest.approx(1.931, abs=1e-3)
    assert acc.convergence_order([1.0, 1.0], [0.1, 0.2]) is None  # one spacing only
    assert acc.convergence_order(r0, [0.1, None, 0.0]) is None    # one usable point


def test_analysis_names_the_recommendations():
    results = {"runs": [dict(r, sweeps=["r0"], r0=1.0 / (k + 1)) for k, r in enumerate(RUNS)]}
    a = acc.analyse(results)["c"]
    assert a["cheapest"] == {"0.05": 2, "0.02": 3}
    assert a["pareto"] == [8, 2, 3, 5, 7]


def test_quick_sweep_writes_json_table_and_plot(tmp_path):
    out, png, readme = tmp_path / "acc.json", tmp_path / "acc.png", tmp_path / "README.md"
    env = dict(os.environ, **MPI_ENV)
    subprocess.run([sys.executable, str(SCRIPT), "--quick", "--cases", "darcy_channel",
                    "--repeats", "2", "--out", str(out), "--plot", str(png)],
                   check=True, cwd=tmp_path, env=env, timeout=120)
    data = json.loads(out.read_text())
    runs = data["runs"]
    assert len(runs) == 3 and {r["case"] for r in runs} == {"darcy_channel"}
    for r in runs:
        assert math.isfinite(r["error"]) and 0 <= r["error"] < 0.1, r
        assert r["wall_s"] > 0 and r["particles"] > 0 and r["steps"] > 0
        assert set(r["settings"]) >= {"r0", "dt", "ppe_tol", "U"}
        # short runs: the median of the two repeats
        assert len(r["wall_s_all"]) == 2
    assert {r["r0"] for r in runs} == {2.0, 1.0}
    analysis = data["analysis"]["darcy_channel"]
    assert analysis["convergence"]["r0"]["order"] is not None
    assert set(analysis["pareto"]) <= {r["id"] for r in runs}
    assert png.stat().st_size > 10000
    # --table writes the section into a README (inserted before "## Long runs")
    readme.write_text("# x\n\n## Speed\n\ntext\n\n## Long runs\n\nmore\n")
    subprocess.run([sys.executable, str(SCRIPT), "--table", str(out), "--readme", str(readme)],
                   check=True, capture_output=True)
    text = readme.read_text()
    assert text.index("## Speed") < text.index(acc.SECTION) < text.index("## Long runs")
    assert "| darcy_channel | r0 |" in text and "more" in text
    # rewriting replaces the generated part and keeps the notes after its END line
    readme.write_text(text.replace(acc.END + "\n", acc.END + "\nhand-written notes\n"))
    subprocess.run([sys.executable, str(SCRIPT), "--table", str(out), "--readme", str(readme)],
                   check=True, capture_output=True)
    again = readme.read_text()
    assert again.count(acc.SECTION) == 1 and again.count("| darcy_channel | r0 |") == 1
    assert again == text.replace(acc.END + "\n", acc.END + "\nhand-written notes\n")


def test_readme_section_is_generated_from_committed_json():
    results = json.loads((ROOT / "docs" / "accuracy_cost.json").read_text())
    assert not results["quick"]
    assert acc.section(acc.finish(results)) in (ROOT / "README.md").read_text()


def test_sweep_plan_shares_the_default_run_and_refuses_undeclared_variables():
    case = acc.CASES["settling"]
    plan = acc.planned(case, quick=False, only=["dt", "every"])
    defaults = [sweeps for variables, sweeps in plan if variables == case.defaults]
    assert defaults == [["dt", "every"]] and len(plan) == 1 + 2 + 4
    bad = acc.dataclasses.replace(case, defaults=dict(case.defaults, no_such_knob=1))
    with pytest.raises(SystemExit, match="no_such_knob"):
        acc.planned(bad, quick=False)


def test_update_keeps_measured_runs_and_drops_stale_ones():
    def r(case, x, sweeps):
        return {"case": case, "settings": {"x": x}, "sweeps": sweeps}
    runs = [r("c", 1, ["r0"]), r("c", 2, ["r0"]), r("d", 2, ["r0"]), r("c", 3, ["gamma"]),
            r("c", 5, ["r0", "gamma"])]
    plan = [({"x": 1}, ["r0"]), ({"x": 4}, ["r0"])]
    kept, todo = acc.reconcile(runs, "c", plan)
    # x = 2 left the r0 sweep and is in no other: dropped; x = 5 stays in gamma only
    assert [(k["case"], k["settings"]["x"], k["sweeps"]) for k in kept] == [
        ("c", 1, ["r0"]), ("d", 2, ["r0"]), ("c", 3, ["gamma"]), ("c", 5, ["gamma"])]
    assert todo == [({"x": 4}, ["r0"])]
    kept, todo = acc.reconcile(runs, "c", plan, rerun=True)
    assert [v["x"] for v, _ in todo] == [1, 4] and len(kept) == 4
    assert runs[0]["sweeps"] == ["r0"]  # the input is not changed
