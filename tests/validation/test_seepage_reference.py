"""The steady-seepage reference solver (scripts/seepage_reference.py) of breakwater stage 1:
exact on a linear field, convergent to the conformal-mapping solution for flow under a flat
impermeable base, and conservative / bounded / grid-converged on the breakwater mound."""
import json
import math
import subprocess
import sys

import numpy as np
from scipy.integrate import quad

from conftest import ROOT

sys.path.insert(0, str(ROOT / "scripts"))
import seepage_reference as sr  # noqa: E402

GEOMETRY = ROOT / "cases" / "breakwater" / "geometry.json"


def test_rectangular_block_is_linear_in_x():
    # Vertical "slopes" (x0 = x1, x2 = x3), the caisson covers the whole crest: Dirichlet on the
    # left/right faces, no flow at top and bottom. Lengths not multiples of dx, so the cut faces
    # (theta = 0.7 on the right, 0.9 under the top) are exercised.
    W, T, hs, hh = 3.3, 2.1, 5.0, 3.0
    g = dict(x0=0.0, x1=0.0, x2=W, x3=W, Hm=T, xc0=0.0, xc1=W, h_sea=hs, h_harbour=hh)
    s = sr.solve(g, 0.25)
    exact = hs + (hh - hs) * s.x / W
    err = np.nanmax(np.abs(s.head - exact[None, :])) / (hs - hh)
    pts = np.array([[0.0, 1.0], [W, 0.3], [1.37, 2.1], [2.9, 0.0], [0.6, 1.11]])
    err_at = np.abs(s.head_at(pts) - (hs + (hh - hs) * pts[:, 0] / W)).max() / (hs - hh)
    wet = s.inside[:, 0].sum() * s.dx  # height of the mound rows: flux = wet * dH/dx exactly
    flux_err = abs(s.flux_sea / (wet * (hs - hh) / W) - 1)
    print(f"linear block: head error {err:.1e}, head_at error {err_at:.1e}, flux error "
          f"{flux_err:.1e} (relative)")
    # 1e-10: the scheme and the gradient reconstruction are exact for a linear field; what is
    # left is the round-off of a direct sparse solve on ~120 unknowns (~1e-14).
    assert err < 1e-10 and err_at < 1e-10 and flux_err < 1e-10
    assert s.head.shape == (9, 14) and s.inside.sum() == 8 * 13  # centres strictly inside


def test_forchheimer_block_carries_the_resistance_law_flux():
    # The block of the test above with g i = a U + b U^2 (Eq. (6)-(8)): the flow is still uniform,
    # so the head stays linear in x, and the flux is the wet height times the law's Darcy speed
    # U = (-a + sqrt(a^2 + 4 b g i)) / (2 b) at i = (hs - hh) / W. a, b of 0.5 cm spheres at
    # eps 0.476 in water (cgs), where b U^2 is ~6 x a U: the iteration is well away from linear.
    W, T, hs, hh = 3.3, 2.1, 5.0, 3.0
    g = dict(x0=0.0, x1=0.0, x2=W, x3=W, Hm=T, xc0=0.0, xc1=W, h_sea=hs, h_harbour=hh)
    a, b, grav = sr.forchheimer_coefficients(150.0, 1.75, 0.01, 1 - math.pi / 6, 0.5, 981.0)
    s = sr.solve(g, 0.25, (a, b, grav))
    i = (hs - hh) / W
    U = (-a + math.sqrt(a * a + 4 * b * grav * i)) / (2 * b)
    wet = s.inside[:, 0].sum() * s.dx
    err = np.nanmax(np.abs(s.head - (hs + (hh - hs) * s.x / W)[None, :])) / (hs - hh)
    flux_err = abs(s.flux_sea / (wet * U) - 1)
    print(f"Forchheimer block: U = {U:.4f}, b U / a = {b * U / a:.2f}, head error {err:.1e}, "
          f"flux error {flux_err:.1e}")
    assert b * U / a > 3
    # 1e-8: uniform conductivity makes the linear field exact; what is left is the Picard
    # iteration's stopping test (1e-10 of the head difference) and round-off.
    assert err < 1e-8 and flux_err < 1e-8
    assert abs(s.flux_sea - s.flux_harbour) < 1e-8 * s.flux_sea


