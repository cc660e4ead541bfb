#!/usr/bin/env python3
"""How far can the piping front of stage 3 run under the caisson, by Terzaghi's criterion on a
steady seepage field? Two bounds from the Darcy (Laplace) solution of scripts/seepage_reference.py:

- intact mound: the head field of the mound as it is. A sphere under the caisson's base can pipe
  (Eq. (61)) only where |i| >= i_c (Eq. (59)); |i| bounds |-i_s . n_s| for any normal n_s.
- conducting pipe: the piped strip under the base, from the front x_f to the caisson's harbour
  face, carries the harbour's head (a pipe open to the harbour that the water runs through freely,
  the picture of backward erosion). The field is then the one under a caisson that ends at x_f:
  the head drop concentrates at the front, |i| there rises, and the front moves to the seaward end
  of the contiguous stretch where |i| >= i_c; repeated until it stops.

The model of the paper makes no conducting pipe by itself: a piped sphere loses density
(Eq. (64)) but keeps its volume, so the water sees a change of permeability only where the spheres
move apart, and under the caisson its weight keeps them in place (README, stage 3).

    python3 front_limit.py [--geometry geometry.json] [--dx 0.125] [--depth 0.25]
                           [--gs 2.63] [--eps 0.493] [--png front_limit.png]
"""
import argparse
import json
import pathlib
import sys

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent.parent / "scripts"))
import seepage_reference  # noqa: E402


def critical_gradient(gs, eps):
    """Eq. (59): i_c = (G_s - 1) / (1 + e), the void ratio e = eps / (1 - eps)."""
    return (gs - 1.0) / (1.0 + eps / (1.0 - eps))


def gradient_along_base(geometry, pipe_to, dx, depth, xs):
    """|grad H| at the points (xs, Hm - depth) with the caisson's base no-flow from xc0 to
    pipe_to and the crest beyond it at the harbour's head."""
    g = dict(geometry)
    g["xc1"] = pipe_to
    sol = seepage_reference.solve(seepage_reference.check_geometry(g), dx)
    z = g["Hm"] - depth
    h = 0.25 * dx
    pts = np.concatenate([np.c_[xs - h, np.full_like(xs, z)], np.c_[xs + h, np.full_like(xs, z)],
                          np.c_[xs, np.full_like(xs, z - h)], np.c_[xs, np.full_like(xs, z + h)]])
    H = sol.head_at(pts).reshape(4, -1)
    return np.hypot((H[1] - H[0]) / (2 * h), (H[3] - H[2]) / (2 * h))


def advance(xs, gradient, front, i_c):
    """Seaward end of the contiguous stretch below x = front where |i| >= i_c (front if none)."""
    reach = front
    for x, gi in zip(xs[::-1], gradient[::-1]):
        if x >= front:
            continue
        if gi < i_c:
            break
        reach = x
    return reach


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--geometry", default=str(HERE / "geometry.json"))
    ap.add_argument("--dx", type=float, default=0.125, help="reference grid spacing (cm)")
    ap.add_argument("--depth", type=float, default=0.25,
                    help="depth below the crest of the line read (cm; the top grain layer's centres)")
    ap.add_argument("--gs", type=float, default=2.63, help="G_s of Eq. (59) (Table 1)")
    ap.add_argument("--eps", type=float, default=0.493, help="porosity of Eq. (59) (the floor)")
    ap.add_argument("--step", type=float, default=0.25, help="spacing of the points read (cm)")
    ap.add_argument("--png", help="write |i| along the base for each front position")
    a = ap.parse_args(argv)
    geometry = json.loads(pathlib.Path(a.geometry).read_text())
    xc0, xc1 = geometry["xc0"], geometry["xc1"]
    i_c = critical_gradient(a.gs, a.eps)
    xs = np.arange(xc0 + a.step, xc1, a.step)
    print(f"front_limit: i_c = {i_c:.3f} (G_s {a.gs}, eps {a.eps}); |i| read {a.depth} cm below "
          f"the crest, caisson from {xc0} to {xc1} cm, centre line {0.5 * (xc0 + xc1)} cm")
    intact = gradient_along_base(geometry, xc1, a.dx, a.depth, xs)
    reach = advance(xs, intact, xc1, i_c)
    mid = 0.5 * (xc0 + xc1)
    print(f"intact mound: |i| >= i_c from x = {reach:.2f} cm to the harbour face; "
          f"|i| at the centre line {np.interp(mid, xs, intact):.3f}")
    curves, front = [(xc1, intact)], xc1
    while True:
        new = advance(xs, curves[-1][1], front, i_c)
        if new >= front:
            break
        front = new
        if front <= xs[0]:  # at the sea heel: the pipe runs under the whole base
            break
        curves.append((front, gradient_along_base(geometry, front, a.dx, a.depth, xs)))
        print(f"conducting pipe to x = {front:.2f} cm: |i| at the centre line "
              f"{np.interp(mid, xs, curves[-1][1]) if front > mid else float('nan'):.3f}")
    print(f"conducting pipe: the front stops at x = {front:.2f} cm "
          f"({'seaward of' if front < mid else 'harbour side of'} the centre line)")
    if a.png:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(8, 4.5))
        for k, (to, gi) in enumerate(curves):
            keep = xs < to
            label = "intact mound" if k == 0 else f"pipe to {to:.2f} cm"
            ax.plot(xs[keep], gi[keep], lw=2.0 if k == 0 else 1.0, label=label)
        ax.axhline(i_c, color="k", ls="--", label=f"i_c = {i_c:.3f}, Eq. (59)")
        ax.axvline(mid, color="0.5", ls=":", label="caisson centre line")
        ax.set_ylim(0.0, 3.0 * i_c)
        ax.set_xlabel("x (cm; the sea at small x)")
        ax.set_ylabel(f"Darcy |i|, {a.depth} cm below the crest")
        ax.set_title("Terzaghi's criterion under the caisson: intact mound and a conducting pipe")
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(a.png, dpi=120)
        print(f"front_limit: wrote {a.png}")


if __name__ == "__main__":
    main()
