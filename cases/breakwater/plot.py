#!/usr/bin/env python3
"""Plots of the breakwater. Stage 1: the ISPH piezo head on the spheres against the steady Darcy
reference (scripts/seepage_reference.py), and the spheres' porosity. Stages 2-3 (a run whose
dumps come with a log holding the release run): the caisson's motion, the water levels, and
(stage 3) the piping: snapshots of the slab by piping flag and density, the front over time.

    python3 plot.py [OUT_DIR] [--log LOG] [--every N --dt DT]

Stage 1 writes OUT_DIR/head.png (normalised head h_t = (H - H_harbour)/(H_sea - H_harbour) on the
spheres near mid-width against the reference, in section and along three heights) and
OUT_DIR/porosity.png (histogram of eps_s, with the paper's 0.493 floor marked). Prints the
share of spheres within 5 % of the head difference. The reference uses the water levels the
fluid holds far from the mound (the heads of the open water on each side)."""
import argparse
import json
import pathlib
import sys

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1] / "scripts"))
import isph_output  # noqa: E402
import seepage_reference  # noqa: E402
import stages  # noqa: E402


def compare(out_dir, geometry, dx=0.25, resistance=None, mean_from=None):
    """(spheres dict, reference head at the spheres, head difference, geometry used).

    resistance None: the Darcy (Laplace) reference; a dict of the run's alpha, beta, nu, d and
    g: the Forchheimer reference of Eq. (6)-(8) at the spheres' median porosity (water's
    viscosity, where b U^2 is not small against a U).
    mean_from None: the last output; a time T: the mean over the outputs from T on of the head
    on the spheres and of the basins' levels (the fluid outputs and the sphere dumps at the same
    steps, as stage 1 writes them with -var dump_every N): at water's viscosity the basins
    slosh and the mound's head swings with them, the steady reference is the mean's."""
    fluid = isph_output.list_steps(out_dir)
    if mean_from is None:
        fluid = fluid[-1:]
    else:
        fluid = [entry for entry in fluid if entry[1] >= mean_from - 1e-9]
        if not fluid:
            raise ValueError(f"plot.py: no fluid output of {out_dir} at t >= {mean_from}")
    # The dumps by step from their names (spheres.<step>.dump, as stages.dumps orders them):
    # only the ones compared are read.
    by_step = {int(path.name.split(".")[1]): path for path in stages.dumps(out_dir)}
    missing = [step for step, _, _ in fluid if step not in by_step]
    if missing:
        raise ValueError(f"plot.py: no sphere dump at the fluid output steps {missing[:5]} of {out_dir}"
                         " (stage 1 writes both every dump_every steps)")
    def by_id(path):
        d, _ = stages.read_dump(path)
        order = np.argsort(d["id"])
        return {name: column[order] for name, column in d.items()}

    heads = [by_id(by_step[step]) for step, _, _ in fluid]
    spheres = dict(heads[-1])
    for other in heads:
        if not np.array_equal(other["id"], spheres["id"]):
            raise ValueError("plot.py: the sphere dumps list other spheres (stage 1's are fixed)")
    spheres["f_seep[14]"] = np.mean([other["f_seep[14]"] for other in heads], axis=0)
    geo = dict(geometry)
    levels = np.array([stages.basin_head(path, geometry) for _, _, path in fluid])
    geo["h_sea"], geo["h_harbour"] = (float(v) for v in levels.mean(axis=0))
    law = None
    if resistance is not None:
        eps = float(np.median(spheres["f_seep[1]"]))
        law = seepage_reference.forchheimer_coefficients(eps=eps, **resistance)
    solution = seepage_reference.solve(geo, dx, law)
    head = spheres["f_seep[14]"]
    ref = solution.head_at(np.stack([spheres["x"], spheres["z"]], axis=1))
    return spheres, head, ref, geo


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("out", type=pathlib.Path, nargs="?", default=pathlib.Path("out_breakwater"),
                        help="the deck's output folder (default: out_breakwater)")
    parser.add_argument("--log", type=pathlib.Path, default=None,
                        help="the run's log (stages 2-3; default: the log.* beside OUT_DIR)")
    parser.add_argument("--dt-dem", type=float, default=2.5e-5,
                        help="DEM step of the run (stages 2-3: dt / every; default 2.5e-5 s)")
    parser.add_argument("--forchheimer", nargs=5, type=float, metavar=("ALPHA", "BETA", "NU", "D", "G"),
                        help="stage 1: compare with the Forchheimer reference of Eq. (6)-(8) for the "
                             "run's alpha, beta, nu, grain diameter and |g| (default: Darcy/Laplace, the "
                             "linear regime of nu = 1 cm2/s)")
    parser.add_argument("--mean-from", type=float, default=None, metavar="T",
                        help="stage 1: compare the mean head (and levels) over the outputs from time T "
                             "on (default: the last output)")
    args = parser.parse_args()
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    geometry = json.loads((HERE / "geometry.json").read_text())
    if (args.out / "caisson.rigid").exists():  # stages 2-3 write the caisson's infile there
        log = args.log
        if log is None:
            logs = sorted(args.out.resolve().parent.glob("log.*"), key=lambda p: p.stat().st_mtime)
            log = logs[-1]
        plot_movable(args.out, log, geometry, args.dt_dem, plt)
        return
    resistance = None
    if args.forchheimer:
        alpha, beta, nu, d, g = args.forchheimer
        resistance = dict(alpha=alpha, beta=beta, nu=nu, d=d, g=g)
    spheres, head, ref, geo = compare(args.out, geometry, resistance=resistance, mean_from=args.mean_from)
    dh = geo["h_sea"] - geo["h_harbour"]
    ok = np.isfinite(ref)
    err = np.abs(head - ref)[ok] / dh
    print(f"breakwater stage 1: {ok.sum()} spheres, |H - H_ref| / dh median {np.median(err):.3f}, "
          f"90th percentile {np.percentile(err, 90):.3f}; within 5 %: {(err < 0.05).mean():.1%}")
    reference = "Darcy" if resistance is None else "Forchheimer"
    ht = (head - geo["h_harbour"]) / dh
    ht_ref = (ref - geo["h_harbour"]) / dh
    x, z = spheres["x"], spheres["z"]
    mid = np.abs(spheres["y"] - np.median(spheres["y"])) < 0.3
    fig, axes = plt.subplots(2, 1, figsize=(9, 7))
    sc = axes[0].scatter(x[mid], z[mid], c=ht[mid], s=6, cmap="viridis", vmin=0, vmax=1)
    axes[0].plot([geo["x0"], geo["x1"], geo["x2"], geo["x3"]], [0, geo["Hm"], geo["Hm"], 0], "k-", lw=0.8)
    axes[0].fill_between([geo["xc0"], geo["xc1"]], geo["Hm"], geo["Hm"] + 3, color="0.6")
    axes[0].set(xlabel="x (cm)", ylabel="z (cm)", title="ISPH h_t on the spheres (stage 1)")
    fig.colorbar(sc, ax=axes[0], label="h_t")
    for zc, colour in ((2.0, "C0"), (5.0, "C1"), (8.0, "C2")):
        band = mid & (np.abs(z - zc) < 0.3) & np.isfinite(ht_ref)
        order = np.argsort(x[band])
        axes[1].plot(x[band][order], ht[band][order], ".", color=colour, ms=3, label=f"ISPH z = {zc}")
        axes[1].plot(x[band][order], ht_ref[band][order], "-", color=colour, lw=1, label=f"{reference} z = {zc}")
    when = "last output" if args.mean_from is None else f"mean from t = {args.mean_from:g} s"
    axes[1].set(xlabel="x (cm)", ylabel="h_t", title=f"normalised head along the mound ({when})")
    axes[1].legend(fontsize=7, ncol=3)
    fig.tight_layout()
    fig.savefig(args.out / "head.png", dpi=120)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.hist(spheres["f_seep[1]"], bins=60, color="C0")
    ax.axvline(0.493, color="k", ls="--", label="paper's floor 0.493")
    ax.set(xlabel="eps_s (Eq. (45))", ylabel="spheres", title="porosity on the spheres")
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.out / "porosity.png", dpi=120)


