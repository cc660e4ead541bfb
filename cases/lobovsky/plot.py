"""Sensor-2 pressure against the measured bands: python3 plot.py [LOGFILE] -> sensor2.png"""
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import sensor  # noqa: E402


def main(log):
    t, lo, med, hi = sensor.measured()
    ts, ps = sensor.simulated(log)
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.fill_between(t, lo, hi, color="0.8", label="experiments 2.5-97.5 %")
    ax.plot(t, med, "k-", lw=1, label="experiments median")
    ax.plot(ts, ps, "r-", lw=0.8, label="ISPH")
    ax.set_xlim(1.5, 7)
    ax.set_ylim(-0.5, 4)
    ax.set_xlabel("t sqrt(g/H)")
    ax.set_ylabel("p / (rho g H)")
    ax.legend(fontsize=8)
    out = pathlib.Path(log).resolve().parent / "sensor2.png"
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    print("wrote", out)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "log.lobovsky")
