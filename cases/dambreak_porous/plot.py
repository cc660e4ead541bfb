#!/usr/bin/env python3
"""Plots and figures of the porous dam break (Liu et al. 1999) for one or more runs.

    python3 plot.py RUN_DIR[:LABEL] ... [--r0 0.5] [--png-prefix liu] [--json summary.json]

Each RUN_DIR holds the run's log (log.run, or the file given by --log) and its output folder
`out`. Writes <prefix>_profiles.png (measured against computed free surface at the 12 times),
<prefix>_history.png (water volume, apparent density in the dam, pressure roughness against
time) and prints, per run, the RMS of each time and the histories' summary:
  - volume: the water volume of the fluid (thermo f_water[2]) relative to its start;
  - apparent density: <rho_hat> / (eps rho_f) of the water well inside the dam (more than
    2 r0 below the surface and from its faces), mean and standard deviation (Eq. (35));
  - pressure roughness: RMS over the water off the free surface of p_i minus the mean p of
    its neighbours within r_e, in units of rho g H0 (H0 = 24 cm, the column): 0 for a smooth
    field, large for a checkerboard.
"""
import argparse
import json
import pathlib
import sys

import numpy as np
from scipy.spatial import cKDTree

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parents[1] / "scripts"))
import profiles  # noqa: E402
import isph_output  # noqa: E402
from thermo import read_thermo  # noqa: E402

DAM = (30.0, 59.0, 37.0)   # x0, x1, height (cm)
RHO, G, H0 = 1.0, 981.0, 24.0


def histories(out_dir, r0):
    """[(t, density mean, density std, pressure roughness)] over the output steps."""
    rows = []
    for _, t, path in isph_output.list_steps(out_dir):
        d = isph_output.read_step(path)
        fluid = d["kind"] == 0
        x, y = d["position"][fluid, 0], d["position"][fluid, 1]
        eps, rho_hat = d["porosity"][fluid], d["apparent_density"][fluid]
        p, surface = d["pressure"][fluid], d["free_surface"][fluid].astype(bool)
        xs = np.arange(DAM[0] + 0.5 * r0, DAM[1], r0)
        top = np.interp(x, xs, np.nan_to_num(profiles.surface(d["position"][fluid], xs, r0)))
        inside = (x > DAM[0] + 2 * r0) & (x < DAM[1] - 2 * r0) & (y < top - 2 * r0) & (y > 2 * r0)
        ratio = rho_hat[inside] / (eps[inside] * RHO)
        tree = cKDTree(d["position"][fluid][:, :2])
        pairs = tree.query_ball_point(d["position"][fluid][:, :2], 2.4 * r0)
        rough = [p[i] - np.mean(p[[j for j in nb if j != i]]) for i, nb in enumerate(pairs)
                 if not surface[i] and len(nb) > 1]
        roughness = float(np.sqrt(np.mean(np.square(rough)))) / (RHO * G * H0) if rough else 0.0
        rows.append((t, float(ratio.mean()) if ratio.size else np.nan,
                     float(ratio.std()) if ratio.size else np.nan, roughness))
    return rows


def summarise(run_dir, r0, log="log.run"):
    run_dir = pathlib.Path(run_dir)
    thermo = read_thermo(run_dir / log)
    volume = thermo["water[2]"] / thermo["water[2]"][0] - 1.0
    rms = profiles.errors(run_dir / "out", r0)
    hist = histories(run_dir / "out", r0)
    return {"rms_cm": {f"{t:.1f}": e for t, e in rms.items()},
            "volume": {"time": list(map(float, thermo["Time"])), "relative_change": list(map(float, volume))},
            "max_volume_change": float(np.max(np.abs(volume))),
            "history": [dict(zip(("time", "density_mean", "density_std", "pressure_roughness"), h)) for h in hist]}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", help="RUN_DIR or RUN_DIR:LABEL")
    ap.add_argument("--r0", type=float, default=0.5)
    ap.add_argument("--log", default="log.run")
    ap.add_argument("--png-prefix", default="liu")
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = [(r.split(":")[0], r.split(":")[1] if ":" in r else r) for r in a.runs]
    data = profiles.measured()
    summaries = {}
    fig, axes = plt.subplots(4, 3, figsize=(13, 11), sharex=True, sharey=True)
    for (run, label) in runs:
        s = summarise(run, a.r0, a.log)
        summaries[label] = s
        print(f"{label}: RMS (cm) " + ", ".join(f"{t} s {e:.2f}" for t, e in s["rms_cm"].items()))
        h = s["history"]
        print(f"{label}: max |volume change| {100 * s['max_volume_change']:.2f} %; apparent density in the "
              f"dam {np.nanmean([r['density_mean'] for r in h[1:]]):.3f} +- "
              f"{np.nanmean([r['density_std'] for r in h[1:]]):.3f} of eps rho; pressure roughness "
              f"{np.mean([r['pressure_roughness'] for r in h[1:]]):.4f} rho g H0")
        steps = isph_output.list_steps(pathlib.Path(run) / "out")
        xs = np.arange(0.5 * a.r0, 89.2, a.r0)
        for ax, t in zip(axes.flat, data):
            step = min(steps, key=lambda st: abs(st[1] - t))
            if abs(step[1] - t) > 0.01:  # the run ended before t
                continue
            d = isph_output.read_step(step[2])
            ax.plot(xs, profiles.surface(d["position"][d["kind"] == 0], xs, a.r0), lw=1,
                    label=f"{label} ({s['rms_cm'].get(f'{t:.1f}', np.nan):.2f} cm)")
    for ax, (t, (x, eta)) in zip(axes.flat, data.items()):
        ax.plot(x, eta, "ko", ms=3, label="Liu et al. (1999)")
        ax.add_patch(plt.Rectangle((DAM[0], 0), DAM[1] - DAM[0], DAM[2], color="0.85", zorder=0))
        ax.set_title(f"t = {t:.1f} s", fontsize=9)
        ax.legend(fontsize=6)
        ax.set_ylim(0, 30)
    fig.supxlabel("x (cm)")
    fig.supylabel("free surface (cm)")
    fig.tight_layout()
    fig.savefig(f"{a.png_prefix}_profiles.png", dpi=110)

    fig, (v, r, q) = plt.subplots(3, 1, figsize=(6, 8), sharex=True)
    for label, s in summaries.items():
        v.plot(s["volume"]["time"], 100 * np.array(s["volume"]["relative_change"]), label=label)
        h = s["history"]
        t = [x["time"] for x in h]
        line, = r.plot(t, [x["density_mean"] for x in h], label=label)
        r.fill_between(t, [x["density_mean"] - x["density_std"] for x in h],
                       [x["density_mean"] + x["density_std"] for x in h], color=line.get_color(), alpha=0.2)
        q.plot(t, [x["pressure_roughness"] for x in h], label=label)
    v.set_ylabel("volume change (%)")
    r.set_ylabel("rho_hat / (eps rho) in the dam")
    q.set_ylabel("pressure roughness / (rho g H0)")
    q.set_xlabel("t (s)")
    v.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(f"{a.png_prefix}_history.png", dpi=110)
    print(f"wrote {a.png_prefix}_profiles.png, {a.png_prefix}_history.png")
    if a.json:
        pathlib.Path(a.json).write_text(json.dumps(summaries, indent=1))


if __name__ == "__main__":
    main()
