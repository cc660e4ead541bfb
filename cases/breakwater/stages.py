"""Stages 2 and 3 of the breakwater (movable mound and caisson; with piping): the numbers a run
gives, read from its log (thermo) and its sphere dumps. Used by plot.py and the tests.

    summary = stages.summarise(log_path, out_dir, geometry)

Thermo columns of in.breakwater (stages 2-3): time, v_slide (caisson x displacement, cm),
v_settle (caisson centre's drop, cm), v_rotation (degrees, clockwise with the sea on the left
positive: the harbour face goes down), v_seepage_angle (the water velocity the spheres at the
harbour-side crest see, degrees above the horizontal), f_water[11] / f_water[12] (wave gauges
in the sea and harbour basins), f_water[13] / f_water[14] (the sea and harbour levels the
level zones measure), and in stage 3 f_pipe[7] (spheres that have piped),
f_pipe[3], f_pipe[4], f_pipe[6] (time, x, z of the first piping). LIGGGHTS' thermo header names
them without the f_ and v_ prefixes, cut to 8 characters ("water[11", "seepage_", "pipe[7]"):
those are the keys of the thermo columns here."""
import pathlib
import sys

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1] / "scripts"))
import isph_output  # noqa: E402
import thermo  # noqa: E402


def basin_head(path, geometry):
    """(sea head, harbour head) in one fluid output: the median piezo head of the interior water
    far from the mound (x < x0 / 2, x > (x3 + L) / 2): the water levels the mound sees."""
    d = isph_output.read_step(path)
    water = (d["kind"] == 0) & (d["free_surface"] == 0)
    x = d["position"][:, 0]
    x_sea, x_harbour = 0.5 * geometry["x0"], 0.5 * (geometry["x3"] + 100.0)
    return (float(np.median(d["piezo_head"][water & (x < x_sea)])),
            float(np.median(d["piezo_head"][water & (x > x_harbour)])))


def basin_heads(out_dir, geometry):
    """(time, sea head, harbour head) at each fluid output (basin_head)."""
    return np.array([[time, *basin_head(path, geometry)]
                     for _, time, path in isph_output.list_steps(out_dir)])


def read_dump(path):
    """One LIGGGHTS custom dump: ({column: array}, timestep)."""
    lines = path.read_text().split("\n")
    step = int(lines[1])
    start = next(k for k, line in enumerate(lines) if line.startswith("ITEM: ATOMS"))
    names = lines[start].split()[2:]
    rows = np.array([[float(v) for v in line.split()] for line in lines[start + 1:] if line.strip()])
    return {name: rows[:, k] for k, name in enumerate(names)}, step


def dump_columns(path):
    """The column names of a dump, from its header alone."""
    with open(path) as f:
        for line in f:
            if line.startswith("ITEM: ATOMS"):
                return line.split()[2:]
    return []


def dumps(out_dir):
    """The sphere dumps of a run, in time order."""
    return sorted(pathlib.Path(out_dir).glob("spheres.*.dump"), key=lambda p: int(p.name.split(".")[1]))


def piping_front(out_dir, dt_dem, levels=(0.05, 0.5), band=None):
    """The piping front over time from the sphere dumps that carry the has-piped flag
    (f_pipe[11]): for each dump (time, spheres piped, x of the seaward-most piped sphere, and
    the x where the piped spheres' x-quantiles `levels` lie; nan before any sphere has piped),
    and with band = (start_x, top_z, gap) last the connected_front of that band."""
    rows = []
    for path in dumps(out_dir):
        if "f_pipe[11]" not in dump_columns(path):
            continue
        spheres, step = read_dump(path)
        piped = spheres["f_pipe[11]"] > 0.5
        x = spheres["x"][piped]
        quantiles = [float(np.quantile(x, q)) if x.size else np.nan for q in levels]
        row = [step * dt_dem, int(piped.sum()), float(x.min()) if x.size else np.nan] + quantiles
        if band is not None:
            row.append(connected_front(x, spheres["z"][piped], *band))
        rows.append(row)
    return np.array(rows)


def connected_front(x, z, start_x, top_z, gap):
    """The seaward end of the piped band that starts at the first piping: from start_x seaward
    (to smaller x) over the piped spheres above top_z, each within `gap` of the last one reached.
    Groups that pipe apart from it (under the caisson's sea edge at water's viscosity, on the sea
    slope at r0 = 0.5 cm) are not its advance."""
    front = start_x
    for xi in np.sort(x[(z > top_z) & (x < start_x)])[::-1]:
        if front - xi > gap:
            break
        front = xi
    return float(front)


