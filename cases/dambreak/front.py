"""Surge front of the dam break from the fluid output, and its error against Martin & Moyce.

    python3 front.py OUTPUT_DIR [a] [r0]      prints T, Z of the simulated front
Used by plot.py and tests/validation/test_dambreak.py.
"""
import csv
import pathlib
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))
import isph_output  # noqa: E402
from validation_data import validation_file  # noqa: E402

G = 9.81
DATA = validation_file("martin_moyce1952_surge_front.csv")


def measured():
    """{set name: (T array, Z array)} of the three digitisations."""
    sets = {}
    with open(DATA) as f:
        rows = [line for line in f if not line.startswith("#")]
    for row in csv.DictReader(rows):
        sets.setdefault(row["set"], ([], []))
        sets[row["set"]][0].append(float(row["T"]))
        sets[row["set"]][1].append(float(row["Z"]))
    return {k: (np.array(t), np.array(z)) for k, (t, z) in sets.items()}


def simulated_front(directory, a, r0):
    """(T, Z): the front is the largest x of a fluid particle plus half a spacing, among
    particles with at least one fluid neighbour within 2 r0 (a lone droplet ahead of the
    surge is not the front)."""
    T, Z = [], []
    for step, time, path in isph_output.list_steps(directory):
        d = isph_output.read_step(path)
        x = d["position"][d["kind"] == 0]
        order = np.argsort(-x[:, 0])
        front = None
        for i in order[:50]:
            dist = np.linalg.norm(x - x[i], axis=1)
            if np.count_nonzero(dist < 2 * r0) > 1:
                front = x[i, 0] + 0.5 * r0
                break
        if front is None:
            front = x[order[0], 0] + 0.5 * r0
        T.append(time * np.sqrt(2 * G / a))
        Z.append(front / a)
    return np.array(T), np.array(Z)


def front_error(T_sim, Z_sim, shift=0.0, window=(1.0, 3.0)):
    """Largest relative error |Z_sim(T) - Z_meas| / Z_meas over every measured point with T in
    the window, the simulated time shifted by `shift` (gate-release delay)."""
    worst = 0.0
    for _, (T, Z) in measured().items():
        keep = (T >= window[0]) & (T <= window[1])
        z_sim = np.interp(T[keep], T_sim + shift, Z_sim)
        worst = max(worst, float(np.max(np.abs(z_sim - Z[keep]) / Z[keep])))
    return worst


if __name__ == "__main__":
    a = float(sys.argv[2]) if len(sys.argv) > 2 else 0.1
    r0 = float(sys.argv[3]) if len(sys.argv) > 3 else a / 40
    T, Z = simulated_front(sys.argv[1], a, r0)
    for t, z in zip(T, Z):
        print(f"{t:.3f} {z:.4f}")
    print("max rel error 1<=T<=3:", front_error(T, Z))
