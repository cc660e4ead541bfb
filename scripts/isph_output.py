#!/usr/bin/env python3
"""Reader for the fluid output of isph::OutputWriter (isph/include/isph/output.h).

An output directory holds <basename>_<step, 8 digits>.h5 per output step and <basename>.xdmf,
which ParaView opens. Each .h5 file has, rows = particles:

    /id int64 (N), /kind uint8 (N: 0 fluid, 1 wall, 2 moving_wall), /position float64 (N, 3),
    /velocity float64 (N, 3), /pressure, /porosity, /apparent_density float64 (N),
    /free_surface uint8 (N), /vertex int64 (N: 0..N-1, the XDMF Polyvertex connectivity),
    extra fields float64 (N) or (N, 3); root attributes time, step.

A checkpoint (fix isph/fluid `checkpoint every N file PATH`, isph/include/isph/checkpoint.h) is
the folder or link PATH holding fluid.h5: /particles/<field> for every particle field, the
porous and moving-wall fields, and the attributes time, counters (steps, next_id, ...).

Library use:
    read_step(path)            -> dict: dataset name -> numpy array, 'time' (float), 'step' (int)
    read_checkpoint(path)      -> dict: particle fields, 'time', 'step' (fluid), 'dem_step' 
    list_steps(dir, basename)  -> sorted [(step, time, path)] from the .h5 files (or the .xdmf)
    read_xdmf(path)            -> [(step, time, path)] as the .xdmf lists them

Command line:
    python3 scripts/isph_output.py DIR [--basename NAME]   steps, times and particle counts
    python3 scripts/isph_output.py FILE.h5                 datasets of one step
"""
import argparse
import pathlib
import re
import sys
import xml.etree.ElementTree as ET

import h5py
import numpy as np

KINDS = {0: "fluid", 1: "wall", 2: "moving_wall"}
FIXED_DATASETS = ("id", "kind", "position", "velocity", "pressure", "porosity",
                  "apparent_density", "free_surface", "vertex")


def read_step(path):
    """All datasets of one output file as numpy arrays, plus 'time' and 'step'."""
    with h5py.File(path, "r") as f:
        out = {name: item[()] for name, item in f.items() if isinstance(item, h5py.Dataset)}
        out["time"] = float(f.attrs["time"])
        out["step"] = int(f.attrs["step"])
    return out


CHECKPOINT_COUNTERS = ("steps", "next_id", "wall_reflections", "particles_added",
                       "particles_removed", "ppe_iterations", "ppe_converged", "dem_step",
                       "removed_by_walls", "set_apart")


def read_checkpoint(path):
    """The fluid state of a checkpoint (its folder or link, or its fluid.h5): every particle
    field as a numpy array (rows in the solver's order), 'time', and the counters by name
    ('steps' is the fluid step, 'dem_step' the LIGGGHTS step of the checkpoint)."""
    path = pathlib.Path(path)
    if path.is_dir():
        path = path / "fluid.h5"
    with h5py.File(path, "r") as f:
        out = {name: item[()] for name, item in f["particles"].items()}
        out["time"] = float(f.attrs["time"][0])
        counters = f.attrs["counters"]
        out.update({name: int(v) for name, v in zip(CHECKPOINT_COUNTERS, counters)})
    return out


def _step_files(directory, basename):
    pattern = re.compile(r"^" + re.escape(basename) + r"_(\d{8,})\.h5$")
    for path in pathlib.Path(directory).iterdir():
        match = pattern.match(path.name)
        if match and path.is_file():
            yield int(match.group(1)), path


def read_xdmf(path):
    """[(step, time, h5 path)] in the order the .xdmf lists its temporal grids."""
    path = pathlib.Path(path)
    root = ET.parse(path).getroot()
    steps = []
    series = root.find("Domain/Grid")
    for grid in series.findall("Grid"):
        name = grid.get("Name", "")
        match = re.fullmatch(r"step_(\d+)", name)
        if not match:
            raise ValueError(f"{path}: grid '{name}' is not named step_<n>")
        time = float(grid.find("Time").get("Value"))
        item = grid.find("Geometry/DataItem")
        if item is not None:
            h5_name = item.text.strip().rsplit(":", 1)[0]
        else:  # an empty step has no data items
            h5_name = f"{series.get('Name')}_{match.group(1)}.h5"
        steps.append((int(match.group(1)), time, path.parent / h5_name))
    return steps


def list_steps(directory, basename="fluid", source="h5"):
    """Sorted [(step, time, path)] of one output series.

    source='h5' reads the step and time attributes of every <basename>_<step>.h5 file;
    source='xdmf' reads <basename>.xdmf instead (what ParaView will show).
    """
    directory = pathlib.Path(directory)
    if source == "xdmf":
        return sorted(read_xdmf(directory / f"{basename}.xdmf"))
    if source != "h5":
        raise ValueError(f"source must be 'h5' or 'xdmf', not '{source}'")
    steps = []
    for number, path in _step_files(directory, basename):
        with h5py.File(path, "r") as f:
            step = int(f.attrs["step"])
            time = float(f.attrs["time"])
        if step != number:
            raise ValueError(f"{path}: step attribute {step} does not match the file name")
        steps.append((step, time, path))
    return sorted(steps)


def _guess_basename(directory):
    names = sorted(p.stem for p in pathlib.Path(directory).glob("*.xdmf"))
    if "fluid" in names or not names:
        return "fluid"
    if len(names) == 1:
        return names[0]
    raise SystemExit(f"{directory}: several series ({', '.join(names)}): pass --basename")


def _describe_file(path):
    data = read_step(path)
    print(f"{path}: step {data['step']}, time {data['time']:.10g}")
    for name, value in data.items():
        if isinstance(value, np.ndarray):
            print(f"  {name:20s} {str(value.dtype):8s} {value.shape}")


def main(argv=None):
    parser = argparse.ArgumentParser(description="List the steps of an isph fluid output.")
    parser.add_argument("path", help="output directory, or one .h5 step file")
    parser.add_argument("--basename", help="series name (default: fluid, or the only .xdmf)")
    args = parser.parse_args(argv)

    path = pathlib.Path(args.path)
    if path.is_file():
        _describe_file(path)
        return 0
    if not path.is_dir():
        print(f"{path}: no such directory", file=sys.stderr)
        return 1
    basename = args.basename or _guess_basename(path)
    steps = list_steps(path, basename)
    if not steps:
        print(f"{path}: no {basename}_<step>.h5 files", file=sys.stderr)
        return 1
    print(f"{path / basename}: {len(steps)} step{'' if len(steps) == 1 else 's'}")
    header = f"{'step':>10} {'time':>14} {'particles':>10}"
    header += "".join(f" {k:>11}" for k in KINDS.values()) + "  file"
    print(header)
    for step, time, file in steps:
        with h5py.File(file, "r") as f:
            kind = f["kind"][()]
        counts = np.bincount(kind, minlength=len(KINDS)) if kind.size else np.zeros(len(KINDS))
        line = f"{step:>10} {time:>14.8g} {kind.size:>10}"
        line += "".join(f" {int(c):>11}" for c in counts[:len(KINDS)]) + f"  {file.name}"
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