def plot_movable(out, log, geometry, dt_dem, plt):
    """Stages 2-3: motion.png (caisson slide, settlement, rotation; water levels) and, when the
    spheres carry piping flags, piping.png (slab snapshots, front over time); summary.json."""
    summary = stages.summarise(log, out, geometry, dt_dem)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    hold, t = stages.hold_and_release(log)
    fig, axes = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    axes[0].plot(t["Time"], t["slide"], label="slide (x)")
    axes[0].plot(t["Time"], t["settle"], label="settlement")
    axes[0].set(ylabel="cm", title="caisson (released at t = %.2f s)" % summary["t_release_s"])
    axes[0].legend()
    axes[1].plot(t["Time"], t["rotation"])
    axes[1].set(ylabel="rotation (deg, clockwise +)")
    for block in (hold, t):
        axes[2].plot(block["Time"], block["water[13"] - geometry["h_sea"], "C0")
        axes[2].plot(block["Time"], block["water[14"] - geometry["h_harbour"], "C1")
        axes[2].plot(block["Time"], block["water[11"] - geometry["h_sea"], "C0:", lw=0.8)
        axes[2].plot(block["Time"], block["water[12"] - geometry["h_harbour"], "C1:", lw=0.8)
    axes[2].plot([], [], "C0", label="sea zone level - target (dotted: gauge)")
    axes[2].plot([], [], "C1", label="harbour zone level - target (dotted: gauge)")
    axes[2].axhspan(-0.2, 0.2, color="0.9", label="+-2 mm")
    axes[2].set(xlabel="t (s)", ylabel="cm", ylim=(-1.0, 1.0))  # the first step starts from 0
    axes[2].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "motion.png", dpi=120)
    print("breakwater: " + ", ".join(f"{k} {v:.4g}" for k, v in summary.items() if isinstance(v, float)))
    if "piped_spheres" not in summary:
        return
    files = [p for p in stages.dumps(out) if "f_pipe[11]" in stages.dump_columns(p)]
    picks = [files[k] for k in sorted({0, len(files) // 3, 2 * len(files) // 3, len(files) - 1})]
    fig, axes = plt.subplots(len(picks) + 1, 1, figsize=(9, 2.2 * len(picks) + 3))
    for ax, path in zip(axes, picks):
        spheres, step = stages.read_dump(path)
        piped = spheres["f_pipe[11]"] > 0.5
        ax.scatter(spheres["x"][~piped], spheres["z"][~piped], s=1, c="tab:blue")
        sc = ax.scatter(spheres["x"][piped], spheres["z"][piped], s=2, c=spheres["density"][piped],
                        cmap="autumn", vmin=1.1, vmax=1.86)
        ax.set(xlim=(geometry["x0"], geometry["x3"]), ylim=(0, geometry["Hm"] + 2), aspect="equal",
               title=f"t = {step * dt_dem:.2f} s: {piped.sum()} spheres piped (blue: stable)")
        ax.axvspan(geometry["xc0"], geometry["xc1"], ymin=geometry["Hm"] / (geometry["Hm"] + 2), color="0.7")
    fig.colorbar(sc, ax=list(axes[:-1]), label="density of piped spheres (g/cm3)")
    front = summary["front"]  # the dumps were read once, by stages.summarise
    if front:
        t_f = [r["t_s"] for r in front]
        axes[-1].plot(t_f, [r["x_min_cm"] for r in front], "o-", label="seaward-most piped sphere")
        axes[-1].plot(t_f, [r["x_q05_cm"] for r in front], "s-", label="5 % quantile of piped x")
        if "x_connected_cm" in front[0]:
            axes[-1].plot(t_f, [r["x_connected_cm"] for r in front], "^-",
                          label="front: the band from the first piping")
        axes[-1].axhline(geometry["xc0"], color="k", ls=":", label="caisson faces")
        axes[-1].axhline(geometry["xc1"], color="k", ls=":")
        axes[-1].set(xlabel="t (s)", ylabel="x (cm)", title="piping front (the sea is at small x)")
        axes[-1].legend(fontsize=8)
    fig.savefig(out / "piping.png", dpi=120)


if __name__ == "__main__":
    main()
