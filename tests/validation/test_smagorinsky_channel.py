"""Turbulence, Eq. (5): plane channel flow with the Smagorinsky eddy viscosity against its
closed-form steady profile, and the laminar channel (Poiseuille) at two resolutions, which
measures the no-slip wall's discretisation error the turbulent runs carry too."""
import math
import sys

import pytest

from conftest import ROOT, run_script

sys.path.insert(0, str(ROOT / "cases" / "smagorinsky_channel"))
import profile as channel  # noqa: E402

CASE = ROOT / "cases" / "smagorinsky_channel" / "in.smagorinsky_channel"
H, NU, GX = 1.0, 1.0, 800.0   # the deck's defaults (cgs)
DT = {20: 1e-4, 40: 5e-5}     # viscous limit 0.125 h^2 / (nu + nu_T) at each resolution
# The profile is averaged over the outputs from 0.8 s on, every 0.01 s: from 0.8 s the slowest
# start-up mode, exp(-pi^2 nu t / H^2), is below 4e-4 of the steady speed. The laminar channel
# runs to 2 s: its particle lattice goes disordered at ~0.45 s, and the mean error then wanders
# by +-0.5 % of the centre speed over ~0.1 s (at H/r0 = 20), so 0.2 s of it gave 2.05-2.54 % from
# run to run (README); 1.2 s averages that out. The turbulent runs are damped by nu_T: 1 s.
T_FROM, T_OUT = 0.8, 0.01
T_END = {0.0: 2.0, 1.0: 1.0}  # by Cs
SCATTER = 0.03  # rms particle noise about the profile: measured 0.3-1.3 % (README)
_runs = {}


@pytest.fixture(scope="module")
def channel_error(isphdem_module, tmp_path_factory):
    def get(res, cs):
        if (res, cs) not in _runs:
            cwd = tmp_path_factory.mktemp(f"channel_{res}_{cs}")
            run_script(isphdem_module, CASE, cwd,
                       variables={"res": res, "Cs": cs, "dt": DT[res], "t_end": T_END[cs], "out": "out",
                                  "output_every": round(T_OUT / DT[res])})
            err, scatter, time = channel.profile_error(cwd / "out", H, NU, GX, cs * H / res, res, T_FROM)
            log = (cwd / "log.run").read_text()
            _runs[(res, cs)] = (err, time, log)
            print(f"channel H/r0 = {res}, Cs {cs}: profile error {100 * err:.2f} % of the centre "
                  f"speed (layer means, {T_FROM}-{time:.2f} s), particle scatter {100 * scatter:.2f} %")
            # The particles scatter about the profile by the lattice's noise, not by more.
            assert scatter < SCATTER
        return _runs[(res, cs)]
    return get


def test_laminar_channel_converges(channel_error):
    e20, _, _ = channel_error(20, 0.0)
    e40, _, _ = channel_error(40, 0.0)
    order = math.log(e20 / e40) / math.log(2.0)
    print(f"laminar channel: observed order {order:.2f}")
    # 1 % at 40 particles across, and better than first order: the extrapolated no-slip
    # velocity (Adami et al. 2012) puts the no-slip plane on the wall face to O(r0^2).
    assert e40 < 0.01
    assert order > 1.5


@pytest.mark.parametrize("res, bound", [
    (20, 0.03),  # the laminar channel's error at this resolution (2.3 %): the walls', not the model's
    (40, 0.01),  # the same at 40 across (0.6 %)
])
def test_smagorinsky_profile(channel_error, res, bound):
    err, time, log = channel_error(res, 1.0)
    l = H / res  # mixing length Cs r0 with Cs = 1, as comparable to r0 as the test needs
    slowdown = channel.analytic_profile(0.5 * H, H, NU, GX, l) / channel.analytic_profile(0.5 * H, H, NU, GX, 0.0)
    print(f"H/r0 = {res}: exact centre speed {slowdown:.3f} of Poiseuille's")
    # The eddy viscosity must matter here, or the test could not tell the model from none.
    assert slowdown < 0.9
    assert err < bound
    assert "turbulence: Smagorinsky eddy viscosity in Eq. (5)" in log


def test_no_turbulence_line_without_the_model(channel_error):
    _, _, log = channel_error(20, 0.0)
    assert "turbulence:" not in log
