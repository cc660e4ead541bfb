#!/usr/bin/env python3
"""Reference solution for stage 1 of the breakwater (fixed mound): steady Darcy seepage.

Equation: in a 2-D vertical section (x horizontal, z up) through a homogeneous isotropic rubble
mound, Darcy's law v = -K grad H with div v = 0 gives Laplace's equation  div grad H = 0  for the
piezometric head H = p/(rho g) + z (Tsuji, Asai & Kasama 2023, Eq. (56)); K drops out.
Geometry: trapezoid on the bed z = 0 from x0 to x3, crest z = Hm from x1 to x2; an impermeable
caisson rests on the crest from xc0 to xc1. Both water levels are above the crest (the mound is
fully submerged, no free surface inside).
Boundary conditions: water outside the mound is at rest, so on the mound surface H is the level
of the water it touches: H = h_sea on the sea slope and on the crest seaward of the caisson,
H = h_harbour on the harbour slope and on the crest landward of it (side chosen by x against the
caisson centre); no flow (dH/dn = 0) through the bed and the caisson base.
Discretisation: cell-centred finite volumes of spacing dx on the bounding box; a cell belongs to
the mound if its centre is strictly inside the trapezoid (a convex polygon). Face flux between
two mound cells: (H_j - H_i) (unit face length / spacing). A face toward a non-mound cell is cut
by the boundary at the distance theta*dx (0 < theta <= 1) along the grid line where the line
leaves the trapezoid; the boundary line it crosses decides the condition: the bed, or the crest
under the caisson (cell centre in [xc0, xc1]): no flux; otherwise Dirichlet, flux
(H_b - H_i)/theta. This places the Dirichlet value on the true boundary (no staircase error
there), keeps the matrix symmetric and the scheme conservative. scipy's spsolve solves it.
Interpolation, head_at(points): each point takes the mound cell with the nearest centre (within
two cells; else nan) and H_c + grad H_c . (p - c), grad H_c from the two one-sided differences
per axis (neighbour, boundary value at theta*dx, or zero normal derivative at a no-flow face)
interpolated linearly to the centre: second order inside, linear extrapolation near the surface.
CLI: seepage_reference.py --geometry cases/breakwater/geometry.json --dx 0.25 --out f.npz
[--png f.png] writes x, z, head (nan outside), ht = (H - h_harbour)/(h_sea - h_harbour), fluxes.
"""
import argparse
import json
import sys
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

KEYS = ("x0", "x1", "x2", "x3", "Hm", "xc0", "xc1", "h_sea", "h_harbour")
OPTIONAL = ("caisson_height", "units", "notes")  # plot only / documentation
DIRS = ((1, 0), (-1, 0), (0, 1), (0, -1))  # (di, dk): +x, -x, +z, -z
INTERIOR, DIRICHLET, NOFLOW = 0, 1, 2


def check_geometry(g):
    unknown = sorted(set(g) - set(KEYS) - set(OPTIONAL))
    missing = [k for k in KEYS if k not in g]
    if unknown or missing:
        raise ValueError(f"seepage_reference: unknown keys {unknown}, missing {missing}; "
                         f"valid: {', '.join(KEYS + OPTIONAL)}")
    x0, x1, x2, x3, hm, c0, c1, hs, hh = (float(g[k]) for k in KEYS)
    if not (x0 <= x1 < x2 <= x3 and hm > 0):
        raise ValueError("seepage_reference: need x0 <= x1 < x2 <= x3 and Hm > 0")
    if not x1 <= c0 < c1 <= x2:
        raise ValueError("seepage_reference: the caisson [xc0, xc1] must lie on the crest [x1, x2]")
    if min(hs, hh) <= hm or hs == hh:
        raise ValueError("seepage_reference: h_sea and h_harbour must differ and both exceed Hm "
                         "(submerged mound)")
    out = dict(zip(KEYS, (x0, x1, x2, x3, hm, c0, c1, hs, hh)))
    if "caisson_height" in g:
        out["caisson_height"] = float(g["caisson_height"])
    return out


