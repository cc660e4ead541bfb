"""The Table 1 contact law of liggghts_inputs/material_rubble.in, checked on single contacts.

gamman = eta/m_eff with eta from Eq. (42) must give back the restitution coefficient e = 0.1 of
Table 1, for rubble on rubble (m_eff = m_s/2) and rubble on the bed wall (m_eff = m_s): exactly
in the limit dt -> 0; velocity Verlet with the stiff dashpot loses some rebound at coarse steps
(documented in material_rubble.in), which the default-dt tolerance states.
"""
import json

import pytest

from conftest import ISPHDEM, ROOT, run_script

SCRIPT = ROOT / "liggghts_inputs" / "collide_pair.in"
INPUTS = ROOT / "liggghts_inputs"


@pytest.mark.parametrize("dt, tol", [(5.0e-7, 0.002),    # t_n/155: within 2% of e
                                     (2.0e-6, 0.015)])   # default t_n/39: measured 0.087/0.090
def test_restitution_recovered(tmp_path, dt, tol):
    steps = int(round(0.006 / dt))  # approach over a 0.05 cm gap at 20 cm/s, then the contact
    run_script(ISPHDEM, SCRIPT, tmp_path, variables=dict(inputs=INPUTS, dt_dem=dt, steps=steps))
    out = json.loads((tmp_path / "collide_pair.json").read_text())
    print(f"dt = {dt:g} s: e_pair = {out['e_pair']:.4f}, e_wall = {out['e_wall']:.4f}")
    assert out["e_table1"] == 0.1
    assert out["e_pair"] == pytest.approx(0.1, abs=tol)
    assert out["e_wall"] == pytest.approx(0.1, abs=tol)
    # Hooke contact half period, PI sqrt(m_eff/k) with m_s = PI/6 d^3 rho_s, k = 1e8 dyn/cm
    m_s = 3.141592653589793 / 6 * 0.5**3 * 1.86
    assert out["t_n_pair_s"] == pytest.approx(3.141592653589793 * (m_s / 2 / 1e8) ** 0.5)


def test_time_step_too_large_is_refused(tmp_path):
    proc = run_script(ISPHDEM, SCRIPT, tmp_path, check=False,
                      variables=dict(inputs=INPUTS, dt_dem=1e-5))
    assert proc.returncode != 0
    assert "material_rubble: ERROR: dt_dem = " in proc.stdout
    assert "does not resolve the tangential contact period" in proc.stdout