def release_time(log_path):
    """The time the deck printed as the release ("breakwater: released at t = T s")."""
    for line in open(log_path, errors="replace"):
        if line.startswith("breakwater: released at t = "):
            return float(line.split("=")[1].split()[0])
    raise ValueError(f"{log_path}: no 'breakwater: released at t = ' line (not a stage-2/3 log)")


def hold_and_release(log_path):
    """The thermo of a stage-2 or stage-3 run: (hold, release), each joined into one table
    (column -> array): the hold with the consolidation, and the release's runs of 0.05 s."""
    blocks = []
    for k in range(1000):
        try:
            block = thermo.read_thermo(log_path, block=k)
        except IndexError:
            break
        if "rotation" in block:
            blocks.append(block)
    t_release = release_time(log_path)
    # a thermo block's first row is the state its run starts from
    before = [b for b in blocks if b["Time"][0] < t_release - 1e-9]
    after = [b for b in blocks if b["Time"][0] >= t_release - 1e-9]
    if not after:
        raise ValueError(f"{log_path}: no thermo after the release")

    def join(part):
        return {name: np.concatenate([b[name] for b in part]) for name in part[-1]}
    return join(before), join(after)


def summarise(log_path, out_dir, geometry, dt_dem):
    """Numbers of a stage-2 or stage-3 run."""
    hold, t = hold_and_release(log_path)
    level_sea = np.concatenate([hold["water[13"], t["water[13"]])
    level_harbour = np.concatenate([hold["water[14"], t["water[14"]])
    gauge_sea = np.concatenate([hold["water[11"], t["water[11"]])
    gauge_harbour = np.concatenate([hold["water[12"], t["water[12"]])
    settled = np.concatenate([hold["Time"], t["Time"]]) >= 0.3  # after the first basin oscillation
    heads = basin_heads(out_dir, geometry)
    late = heads[:, 0] >= 0.3
    summary = {
        "t_release_s": float(t["Time"][0]),
        "t_end_s": float(t["Time"][-1]),
        "slide_cm": float(t["slide"][-1]),
        "settlement_cm": float(t["settle"][-1]),
        "rotation_deg": float(t["rotation"][-1]),
        "seepage_angle_deg": float(np.median(t["seepage_"])),
        # the level zones' own measure (water volume over the zone's plan area) and the basins'
        # piezo head, against the script's levels
        "sea_zone_error_cm": float(np.max(np.abs(level_sea[settled] - geometry["h_sea"]))),
        "harbour_zone_error_cm": float(np.max(np.abs(level_harbour[settled] - geometry["h_harbour"]))),
        # the wave gauges between the toes and the zones (the top particle row + r0/2)
        "sea_gauge_error_cm": float(np.max(np.abs(gauge_sea[settled] - geometry["h_sea"]))),
        "harbour_gauge_error_cm": float(np.max(np.abs(gauge_harbour[settled] - geometry["h_harbour"]))),
        "sea_level_error_cm": float(np.max(np.abs(heads[late, 1] - geometry["h_sea"]))),
        "harbour_level_error_cm": float(np.max(np.abs(heads[late, 2] - geometry["h_harbour"]))),
    }
    if "pipe[7]" in t:
        first = t["pipe[3]"] >= 0
        summary["piped_spheres"] = int(t["pipe[7]"][-1])
        if first.any():
            k = int(np.argmax(first))
            summary["first_piping"] = {"t_s": float(t["pipe[3]"][k]), "x_cm": float(t["pipe[4]"][k]),
                                       "z_cm": float(t["pipe[6]"][k])}
        # the band the first piping starts, in the top 2 cm of the mound (where the first piping
        # is asserted), two grain diameters (2 x 0.5 cm, Table 1) its largest gap
        band = (summary["first_piping"]["x_cm"], geometry["Hm"] - 2.0, 1.0) if first.any() else None
        front = piping_front(out_dir, dt_dem, band=band)
        summary["front"] = []
        for r in front[front[:, 1] > 0] if len(front) else []:
            row = {"t_s": float(r[0]), "piped": int(r[1]), "x_min_cm": float(r[2]), "x_q05_cm": float(r[3])}
            if band is not None:
                row["x_connected_cm"] = float(r[-1])
            summary["front"].append(row)
    return summary