def test_forchheimer_mound_is_conservative_and_differs_from_laplace():
    # On the breakwater mound the conductivity varies (fast under the caisson's edges), so the
    # head differs from Laplace's; the iteration converges and conserves the flux; with b -> 0
    # it is Laplace's solution scaled by K = g / a.
    g = json.loads(GEOMETRY.read_text())
    laplace = sr.solve(g, 0.5)
    a, b, grav = sr.forchheimer_coefficients(150.0, 1.75, 0.01, 1 - math.pi / 6, 0.5, 981.0)
    forch = sr.solve(g, 0.5, (a, b, grav))
    linear = sr.solve(g, 0.5, (a, 1e-12, grav))
    dh = g["h_sea"] - g["h_harbour"]
    diff = np.nanmax(np.abs(forch.head - laplace.head)) / dh
    print(f"Forchheimer mound: max |H - H_Laplace| = {diff:.3f} dh, flux {forch.flux_sea:.4g} "
          f"in / {forch.flux_harbour:.4g} out")
    assert abs(forch.flux_sea - forch.flux_harbour) < 1e-6 * forch.flux_sea
    assert diff > 0.005  # the non-linear law moves the head by more than the grid's error
    assert np.nanmax(np.abs(linear.head - laplace.head)) < 1e-6 * dh
    assert abs(linear.flux_sea / (laplace.flux_sea * grav / a) - 1) < 1e-6


def base_head_finite_depth(x, b, T):
    """h_t on a flat impermeable base |x| < b on a permeable layer of depth T with an
    impermeable bed, infinite in x, water level difference across the base (sea on the side
    x < -b, h_t = 1; harbour x > b, h_t = 0). zeta = exp(pi w / T) maps the layer onto a half
    plane with h = 1 on (0, a), no flow on (a, 1/a) (the base), h = 0 on (1/a, inf), no flow on
    (-inf, 0) (the bed), a = exp(-pi b / T); the Schwarz-Christoffel map
    W = int dzeta / sqrt(zeta (zeta - a)(zeta - 1/a)) takes it to a rectangle where h is linear
    across, so on the base h_t = 1 - I(zeta)/I(1/a) with I = int_a^zeta ds/sqrt(s(s-a)(1/a-s)),
    with s = cosh(e) - sinh(e) cos(phi), e = pi b/T: I = int_0^phi dphi/sqrt(s(phi)).
    T -> inf gives Harr's (1962) half-space result h_t = arccos(x/b)/pi."""
    e = math.pi * b / T
    f = lambda p: 1.0 / math.sqrt(math.cosh(e) - math.sinh(e) * math.cos(p))  # noqa: E731
    total = quad(f, 0.0, math.pi, epsabs=1e-14, epsrel=1e-13)[0]
    phi = np.arccos(np.clip((math.cosh(e) - np.exp(math.pi * np.asarray(x) / T)) / math.sinh(e),
                            -1.0, 1.0))
    return np.array([1.0 - quad(f, 0.0, p, epsabs=1e-14, epsrel=1e-13)[0] / total for p in phi])


def end_face_deviation(b, T, L):
    """1 - h_t of the infinite layer at the bed under x = -L (zeta = -exp(-pi L/T)): the largest
    deviation from h_sea on the end face x = -L (the head falls with depth there)."""
    a = math.exp(-math.pi * b / T)
    g = lambda u: 2.0 / math.sqrt((a + u * u) * (1 / a + u * u))  # noqa: E731, s = -u^2
    total = quad(g, 0.0, math.inf, epsabs=1e-14)[0]  # = I(1/a): the rectangle's height
    return quad(g, 0.0, math.exp(-math.pi * L / (2 * T)), epsabs=1e-16)[0] / total


def test_flow_under_flat_base_converges_to_conformal_solution():
    xs = np.linspace(-0.99, 0.99, 23)
    limit = np.abs(base_head_finite_depth(xs, 1.0, 1e3) - np.arccos(xs) / np.pi).max()
    # 1e-5: the depth correction to Harr's half-space formula is O((pi b / T)^2) = 1e-5 here.
    assert limit < 1e-5, "the finite-depth formula must tend to h_t = arccos(x/b)/pi"
    # Layer of depth T = b; the truncated domain |x| < L = b + 6T has h = h_sea / h_harbour on
    # its end faces, where the infinite-layer head differs by at most delta (exponential decay
    # exp(-pi |x|/2T)); by the maximum principle the truncation error is below delta everywhere.
    b, T = 1.0, 1.0
    L = b + 6 * T
    delta = end_face_deviation(b, T, L)
    g = dict(x0=-L, x1=-L, x2=L, x3=L, Hm=T, xc0=-b, xc1=b, h_sea=3.0, h_harbour=2.0)
    rows = []
    for n in (8, 16, 32, 64, 128):
        s = sr.solve(g, b / n)
        xb = s.x[np.abs(s.x) < b]
        err = s.ht_at(np.c_[xb, np.full_like(xb, T)]) - base_head_finite_depth(xb, b, T)
        rows.append((s.dx, np.sqrt(np.mean(err ** 2)), np.abs(err[np.abs(xb) <= b / 2]).max()))
    print(f"\nflat base b = {b:g} on a layer T = {T:g}, domain |x| < {L:g}: truncation "
          f"delta = {delta:.1e}; h_t error on the base")
    print("   dx/b     rms     order  max|x|<b/2  order")
    for j, (dx, rms, mid) in enumerate(rows):
        o = [math.log2(rows[j - 1][c] / r) if j else math.nan for c, r in ((1, rms), (2, mid))]
        print(f"  {dx:7.5f}  {rms:.3e}  {o[0]:5.2f}  {mid:.3e}   {o[1]:5.2f}")
    # The domain is large enough: its truncation error is far below the discretisation error.
    assert delta < 1e-4
    rms, mid = np.array([r[1] for r in rows]), np.array([r[2] for r in rows])
    assert np.all(np.diff(rms) < 0) and np.all(np.diff(mid) < 0)
    # 0.75: the r^(1/2) head field at the caisson edges (no flow / Dirichlet switch) limits the
    # 5-point scheme to first order (~0.9-1.0 observed); an inconsistent scheme would give ~0.
    assert math.log2(rms[-2] / rms[-1]) > 0.75 and math.log2(mid[-2] / mid[-1]) > 0.75
    # 2e-3 rms, 1e-3 over the middle half (fractions of the head difference): ten times finer
    # than the percent-level agreement asked of ISPH's piezo head, at dx = b/128.
    assert rms[-1] < 2e-3 and mid[-1] < 1e-3


