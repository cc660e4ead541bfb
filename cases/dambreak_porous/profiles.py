"""Free-surface profiles of the porous dam break against Liu et al. (1999).

    python3 profiles.py OUTPUT_DIR [r0]     prints the RMS error of each of the 12 times
Used by plot.py and tests/validation/test_dambreak_porous.py.
"""
import csv
import pathlib
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))
import isph_output  # noqa: E402
from validation_data import validation_file  # noqa: E402

DATA = validation_file("liu1999_porous_dambreak_h024_profiles.csv")
CM = 100.0  # the case runs in cgs; the data are in m


def measured():
    """{t: (x, eta)} in cm, 12 snapshots."""
    rows = [line for line in open(DATA) if not line.startswith("#")]
    out = {}
    for row in csv.DictReader(rows):
        t = round(float(row["t_s"]), 1)
        out.setdefault(t, ([], []))
        out[t][0].append(float(row["x_m"]) * CM)
        out[t][1].append(float(row["eta_m"]) * CM)
    return {t: (np.array(x), np.array(e)) for t, (x, e) in sorted(out.items())}


def surface(positions, x, r0):
    """Free-surface height at each x: the highest fluid particle within r0 of x that has a
    fluid neighbour within 2 r0 (a lone droplet is not the surface), plus half a spacing."""
    eta = np.full(len(x), np.nan)
    for k, xk in enumerate(x):
        near = positions[np.abs(positions[:, 0] - xk) <= r0]
        for p in near[np.argsort(-near[:, 1])]:
            if np.count_nonzero(np.linalg.norm(positions[:, :2] - p[:2], axis=1) < 2 * r0) > 1:
                eta[k] = p[1] + 0.5 * r0
                break
    return eta


def errors(directory, r0=0.4):
    """{t: RMS of eta_sim - eta_measured over the measured points} at the 12 times."""
    data = measured()
    steps = isph_output.list_steps(directory)
    result = {}
    for t, (x, eta) in data.items():
        step = min(steps, key=lambda s: abs(s[1] - t))
        if abs(step[1] - t) > 1e-6 + 0.01:
            continue
        d = isph_output.read_step(step[2])
        sim = surface(d["position"][d["kind"] == 0], x, r0)
        result[t] = float(np.sqrt(np.nanmean((sim - eta) ** 2)))
    return result


if __name__ == "__main__":
    r0 = float(sys.argv[2]) if len(sys.argv) > 2 else 0.4
    for t, e in errors(sys.argv[1], r0).items():
        print(f"t = {t:.1f} s: RMS {e:.2f} cm")
