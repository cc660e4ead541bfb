"""cases/breakwater/front_limit.py: Terzaghi's i_c of Eq. (59), the front's advance over a
contiguous stretch only, and the command on the breakwater's geometry (the intact mound lets
the front reach the caisson's harbour quarter only; a conducting pipe runs it to the sea heel)."""
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT

sys.path.insert(0, str(ROOT / "cases" / "breakwater"))
import front_limit  # noqa: E402


def test_critical_gradient_is_eq_59():
    # i_c = (G_s - 1) / (1 + e), e = eps / (1 - eps): G_s 2.63 and eps 0.493 give
    # 1.63 / (1 + 0.972387) = 0.82641 (the paper's mound)
    assert front_limit.critical_gradient(2.63, 0.493) == pytest.approx(1.63 / (1.0 + 0.493 / 0.507), rel=1e-12)
    assert front_limit.critical_gradient(2.63, 0.493) == pytest.approx(0.82641, abs=1e-5)


def test_front_advances_only_over_a_contiguous_stretch():
    xs = np.arange(1.0, 10.0)  # 1 .. 9
    gradient = np.array([2.0, 2.0, 0.1, 2.0, 2.0, 2.0, 0.1, 2.0, 2.0])
    # From the front at 10: 9 and 8 pass, 7 does not; the stretch at 4-6 and 1-2 is not reached.
    assert front_limit.advance(xs, gradient, 10.0, 1.0) == 8.0
    assert front_limit.advance(xs, gradient, 7.0, 1.0) == 4.0
    assert front_limit.advance(xs, np.full(9, 0.5), 10.0, 1.0) == 10.0  # nothing passes: no move


def test_command_on_the_breakwater(tmp_path):
    out = subprocess.run([sys.executable, str(ROOT / "cases" / "breakwater" / "front_limit.py"),
                          "--png", str(tmp_path / "f.png")], capture_output=True, text=True,
                         timeout=300, check=True).stdout
    print(out)
    intact = next(line for line in out.splitlines() if line.startswith("intact mound"))
    reach = float(intact.split("from x = ")[1].split()[0])
    # The intact mound's field passes i_c only near the harbour face (61.75 cm), harbour side of
    # the centre line (52.5 cm); the conducting pipe ends seaward of the centre line.
    assert 52.5 < reach < 61.75
    final = float(out.split("the front stops at x = ")[1].split()[0])
    assert final < 52.5
    assert (tmp_path / "f.png").stat().st_size > 0


def test_connected_front_stops_at_a_gap_and_skips_low_and_detached_spheres():
    # The runs' front (stages.connected_front): from the first piping at x = 62 seaward over the
    # piped spheres above z = 8, each within 1 cm of the last; 58.9 -> 55.0 is a gap, the group
    # at 53-55 and the sea slope's sphere at 33 are detached, the one at 58.1 lies below z = 8.
    sys.path.insert(0, str(ROOT / "cases" / "breakwater"))
    import stages
    x = np.array([64.0, 61.5, 60.6, 59.7, 58.9, 58.1, 55.0, 54.2, 53.4, 33.0])
    z = np.array([9.5, 9.4, 9.2, 9.0, 8.8, 7.0, 9.3, 9.1, 9.0, 6.0])
    assert stages.connected_front(x, z, 62.0, 8.0, 1.0) == 58.9
    assert stages.connected_front(x, z, 62.0, 6.5, 1.0) == 58.1  # the low one counts, then a gap
    assert stages.connected_front(x, z, 62.0, 8.0, 4.0) == 53.4  # a wider gap joins the group
    assert stages.connected_front(x[:1], z[:1], 62.0, 8.0, 1.0) == 62.0  # nothing seaward