def test_breakwater_mound_bounded_conservative_converged():
    g = json.loads(GEOMETRY.read_text())
    x_mid = 0.5 * (g["xc0"] + g["xc1"])
    probes = np.array([[x_mid, g["Hm"]], [x_mid, 0.5 * g["Hm"]]])  # caisson base, mid-depth
    sols = [sr.solve(g, dx) for dx in (0.25, 0.125)]
    s = sols[0]
    # 1e-12: the discrete maximum principle holds exactly (M-matrix, boundary values 0 and 1);
    # only the solve's round-off can step outside.
    assert np.nanmin(s.ht) > -1e-12 and np.nanmax(s.ht) < 1 + 1e-12
    z = np.linspace(0.2, g["Hm"] - 0.2, 25)
    sea_slope = np.c_[g["x0"] + (g["x1"] - g["x0"]) * z / g["Hm"], z]
    harbour_slope = np.c_[g["x3"] - (g["x3"] - g["x2"]) * z / g["Hm"], z]
    sea_crest = np.c_[np.linspace(g["x1"], g["xc0"] - 2 * s.dx, 8), np.full(8, g["Hm"])]
    harbour_crest = np.c_[np.linspace(g["xc1"] + 2 * s.dx, g["x2"], 8), np.full(8, g["Hm"])]
    dev_sea = np.abs(s.ht_at(np.r_[sea_slope, sea_crest]) - 1).max()
    dev_harbour = np.abs(s.ht_at(np.r_[harbour_slope, harbour_crest])).max()
    imbalance = abs(s.flux_sea - s.flux_harbour) / s.flux_sea
    coarse, fine = sols[0].ht_at(probes), sols[1].ht_at(probes)
    change = np.abs(fine / coarse - 1)
    print(f"\nbreakwater dx = {s.dx:g}: h_t in [{np.nanmin(s.ht):.2e}, {np.nanmax(s.ht):.8f}], "
          f"|h_t - 1| on the sea surface <= {dev_sea:.1e}, |h_t| on the harbour surface <= "
          f"{dev_harbour:.1e}; flux in {s.flux_sea:.6f}, out {s.flux_harbour:.6f}, imbalance "
          f"{imbalance:.1e}\n  h_t under the caisson centre (base, mid-depth): dx = 0.25 "
          f"{coarse.round(5)}, dx = 0.125 {fine.round(5)}, change {change.max():.1e}")
    # 1e-2: head_at extrapolates linearly over <= dx/2, an O(dx^2 H'') error; at >= 2 dx from the
    # r^(1/2) corner fields of the caisson edges that is a few 1e-3 at dx = 0.25.
    assert dev_sea < 1e-2 and dev_harbour < 1e-2
    # 1e-8: interior face fluxes cancel in pairs, so in - out is the residual of the direct solve.
    assert imbalance < 1e-8
    # 1 %: the brief's grid-convergence bound for the h_t under the caisson centre.
    assert change.max() < 0.01
    # the seepage goes from sea to harbour, and the uplift is between the two levels
    assert s.flux_sea > 0 and 0.2 < coarse[0] < 0.8


def test_cli_writes_field_and_plot(tmp_path):
    out, png = tmp_path / "seepage.npz", tmp_path / "seepage.png"
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "seepage_reference.py"),
                           "--geometry", str(GEOMETRY), "--dx", "0.5", "--out", str(out),
                           "--png", str(png)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    data = np.load(out)
    assert data["head"].shape == (len(data["z"]), len(data["x"])) == data["ht"].shape
    assert json.loads(str(data["geometry"]))["h_sea"] == json.loads(GEOMETRY.read_text())["h_sea"]
    assert png.stat().st_size > 10000
