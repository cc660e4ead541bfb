#!/usr/bin/env python3
"""Stage 1 of the breakwater: the ISPH piezo head on the spheres against the steady Darcy
reference (scripts/seepage_reference.py), and the spheres' porosity.

    python3 plot.py [OUT_DIR]

Writes OUT_DIR/head.png (normalised head h_t = (H - H_harbour)/(H_sea - H_harbour) on the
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


def read_dump(path):
    lines = path.read_text().split("\n")
    start = next(k for k, line in enumerate(lines) if line.startswith("ITEM: ATOMS"))
    names = lines[start].split()[2:]
    rows = np.array([[float(v) for v in line.split()] for line in lines[start + 1:] if line.strip()])
    return {name: rows[:, k] for k, name in enumerate(names)}


def far_heads(out_dir, x_sea, x_harbour):
    """Heads of the open water far from the mound (interior particles), last fluid output."""
    step = isph_output.list_steps(out_dir)[-1]
    d = isph_output.read_step(step[2])
    fluid = (d["kind"] == 0) & (d["free_surface"] == 0)
    x = d["position"][:, 0]
    return (float(np.median(d["piezo_head"][fluid & (x < x_sea)])),
            float(np.median(d["piezo_head"][fluid & (x > x_harbour)])))


def compare(out_dir, geometry, dx=0.25):
    """(spheres dict, reference head at the spheres, head difference, geometry used)."""
    dumps = sorted(out_dir.glob("spheres.*.dump"), key=lambda p: int(p.name.split(".")[1]))
    spheres = read_dump(dumps[-1])
    geo = dict(geometry)
    geo["h_sea"], geo["h_harbour"] = far_heads(out_dir, 0.5 * geometry["x0"],
                                               0.5 * (geometry["x3"] + 100.0))
    solution = seepage_reference.solve(geo, dx)
    head = spheres["f_seep[14]"]
    ref = solution.head_at(np.stack([spheres["x"], spheres["z"]], axis=1))
    return spheres, head, ref, geo


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("out", type=pathlib.Path, nargs="?", default=pathlib.Path("out_breakwater"),
                        help="the deck's output folder (default: out_breakwater)")
    args = parser.parse_args()
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    geometry = json.loads((HERE / "geometry.json").read_text())
    spheres, head, ref, geo = compare(args.out, geometry)
    dh = geo["h_sea"] - geo["h_harbour"]
    ok = np.isfinite(ref)
    err = np.abs(head - ref)[ok] / dh
    print(f"breakwater stage 1: {ok.sum()} spheres, |H - H_ref| / dh median {np.median(err):.3f}, "
          f"90th percentile {np.percentile(err, 90):.3f}; within 5 %: {(err < 0.05).mean():.1%}")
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
        axes[1].plot(x[band][order], ht_ref[band][order], "-", color=colour, lw=1, label=f"Darcy z = {zc}")
    axes[1].set(xlabel="x (cm)", ylabel="h_t", title="normalised head along the mound")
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


if __name__ == "__main__":
    main()
