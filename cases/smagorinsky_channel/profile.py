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

    python3 profile.py OUT_DIR [--Cs 1] [--t-from 0.8] [--png profile.png]   (the deck's defaults otherwise)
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


def profile_error(out_dir, H, nu, g, l, layers, t_from=None):
    """The simulated profile against the closed form, over the output steps from t_from on (the
    last one when None): (bias, scatter, time of the last step), both as fractions of the exact
    centre speed. bias = max over layers of width H/layers of the mean of u - u_exact(y) over the
    particles in the layer and the steps; scatter = the rms of u - u_exact about those means.
    The bias is the discrete solution's profile error. A particle's own velocity carries the
    noise of the disordered lattice on top of it, which differs from run to run with the
    round-off: the max over single particles moved by 2 x with a summation order in the PPE
    product (0.67 % / 1.40 % at H/r0 = 40), the layer means by 0.1 %."""
    steps = list_steps(out_dir)
    steps = steps[-1:] if t_from is None else [s for s in steps if s[1] >= t_from - 1e-9]
    if not steps:
        raise ValueError(f"{out_dir}: no output step at or after t = {t_from}")
    centre = analytic_profile(0.5 * H, H, nu, g, l)
    total, count, errors = np.zeros(layers), np.zeros(layers), []
    for _, time, path in steps:
        d = read_step(path)
        fluid = d["kind"] == 0
        y, u = d["position"][fluid, 1], d["velocity"][fluid, 0]
        e = (u - analytic_profile(y, H, nu, g, l)) / centre
        k = np.clip(np.floor(y / H * layers).astype(int), 0, layers - 1)
        np.add.at(total, k, e)
        np.add.at(count, k, 1.0)
        errors.append((k, e))
    mean = np.where(count > 0, total / np.maximum(count, 1.0), 0.0)
    scatter = np.sqrt(np.mean(np.concatenate([(e - mean[k]) ** 2 for k, e in errors])))
    return float(np.max(np.abs(mean[count > 0]))), float(scatter), steps[-1][1]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out", nargs="+", help="output folders (one per run)")
    ap.add_argument("--Cs", type=float, nargs="+", default=[1.0], help="Cs of each run (same order)")
    ap.add_argument("--H", type=float, default=1.0)
    ap.add_argument("--res", type=float, default=20.0)
    ap.add_argument("--nu", type=float, default=1.0)
    ap.add_argument("--gx", type=float, default=800.0)
    ap.add_argument("--t-from", type=float, default=None,
                    help="average the output steps from this time on (default: the last step)")
    ap.add_argument("--png", default=None)
    a = ap.parse_args()
    r0 = a.H / a.res
    for out, cs in zip(a.out, a.Cs):
        bias, scatter, time = profile_error(out, a.H, a.nu, a.gx, cs * r0, round(a.res), a.t_from)
        print(f"{out}: Cs {cs}, t = {time:.3f}: profile error (layer means) {100 * bias:.2f} %, "
              f"particle scatter {100 * scatter:.2f} % of the centre speed")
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
