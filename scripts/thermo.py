"""Read LIGGGHTS logs: thermo blocks into numpy arrays keyed by column name, fix isph/fluid's
timing line and LIGGGHTS' "Loop time" line (the benchmark scripts' figures)."""
import re

import numpy as np

TIMING = re.compile(r"fix isph/fluid timing: (\d+) fluid steps, ([\d.eE+-]+) s; (.*); "
                    r"ppe_iterations_mean ([\d.eE+-]+)")
STAGE = re.compile(r"(\w+) ([\d.eE+-]+) s \(([\d.]+)%\)")
LOOP = re.compile(r"Loop time of ([\d.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms")


def read_thermo(path, block=-1):
    """Columns of one thermo block (default: the last run) as {name: array}."""
    blocks, header, rows = [], None, []
    for line in open(path, errors="replace"):  # LIGGGHTS error tips may not be UTF-8
        words = line.split()
        if words[:1] == ["Step"]:
            header, rows = words, []
            continue
        if header is not None:
            if line.startswith("Loop time"):
                blocks.append((header, rows))
                header = None
                continue
            try:
                values = [float(w) for w in words]
            except ValueError:
                continue
            if len(values) == len(header):
                rows.append(values)
    if header is not None:
        blocks.append((header, rows))
    if not blocks:
        raise ValueError(f"{path}: no thermo output")
    names, data = blocks[block]
    table = np.array(data)
    return {name: table[:, k] for k, name in enumerate(names)}


def read_timing(text, run=-1):
    """fix isph/fluid's timing line of one run (default: the last) of a log's text, or None:
    {fluid_steps, fluid_s, ppe_iterations_mean, stages_s: {stage: seconds},
    stages_share: {stage: fraction of fluid_s}}. The stages are those the line prints (the
    scene's own: porosity, added_mass, coupling, halo only where it has them)."""
    lines = TIMING.findall(text)
    if not lines:
        return None
    steps, seconds, stages, iterations = lines[run]
    found = STAGE.findall(stages)
    return {"fluid_steps": int(steps), "fluid_s": float(seconds),
            "ppe_iterations_mean": float(iterations),
            "stages_s": {name: float(t) for name, t, _ in found},
            "stages_share": {name: float(share) / 100 for name, _, share in found}}


def read_loop(text, run=-1):
    """LIGGGHTS' "Loop time" line of one run (default: the last) of a log's text, or None:
    {wall_s, procs, steps, atoms}."""
    lines = LOOP.findall(text)
    if not lines:
        return None
    wall, procs, steps, atoms = lines[run]
    return {"wall_s": float(wall), "procs": int(procs), "steps": int(steps), "atoms": int(atoms)}
