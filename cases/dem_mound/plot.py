#!/usr/bin/env python3
"""Plots of the packed dry mound written by in.dem_mound (run in the folder holding its outputs).

    python3 plot.py [PREFIX]          # default PREFIX = dem_mound -> dem_mound.png

Left: x-z side view of the grains to scale (the central slice in colour), with the trapezoid of the requested geometry
and the control box whose porosity is reported in PREFIX.json. Right: porosity against height in
the column under the crest, from the exact volume of each sphere that lies in each horizontal
slab (slab thickness d/4), and the control-box value.
"""
import json
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import EllipseCollection  # noqa: E402


def read_dump(path):
    """Last frame of a LAMMPS/LIGGGHTS text dump as {column: array}."""
    text = pathlib.Path(path).read_text()
    frame = text.split("ITEM: TIMESTEP")[-1]
    head, body = frame.split("ITEM: ATOMS")
    lines = body.strip().splitlines()
    names = lines[0].split()
    data = np.array([[float(v) for v in l.split()] for l in lines[1:] if l.strip()])
    return {n: data[:, k] for k, n in enumerate(names)}


def slab_volume(zc, r, z0, z1):
    """Volume of the spheres (centres zc, radii r) between the planes z0 < z1."""
    a = np.clip(z0 - zc, -r, r)
    b = np.clip(z1 - zc, -r, r)
    # integral of pi (r^2 - s^2) ds from a to b
    return np.pi * (r * r * (b - a) - (b ** 3 - a ** 3) / 3.0)


def porosity_profile(g, x0, x1, width, dz):
    """Porosity in horizontal slabs of the column x0 < x < x1 (centres), 0 < y < width."""
    sel = (g["x"] > x0) & (g["x"] < x1)
    zc, r = g["z"][sel], g["radius"][sel]
    top = float((zc + r).max()) if sel.any() else 0.0
    edges = np.arange(0.0, top + dz, dz)
    solid = np.array([slab_volume(zc, r, a, b).sum() for a, b in zip(edges[:-1], edges[1:])])
    vol = (x1 - x0) * width * dz
    return 0.5 * (edges[:-1] + edges[1:]), 1.0 - solid / vol


def main(prefix="dem_mound"):
    g = read_dump(f"{prefix}.dump")
    info = json.loads(pathlib.Path(f"{prefix}.json").read_text())
    geo = info["geometry_cm"]
    H, s1, s2 = geo["mound_height"], geo["slope_sea"], geo["slope_harbour"]
    x_toe = geo["mound_x0"]
    x_cs = x_toe + s1 * H
    x_ch = x_cs + geo["crest_width"]
    x_th = x_ch + s2 * H
    box = info["control_box"]
    d = 2.0 * float(np.median(g["radius"]))

    fig, (ax, axp) = plt.subplots(1, 2, figsize=(12, 4.2), gridspec_kw={"width_ratios": [3, 1]})
    # grains drawn to scale: all of them in grey behind, the slice |y - w/2| < d/2 in front
    w = geo["flume_width"]
    front = np.abs(g["y"] - 0.5 * w) < 0.5 * d
    for sel, face, label in ((~front, "0.8", None), (front, "tab:orange", "slice |y - w/2| < d/2")):
        diam = 2.0 * g["radius"][sel]
        ax.add_collection(EllipseCollection(
            diam, diam, np.zeros_like(diam), units="xy",
            offsets=np.column_stack([g["x"][sel], g["z"][sel]]), offset_transform=ax.transData,
            facecolors=face, edgecolors="k", linewidths=0.2))
        if label:  # EllipseCollection has no legend handle: a proxy
            ax.scatter([], [], s=30, c=face, edgecolors="k", linewidths=0.2, label=label)
    ax.plot([x_toe, x_cs, x_ch, x_th], [0, H, H, 0], "k--", lw=1, label="requested trapezoid")
    bx, bz = box["x"], box["z"]
    ax.add_patch(plt.Rectangle((bx[0], bz[0]), bx[1] - bx[0], bz[1] - bz[0], fill=False,
                               ec="tab:red", lw=1.5, label="porosity control box"))
    ax.set_aspect("equal")
    ax.set_xlim(x_toe - 1.0, x_th + 1.0)
    ax.set_ylim(-0.2, H + 1.0)
    ax.set_xlabel("x [cm]")
    ax.set_ylabel("z [cm]")
    ax.set_title(f"{info['n_grains']} grains, d = {d:g} cm; rest check: "
                 f"v_max = {info['vmax_rest_cm_s']:.1e} cm/s over {info['rest_time_s']:g} s")
    ax.legend(loc="upper right", fontsize=8)

    zmid, n = porosity_profile(g, x_cs, x_ch, geo["flume_width"], d / 4.0)
    axp.plot(n, zmid, "-", color="tab:blue", label="column under the crest")
    axp.axvline(info["porosity"], color="tab:red", lw=1.5,
                label=f"control box {info['porosity']:.3f}")
    axp.axvline(0.493, color="k", ls=":", lw=1, label="experiment 0.493")
    axp.set_xlim(0.2, 1.0)
    axp.set_ylim(-0.2, H + 1.0)
    axp.set_xlabel("porosity")
    axp.set_ylabel("z [cm]")
    axp.legend(loc="upper left", fontsize=7)
    fig.tight_layout()
    fig.savefig(f"{prefix}.png", dpi=130)
    print(f"plot.py: wrote {prefix}.png (porosity {info['porosity']:.3f}, "
          f"{info['n_grains']} grains)")


if __name__ == "__main__":
    main(*sys.argv[1:2])
