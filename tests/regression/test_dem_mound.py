"""A dry packed mound at rest stays at rest, and its porosity is physically plausible.

liggghts_inputs/pack_mound.in packs a small trapezoidal mound of Table 1 rubble at random under
gravity, trims it, lets it settle, and then runs a rest check: from rest, with nothing but gravity
and the contacts acting (no damping, no quenching), for 0.04 s (20000 steps, ~500 contact times).
It writes mound.json with the largest grain speed at the end of that check, the largest
displacement over it, and the porosity of an interior control box.
"""
import json

import pytest

from conftest import ISPHDEM, ROOT, run_script

SCRIPT = ROOT / "liggghts_inputs" / "pack_mound.in"
INPUTS = ROOT / "liggghts_inputs"
# ~1270 grains inserted, ~420 kept; gentle 1:2 slopes so that the trimmed slopes barely move.
SMALL_MOUND = dict(inputs=INPUTS, mound_height=2, crest_width=3, slope_sea=2, slope_harbour=2,
                   flume_length=16, mound_x0=2, poro_margin=0.5)


def _check_mound(out, height):
    print(f"packed mound: {out['n_grains']} grains, porosity {out['porosity']:.4f} "
          f"({out['control_box']['n_centres']} grain centres in the control box), "
          f"rest check: v_max = {out['vmax_rest_cm_s']:.3g} cm/s, "
          f"max displacement {out['max_displacement_rest_cm']:.3g} cm over {out['rest_time_s']} s")
    # at rest: the second settling stage converged, and from rest nothing starts to move again
    assert out["trim_settled"] == 1
    assert out["vmax_rest_cm_s"] < 1e-3
    # 1e-4 cm = 2e-4 d: elastic adjustment only, no grain rearrangement
    assert out["max_displacement_rest_cm"] < 1e-4
    # only grains whose sphere lies inside the trapezoid were kept
    assert out["mound_top_cm"] <= height + 1e-6
    # Porosity of frictional monodisperse spheres: random close packing gives 0.36, random loose
    # packing of spheres with friction ~0.75 plus rolling resistance ~0.42-0.47 (Onoda & Liniger
    # 1990: 0.445 at the loose limit; rolling friction loosens further); the paper measured 0.493
    # on real (angular, graded) rubble and reports DEM values of 0.3-0.6 on single particles.
    # Outside 0.30..0.50 the packing (or the control-box measurement) is wrong: e.g. grains
    # overlapping heavily (too low) or the box reaching the loose surface layer (too high).
    assert 0.30 < out["porosity"] < 0.50
    assert out["control_box"]["n_centres"] > 40  # enough grains for a meaningful number


def test_packed_mound_stays_at_rest(tmp_path):
    assert ISPHDEM.exists(), "build/isphdem missing: run scripts/setup"
    run_script(ISPHDEM, SCRIPT, tmp_path, np=1, variables=SMALL_MOUND, timeout=900)
    out = json.loads((tmp_path / "mound.json").read_text())
    _check_mound(out, 2.0)
    assert out["rolling_model"] == "epsd2"
    for name in ("mound.dump", "mound.data", "mound.restart"):
        assert (tmp_path / name).stat().st_size > 0


@pytest.mark.full
def test_dem_mound_case_and_plot(tmp_path):
    """The case as shipped (3 cm mound, 1:1.5 slopes) on 2 ranks, then its plot script."""
    import subprocess
    import sys
    case = ROOT / "cases" / "dem_mound"
    run_script(ISPHDEM, case / "in.dem_mound", tmp_path, np=2, variables=dict(inputs=INPUTS),
               timeout=1800)
    out = json.loads((tmp_path / "dem_mound.json").read_text())
    _check_mound(out, 3.0)
    subprocess.run([sys.executable, str(case / "plot.py")], cwd=tmp_path, check=True)
    assert (tmp_path / "dem_mound.png").stat().st_size > 10000


@pytest.mark.full
def test_cdt_rolling_friction_does_not_come_to_rest(tmp_path):
    """Why rolling_model defaults to epsd2: with LIGGGHTS's cdt (the literal Eq. 47) the same
    mound keeps creeping. If this starts failing, cdt has become usable: revisit the default."""
    run_script(ISPHDEM, SCRIPT, tmp_path, np=1, timeout=1800,
               variables=dict(SMALL_MOUND, rolling_model="cdt", settle_max=40))
    out = json.loads((tmp_path / "mound.json").read_text())
    print(f"cdt: trim stage v_max {out['trim_vmax_cm_s']:.3g} cm/s, rest check v_max "
          f"{out['vmax_rest_cm_s']:.3g} cm/s, displacement {out['max_displacement_rest_cm']:.3g} cm")
    assert out["vmax_rest_cm_s"] > 1e-3 or out["max_displacement_rest_cm"] > 1e-4
