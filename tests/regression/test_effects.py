"""Only the effects a scene calls for (issue 9): the fluid counts how often the code of each
optional effect ran and prints it after each run; a scene that does not name an effect must show
zero for it, and one that names it must show it run. The resolved settings printed at the start
must list exactly the effects the scene names (porosity, drag, turbulence, wall coupling,
Terzaghi, level control)."""
import re
import sys

import pytest

from conftest import ROOT, run_script

sys.path.insert(0, str(ROOT / "scripts"))
from thermo import read_timing  # noqa: E402

EFFECTS = ("porosity", "resistance", "piezo_head", "grains", "porosity_rate", "moving_walls", "turbulence",
           "level_control")

# case, short variables, the effects the scene names
SCENES = [
    ("hydrostatic", {"t_end": 0.005}, set()),
    ("smagorinsky_channel", {"t_end": 0.0005}, {"turbulence"}),
    ("porous_channel", {"t_end": 0.006}, {"porosity", "resistance", "piezo_head"}),
    ("settling", {"t_end": 0.003}, {"porosity", "resistance", "piezo_head", "grains"}),
    ("fluidised_bed", {"t_end": 0.003, "inputs": ROOT / "liggghts_inputs", "porosity_rate": "implicit"},
     {"porosity", "resistance", "piezo_head", "grains", "porosity_rate"}),
    ("floating_box", {"t_end": 0.003, "inputs": ROOT / "liggghts_inputs"}, {"moving_walls"}),
    ("quicksand", {"t_end": 0.003}, {"porosity", "resistance", "piezo_head", "grains", "piping"}),
    ("hydrostatic", {"t_end": 0.005, "extra": "level 0 0.1 0.2"}, {"level_control"}),
]
# The effects the resolved settings name, each by the start of its line in the block (the
# "effects:" line itself names fixed porous zones, or says that there are no porous zones and no
# coupling), and the counter or scene effect that calls for it.
SETTINGS_LINES = {"turbulence": "turbulence: Smagorinsky", "grains": "grains: group",
                  "moving_walls": "moving walls: group", "piping": "piping: terzaghi/density",
                  "level_control": "level control:"}
FIXED_ZONES = {"porous_channel"}  # the scenes with fixed porous zones (fix isph/fluid porous)


def resolved_settings(log_text):
    """The indented lines of the last "fix isph/fluid resolved settings:" block."""
    lines = log_text.splitlines()
    start = max(k for k, ln in enumerate(lines) if ln.startswith("fix isph/fluid resolved settings:"))
    block = []
    for ln in lines[start + 1:]:
        if not ln.startswith("  "):
            break
        block.append(ln.strip())
    return block


def effects_run(log_text):
    line = [ln for ln in log_text.splitlines() if ln.startswith("fix isph/fluid effects run:")][-1]
    return {name: int(count) for name, count in re.findall(r"(\w+) (\d+)", line.split(":", 1)[1])}


@pytest.mark.parametrize("case, variables, named", SCENES,
                         ids=[s[0] + ("_level" if "extra" in s[1] else "") for s in SCENES])
def test_only_named_effects_run(isphdem, tmp_path, case, variables, named):
    run_script(isphdem, ROOT / "cases" / case / f"in.{case}", tmp_path, variables=dict(variables, out="out"))
    log = (tmp_path / "log.run").read_text(errors="replace")
    runs = effects_run(log)
    assert set(runs) == set(EFFECTS)
    # The resolved settings list the active effects and nothing else (issue 9).
    settings = resolved_settings(log)
    effects_line = next(ln for ln in settings if ln.startswith("effects:"))
    assert ("fixed porous zones" in effects_line) == (case in FIXED_ZONES), effects_line
    assert ("no coupling" in effects_line) == (not named & {"grains", "moving_walls", "piping"}
                                               and case not in FIXED_ZONES), effects_line
    for effect, start in SETTINGS_LINES.items():
        listed = any(ln.startswith(start) for ln in settings)
        assert listed == (effect in named), f"{case}: '{start}' listed {listed}, named {effect in named}"
    for effect in EFFECTS:
        if effect in named:
            assert runs[effect] > 0, f"{case}: {effect} named but never ran"
        else:
            assert runs[effect] == 0, f"{case}: {effect} ran {runs[effect]} times unasked"
    # The timing line (the benchmarks read it) has a stage for the porosity and one for the
    # added mass where the scene has them, and its stages add up to the fluid's time (halo is a
    # part of the stages; each figure printed to 6 digits).
    timing = read_timing(log)
    stages = {name: t for name, t in timing["stages_s"].items() if name != "halo"}
    assert ("porosity" in stages) == ("porosity" in named)
    assert ("added_mass" in stages) == ("moving_walls" in named)
    assert sum(stages.values()) == pytest.approx(timing["fluid_s"], rel=1e-5)
