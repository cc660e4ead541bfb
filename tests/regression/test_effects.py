"""Only the effects a scene calls for (issue 9): the fluid counts how often the code of each
optional effect ran and prints it after each run; a scene that does not name an effect must show
zero for it, and one that names it must show it run."""
import re

import pytest

from conftest import ROOT, run_script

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
]


def effects_run(log_text):
    line = [ln for ln in log_text.splitlines() if ln.startswith("fix isph/fluid effects run:")][-1]
    return {name: int(count) for name, count in re.findall(r"(\w+) (\d+)", line.split(":", 1)[1])}


@pytest.mark.parametrize("case, variables, named", SCENES, ids=[s[0] for s in SCENES])
def test_only_named_effects_run(isphdem, tmp_path, case, variables, named):
    run_script(isphdem, ROOT / "cases" / case / f"in.{case}", tmp_path, variables=dict(variables, out="out"))
    runs = effects_run((tmp_path / "log.run").read_text(errors="replace"))
    assert set(runs) == set(EFFECTS)
    for effect in EFFECTS:
        if effect in named:
            assert runs[effect] > 0, f"{case}: {effect} named but never ran"
        else:
            assert runs[effect] == 0, f"{case}: {effect} ran {runs[effect]} times unasked"
