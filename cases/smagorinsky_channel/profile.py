#!/usr/bin/env python3
"""Plane channel flow with a Smagorinsky eddy viscosity: the steady profile in closed form and
the simulated one, and a plot of both.

Steady, fully developed flow u(y) between no-slip walls at y = 0 and y = H under a body force g:
the shear stress balances the force, (nu + nu_T) du/dy = -g (y - H/2), with
nu_T = l^2 |du/dy| and the mixing length l = Cs r0 (Eq. (5) with the filter width r0). On the
upper half, s = -du/dy >= 0 solves l^2 s^2 + nu s - g y' = 0 (y' = y - H/2), so
    s(y') = (sqrt(nu^2 + 4 l^2 g y') - nu) / (2 l^2),
and u(y') = integral of s from y' to H/2 (symmetric below). With l = 0 it is Poiseuille,
u = g (H^2/4 - y'^2) / (2 nu).

    python3 profile.py OUT_DIR [--Cs 1] [--png profile.png]   (the deck's defaults otherwise)
"""
import argparse
import pathlib
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))
from isph_output import list_steps, read_step  # noqa: E402


def analytic_profile(y, H, nu, g, l):
    """u(y) of the steady channel flow with mixing length l (l = 0: Poiseuille)."""
    yp = np.abs(np.asarray(y, dtype=float) - 0.5 * H)
    if l == 0.0:
        return g * (0.25 * H * H - yp * yp) / (2.0 * nu)
    # u(y') = F(H/2) - F(y'), F the antiderivative of s: with q = sqrt(nu^2 + 4 l^2 g y'),
    # integral of (q - nu) / (2 l^2) dy' = q^3 / (12 l^4 g) - nu y' / (2 l^2).
    def F(x):
        q = np.sqrt(nu * nu + 4.0 * l * l * g * x)
        return q ** 3 / (12.0 * l ** 4 * g) - nu * x / (2.0 * l * l)
    return F(0.5 * H) - F(yp)


def simulated_profile(out_dir):
    """(y, u_x, time) of the fluid particles at the last output step."""
    step, time, path = list_steps(out_dir)[-1]
    d = read_step(path)
    fluid = d["kind"] == 0
    return d["position"][fluid, 1], d["velocity"][fluid, 0], time


def profile_error(out_dir, H, nu, g, l):
    """max |u - u_exact| / max u_exact over the fluid particles, and the time of the step."""
    y, u, time = simulated_profile(out_dir)
    exact = analytic_profile(y, H, nu, g, l)
    return float(np.max(np.abs(u - exact)) / analytic_profile(0.5 * H, H, nu, g, l)), time


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out", nargs="+", help="output folders (one per run)")
    ap.add_argument("--Cs", type=float, nargs="+", default=[1.0], help="Cs of each run (same order)")
    ap.add_argument("--H", type=float, default=1.0)
    ap.add_argument("--res", type=float, default=20.0)
    ap.add_argument("--nu", type=float, default=1.0)
    ap.add_argument("--gx", type=float, default=800.0)
    ap.add_argument("--png", default=None)
    a = ap.parse_args()
    r0 = a.H / a.res
    for out, cs in zip(a.out, a.Cs):
        err, time = profile_error(out, a.H, a.nu, a.gx, cs * r0)
        print(f"{out}: Cs {cs}, t = {time:.3f}: max |u - u_exact| = {100 * err:.2f} % of the centre speed")
    if a.png:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(5, 4))
        yy = np.linspace(0.0, a.H, 201)
        for out, cs in zip(a.out, a.Cs):
            y, u, _ = simulated_profile(out)
            line, = ax.plot(analytic_profile(yy, a.H, a.nu, a.gx, cs * r0), yy, label=f"exact, Cs {cs}")
            ax.plot(u, y, ".", color=line.get_color(), ms=3, label=f"ISPH, Cs {cs}")
        ax.set_xlabel("u (cm/s)")
        ax.set_ylabel("y (cm)")
        ax.legend()
        fig.tight_layout()
        fig.savefig(a.png, dpi=120)
        print("wrote", a.png)


if __name__ == "__main__":
    main()