def half_planes(g):
    """Trapezoid as rows (nx, nz, c) with inside <=> nx x + nz z < c: bed, crest, slopes."""
    x0, x1, x2, x3, hm = (g[k] for k in ("x0", "x1", "x2", "x3", "Hm"))
    return np.array([[0.0, -1.0, 0.0], [0.0, 1.0, hm],
                     [-hm, x1 - x0, -hm * x0], [hm, x3 - x2, hm * x3]])


@dataclass
class Solution:
    geometry: dict
    dx: float
    x: np.ndarray      # cell-centre x, shape (nx,)
    z: np.ndarray      # cell-centre z, shape (nz,)
    head: np.ndarray   # H at cell centres, shape (nz, nx), nan outside the mound
    grad: np.ndarray   # (dH/dx, dH/dz) at cell centres, shape (2, nz, nx)
    flux_sea: float      # inflow through the sea-side surface (per unit K and width)
    flux_harbour: float  # outflow through the harbour-side surface

    @property
    def inside(self):
        return np.isfinite(self.head)

    @property
    def ht(self):
        g = self.geometry
        return (self.head - g["h_harbour"]) / (g["h_sea"] - g["h_harbour"])

    def head_at(self, points):
        """H at points (N, 2) of (x, z): nearest mound cell + its gradient (module docstring)."""
        p = np.atleast_2d(np.asarray(points, dtype=float))
        nz, nx = self.head.shape
        i0 = np.floor((p[:, 0] - self.x[0]) / self.dx + 0.5).astype(int)
        k0 = np.floor((p[:, 1] - self.z[0]) / self.dx + 0.5).astype(int)
        best, bi, bk = np.full(len(p), np.inf), np.zeros(len(p), int), np.zeros(len(p), int)
        for di in range(-2, 3):
            for dk in range(-2, 3):
                i, k = np.clip(i0 + di, 0, nx - 1), np.clip(k0 + dk, 0, nz - 1)
                d2 = (p[:, 0] - self.x[i]) ** 2 + (p[:, 1] - self.z[k]) ** 2
                d2[~self.inside[k, i]] = np.inf
                take = d2 < best
                best[take], bi[take], bk[take] = d2[take], i[take], k[take]
        h = self.head[bk, bi] + self.grad[0, bk, bi] * (p[:, 0] - self.x[bi]) \
            + self.grad[1, bk, bi] * (p[:, 1] - self.z[bk])
        return np.where(np.isfinite(best), h, np.nan)

    def ht_at(self, points):
        g = self.geometry
        return (self.head_at(points) - g["h_harbour"]) / (g["h_sea"] - g["h_harbour"])


def seepage_conductivity(resistance, gradient):
    """K(|grad H|) of the resistance law g |grad H| = a U + b U^2 (Eq. (6)-(8)), U the Darcy
    speed: U = K |grad H| with K = 2 g / (a + sqrt(a^2 + 4 b g |grad H|)); resistance = (a, b, g)."""
    a, b, g = resistance
    return 2.0 * g / (a + np.sqrt(a * a + 4.0 * b * g * gradient))


