"""Sensor-2 pressure of the Lobovsky dam break: the run's thermo against the measured bands.

    python3 sensor.py LOGFILE       prints the first impact peak and the band it must lie in
Used by plot.py and tests/validation/test_lobovsky.py.
"""
import pathlib
import sys

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))
from thermo import read_thermo  # noqa: E402
from validation_data import validation_file  # noqa: E402

DATA = validation_file("lobovsky2014_sensor2_percentiles.csv")
WINDOW = (2.0, 3.2)  # t* window of the first impact


def measured():
    """t*, 2.5 %, median, 97.5 % of p/(rho g H)."""
    rows = [line for line in open(DATA) if not line.startswith("#")][1:]
    return np.array([[float(x) for x in r.split(",")] for r in rows]).T


def simulated(log):
    thermo = read_thermo(log)
    return thermo["ts"], thermo["ps"]


def first_peak(t, p):
    inside = (t >= WINDOW[0]) & (t <= WINDOW[1])
    i = int(np.argmax(np.where(inside, p, -np.inf)))
    return float(t[i]), float(p[i])


def band():
    """(t* range, p range) of the measured first peak: the times at which the 2.5 % and the
    97.5 % curves peak, and the peak values of the two curves."""
    t, lo, med, hi = measured()
    inside = (t >= WINDOW[0]) & (t <= WINDOW[1])
    t_lo, p_lo = first_peak(t, lo)
    t_hi, p_hi = first_peak(t, hi)
    return (min(t_lo, t_hi), max(t_lo, t_hi)), (p_lo, p_hi), first_peak(t, med)


if __name__ == "__main__":
    t, p = simulated(sys.argv[1])
    print("simulated first peak (t*, p*):", first_peak(t, p))
    (t0, t1), (p0, p1), median = band()
    print(f"measured: median peak {median}, peak times {t0:.3f}-{t1:.3f}, peak values {p0:.3f}-{p1:.3f}")
