"""scripts/robustness: one cheap run through the whole path (deck, measure, JSON, table)."""
import json
import subprocess
import sys

from conftest import ROOT

SCRIPT = ROOT / "scripts" / "robustness"


def test_one_run_writes_json_and_table(tmp_path):
    out = tmp_path / "r.json"
    proc = subprocess.run([sys.executable, str(SCRIPT), "--out", str(out), "--cases", "dambreak_porous",
                           "--factors", "0.9", "--jobs", "1", "--var", "ppe_solver", "isph-cg"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    data = json.loads(out.read_text())
    (run,) = data["runs"]
    assert run["case"] == "dambreak_porous" and run["factor"] == 0.9
    # the factor scales the deck's dt, the extra variable reaches the deck
    assert run["variables"]["dt"] == "0.00018" and run["variables"]["ppe_solver"] == "isph-cg"
    assert run["last_time"] is not None and run["last_time"] > 0
    if run["finished"]:
        assert run["figures"]["max_speed_cm_s"] > 0
    else:
        assert run["failure"] and not run["within_test_bound"]
    table = subprocess.run([sys.executable, str(SCRIPT), "--table", str(out)], capture_output=True,
                           text=True, check=True).stdout
    assert "| case (ppe_solver isph-cg) |" in table and "| dambreak_porous | 0.9 |" in table


def test_refuses_a_factor_that_is_not_positive(tmp_path):
    proc = subprocess.run([sys.executable, str(SCRIPT), "--out", str(tmp_path / "r.json"),
                           "--factors", "0"], capture_output=True, text=True)
    assert proc.returncode != 0 and "--factors must be > 0" in proc.stderr