def solve(geometry, dx, resistance=None, tol=1e-10, max_iterations=200):
    """Steady head in the mound on a grid of spacing dx; returns a Solution.

    resistance None: Darcy (Laplace, K drops out). resistance (a, b, g): the Forchheimer law
    g |grad H| = a U + b U^2, so div(K(|grad H|) grad H) = 0, solved by Picard iteration on the
    cells' conductivity (faces: the harmonic mean of their two cells) until the head changes by
    less than tol (h_sea - h_harbour) between two iterations."""
    g = check_geometry(geometry)
    planes = half_planes(g)
    nx = int(np.ceil((g["x3"] - g["x0"]) / dx - 1e-9))
    nz = int(np.ceil(g["Hm"] / dx - 1e-9))
    x = g["x0"] + (np.arange(nx) + 0.5) * dx
    z = (np.arange(nz) + 0.5) * dx
    X, Z = np.meshgrid(x, z)
    inside = np.all(planes[:, 0, None, None] * X + planes[:, 1, None, None] * Z
                    < planes[:, 2, None, None], axis=0)
    idx = np.full((nz, nx), -1)
    idx[inside] = np.arange(inside.sum())
    kc, ic = np.nonzero(inside)
    xc, zc, n = x[ic], z[kc], len(ic)
    x_mid = 0.5 * (g["xc0"] + g["xc1"])
    faces = []  # per direction: (kind, neighbour, theta, boundary head)
    for di, dk in DIRS:
        i, k = ic + di, kc + dk
        ok = (i >= 0) & (i < nx) & (k >= 0) & (k < nz)
        nb = np.full(n, -1)
        nb[ok] = idx[k[ok], i[ok]]
        # exit distance along the ray (xc, zc) + t (di, dk) through each bounding line
        nd = planes[:, 0, None] * di + planes[:, 1, None] * dk
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(nd > 0, (planes[:, 2, None] - planes[:, 0, None] * xc
                                  - planes[:, 1, None] * zc) / nd, np.inf)
        line, theta = np.argmin(t, axis=0), np.maximum(np.min(t, axis=0) / dx, 1e-6)
        kind = np.full(n, INTERIOR)
        bnd = nb < 0
        under_caisson = (line == 1) & (xc >= g["xc0"]) & (xc <= g["xc1"])
        kind[bnd] = np.where((line[bnd] == 0) | under_caisson[bnd], NOFLOW, DIRICHLET)
        hb = np.where(xc < x_mid, g["h_sea"], g["h_harbour"])
        faces.append((kind, nb, np.where(kind == INTERIOR, 1.0, theta), hb))

    def head_for(conductivity):
        # sum_faces K_f w (H_c - H_other) = 0, w = 1 (interior), 1/theta (Dirichlet)
        diag, rhs, rows, cols, vals = np.zeros(n), np.zeros(n), [], [], []
        for kind, nb, theta, hb in faces:
            other = conductivity[np.maximum(nb, 0)]
            k_face = np.where(kind == INTERIOR, 2.0 * conductivity * other / (conductivity + other),
                              conductivity)
            w = np.where(kind == NOFLOW, 0.0, k_face / theta)
            diag += w
            rhs += np.where(kind == DIRICHLET, w * hb, 0.0)
            rows.append(np.nonzero(kind == INTERIOR)[0])
            cols.append(nb[kind == INTERIOR])
            vals.append(w[kind == INTERIOR])
        rows, cols, vals = np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)
        A = sp.diags(diag) - sp.csr_matrix((vals, (rows, cols)), shape=(n, n))
        return spla.spsolve(A.tocsc(), rhs)

    def gradient_of(h):
        grad = np.zeros((2, n))
        for axis in (0, 1):
            ends = []  # (position, one-sided derivative) on the + and - side
            for sign, (kind, nb, theta, hb) in zip((1, -1), faces[2 * axis:2 * axis + 2]):
                other = np.where(kind == INTERIOR, h[np.maximum(nb, 0)], hb)
                deriv = np.where(kind == NOFLOW, 0.0, (other - h) / (sign * theta * dx))
                pos = sign * theta * dx * np.where(kind == NOFLOW, 1.0, 0.5)
                ends.append((pos, deriv))
            (pp, dp), (pm, dm) = ends
            grad[axis] = (dm * pp - dp * pm) / (pp - pm)
        return grad

    conductivity = np.ones(n)
    h = head_for(conductivity)
    if resistance is not None:
        scale = abs(g["h_sea"] - g["h_harbour"])
        for iteration in range(max_iterations):
            grad = gradient_of(h)
            # the geometric mean of the old and the new conductivity damps the iteration (the
            # first takes the law's conductivity of the Laplace head as it is)
            target = seepage_conductivity(resistance, np.hypot(grad[0], grad[1]))
            conductivity = target if iteration == 0 else np.sqrt(conductivity * target)
            h_new = head_for(conductivity)
            change = np.abs(h_new - h).max()
            h = h_new
            if change < tol * scale:
                break
        else:
            raise RuntimeError(f"seepage_reference: the Forchheimer iteration did not converge in "
                               f"{max_iterations} iterations (last change {change:.3g})")
    # boundary fluxes (into the mound positive, per unit width) and cell gradients
    flux = np.zeros(n)
    for kind, nb, theta, hb in faces:
        flux += np.where(kind == DIRICHLET, conductivity * (hb - h) / theta, 0.0)
    sea = xc < x_mid
    grad = np.full((2, nz, nx), np.nan)
    cell_grad = gradient_of(h)
    grad[0][inside], grad[1][inside] = cell_grad[0], cell_grad[1]
    head = np.full((nz, nx), np.nan)
    head[inside] = h
    return Solution(g, dx, x, z, head, grad, float(flux[sea].sum()), float(-flux[~sea].sum()))


