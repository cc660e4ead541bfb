"""cases/lobovsky/ensemble.py: two cheap draws through the whole path (runs, median curve, JSON,
plot, and the re-read of the draws' folder)."""
import json
import subprocess
import sys

from conftest import ROOT

SCRIPT = ROOT / "cases" / "lobovsky" / "ensemble.py"


def test_two_draws_write_json_and_plot(tmp_path):
    draws = tmp_path / "draws"
    first = subprocess.run([sys.executable, str(SCRIPT), "--res", "30", "--draws", "2", "--spread", "0.05",
                            "--dir", str(draws), "--json", str(tmp_path / "e.json"),
                            "--plot", str(tmp_path / "e.png")], capture_output=True, text=True, timeout=600)
    assert first.returncode == 0, first.stderr[-2000:]
    result = json.loads((tmp_path / "e.json").read_text())
    assert result["draws"] == 2 and len(result["single_draw_first_peaks_p_star"]) == 2
    assert sorted(p.name for p in draws.iterdir()) == ["dt_x0.9500", "dt_x1.0500"]
    assert 2.0 <= result["median_first_peak_t_star"] <= 3.2  # inside sensor.WINDOW
    assert (tmp_path / "e.png").stat().st_size > 10_000
    again = subprocess.run([sys.executable, str(SCRIPT), "--dir", str(draws), "--no-run"],
                           capture_output=True, text=True, check=True).stdout
    assert json.loads(again) == result
    empty = subprocess.run([sys.executable, str(SCRIPT), "--dir", str(tmp_path / "none"), "--no-run"],
                           capture_output=True, text=True)
    assert empty.returncode != 0 and "no draws" in empty.stderr