def forchheimer_coefficients(alpha, beta, nu, eps, d, g):
    """(a, b, g) of Eq. (7)-(8): a = alpha nu (1 - eps)^2 / (eps^3 d^2), b = beta (1 - eps) /
    (eps^3 d), in the units of nu, d and g."""
    return (alpha * nu * (1.0 - eps) ** 2 / (eps ** 3 * d * d), beta * (1.0 - eps) / (eps ** 3 * d), g)


def plot(sol, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    g = sol.geometry
    fig, ax = plt.subplots(figsize=(10, 4))
    cs = ax.contourf(sol.x, sol.z, sol.ht, levels=np.linspace(0, 1, 21), cmap="jet")
    ax.contour(sol.x, sol.z, sol.ht, levels=np.linspace(0.1, 0.9, 9), colors="k", linewidths=0.5)
    fig.colorbar(cs, ax=ax, label="h_t = (H - h_harbour) / (h_sea - h_harbour)")
    ax.plot([g["x0"], g["x1"], g["x2"], g["x3"], g["x0"]], [0, g["Hm"], g["Hm"], 0, 0], "k-")
    hc = g.get("caisson_height", 1.5 * g["Hm"])
    ax.add_patch(plt.Rectangle((g["xc0"], g["Hm"]), g["xc1"] - g["xc0"], hc, color="0.6"))
    ax.plot([g["x0"] - 5, g["xc0"]], [g["h_sea"]] * 2, "b--", lw=1, label="h_sea")
    ax.plot([g["xc1"], g["x3"] + 5], [g["h_harbour"]] * 2, "c--", lw=1, label="h_harbour")
    ax.legend(loc="upper right", fontsize=8)
    ax.set(xlabel="x", ylabel="z", aspect="equal",
           title=f"steady Darcy seepage, fixed mound, dx = {sol.dx:g}")
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--geometry", required=True, help="JSON file with " + ", ".join(KEYS))
    ap.add_argument("--dx", type=float, default=0.25, help="grid spacing (geometry units)")
    ap.add_argument("--out", required=True, help="output .npz")
    ap.add_argument("--png", help="optional contour plot of h_t")
    a = ap.parse_args(argv)
    with open(a.geometry) as f:
        sol = solve(json.load(f), a.dx)
    g = sol.geometry
    uplift = sol.ht_at([[0.5 * (g["xc0"] + g["xc1"]), g["Hm"]]])[0]
    print(f"seepage_reference: {a.geometry}, dx = {a.dx:g}, grid {len(sol.x)} x {len(sol.z)}, "
          f"{int(sol.inside.sum())} mound cells; flux in (sea) {sol.flux_sea:.6g}, out (harbour) "
          f"{sol.flux_harbour:.6g} [K (h units)]; h_t at the caisson base centre {uplift:.4f}")
    np.savez(a.out, x=sol.x, z=sol.z, head=sol.head, ht=sol.ht, dx=sol.dx,
             flux_sea=sol.flux_sea, flux_harbour=sol.flux_harbour, geometry=json.dumps(g))
    if a.png:
        plot(sol, a.png)


if __name__ == "__main__":
    sys.exit(main())
