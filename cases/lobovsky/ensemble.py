"""The Lobovsky impact as an ensemble of draws, compared with the repeated experiments.

    python3 ensemble.py [--res 60] [--draws 17] [--spread 0.1] [--jobs 2] [--dir ensemble]
                        [--plot ensemble.png] [--json ensemble.json]
    python3 ensemble.py --dir ensemble --no-run [--plot ensemble.png]    # read the runs again

The measured bands (shared/validation/lobovsky2014_sensor2_percentiles.csv) are percentiles
taken at each instant over repeated experiments: statistics of an ensemble, in which the first
contact of the front scatters from run to run. A single run is one draw, and its first contact
gives a one-step spike whose size depends on the draw (p* 4-34 over the draws at H/r0 = 60): the
incompressible impulse of the few leading particles stopped in one step, p ~ rho dv r0 / dt.
The draws here are the same case at dt x (1 - spread) .. (1 + spread), evenly spaced: a breaking
front is chaotic, so each is a new draw of where the particles are at the impact
(scripts/robustness). At each instant the median over the draws still running is compared
with the measured median, and the first peak of that median curve with the band of
sensor.band(). A draw that stops early (a jet tip leaving the raised top) counts until it stops;
instants with fewer than half of the draws running are left out.
"""
import argparse
import concurrent.futures
import json
import pathlib
import sys

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path[:0] = [str(HERE), str(ROOT / "tests")]
import sensor  # noqa: E402

DECK = HERE / "in.lobovsky"
# The deck's settings for the draws: the open top raised to 1.2 m (4 H) so that the run-up jet
# stays in the box past the first peak (the sensor, 15 mm above the bed, does not see the top).
SETTINGS = {"Ht": 1.2, "t_star": 3.2}
DT_R0 = 0.1  # the deck's dt / r0 (s/m)


def factors(draws, spread):
    return [float(f) for f in np.linspace(1.0 - spread, 1.0 + spread, draws)]


def run_draw(res, factor, folder):
    from conftest import ISPHDEM, run_script
    cwd = folder / f"dt_x{factor:.4f}"
    cwd.mkdir(parents=True, exist_ok=True)
    variables = dict(SETTINGS, res=res, dt_r0=f"{DT_R0 * factor:.6g}", out="out")
    proc = run_script(ISPHDEM, DECK, cwd, variables=variables, timeout=None, check=False)
    print(f"ensemble: dt x {factor:.4f} {'finished' if proc.returncode == 0 else 'stopped early'}",
          flush=True)
    return cwd / "log.run"


def run_draws(res, draw_factors, folder, jobs):
    """The draws side by side, `jobs` at a time; their logs in the order of the factors."""
    with concurrent.futures.ThreadPoolExecutor(max_workers=jobs) as pool:
        return list(pool.map(lambda f: run_draw(res, f, folder), draw_factors))


def read(logs):
    """Each draw's sensor history (t*, p*), read once from its log."""
    return [sensor.simulated(log) for log in logs]


def median_curve(draws):
    """(t*, median p* over the draws running at each instant, draws running, the draws on the
    grid) on the measured t* grid inside sensor.WINDOW; the median is nan where fewer than half
    of the draws run."""
    t_grid = sensor.measured()[0]
    t_grid = t_grid[(t_grid >= sensor.WINDOW[0]) & (t_grid <= sensor.WINDOW[1])]
    curves = np.array([np.where(t_grid <= t[-1], np.interp(t_grid, t, p), np.nan) for t, p in draws])
    running = np.sum(~np.isnan(curves), axis=0)
    median = np.full(t_grid.shape, np.nan)
    enough = running >= 0.5 * len(draws)
    median[enough] = np.nanmedian(curves[:, enough], axis=0)
    return t_grid, median, running, curves


def compare(draws):
    """The median curve's first peak against the measured band, as a dict (draws: read())."""
    t, median, _, _ = median_curve(draws)
    valid = ~np.isnan(median)
    t_peak, p_peak = sensor.first_peak(t[valid], median[valid])
    _, (p_lo, p_hi), (t_med, p_med) = sensor.band()
    return {"draws": len(draws), "median_first_peak_t_star": t_peak, "median_first_peak_p_star": p_peak,
            "measured_median_peak": [t_med, p_med], "measured_peak_values": [p_lo, p_hi],
            "covered_until_t_star": float(t[valid][-1]),
            "single_draw_first_peaks_p_star": [sensor.first_peak(t, p)[1] for t, p in draws]}


def plot(draws, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    t, median, _, curves = median_curve(draws)
    tm, lo, med, hi = sensor.measured()
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.fill_between(tm, lo, hi, color="tab:blue", alpha=0.25, label="measured 2.5-97.5 %")
    ax.plot(tm, med, color="tab:blue", label="measured median")
    for c in curves:
        ax.plot(t, c, color="0.6", lw=0.5)
    ax.plot(t, median, color="tab:red", lw=2, label=f"median of {len(draws)} draws")
    ax.set(xlim=sensor.WINDOW, ylim=(-0.5, 6), xlabel="t sqrt(g/H)", ylabel="p / (rho g H)",
           title="Lobovsky sensor 2: draws (grey, clipped at 6) and their median")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--res", type=int, default=60, help="H / r0 (a multiple of 30)")
    ap.add_argument("--draws", type=int, default=17)
    ap.add_argument("--spread", type=float, default=0.1, help="dt factors from 1 - spread to 1 + spread")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--dir", default="ensemble", help="folder of the draws")
    ap.add_argument("--no-run", action="store_true", help="read the draws in --dir only")
    ap.add_argument("--plot", help="PNG of the draws, their median and the measured band")
    ap.add_argument("--json", help="write the comparison here")
    args = ap.parse_args()
    folder = pathlib.Path(args.dir)
    if args.no_run:
        logs = sorted(folder.glob("dt_x*/log.run"))
        if not logs:
            sys.exit(f"ensemble.py: no draws (dt_x*/log.run) in {folder}")
    else:
        logs = run_draws(args.res, factors(args.draws, args.spread), folder, args.jobs)
    draws = read(logs)
    result = compare(draws)
    print(json.dumps(result, indent=1))
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(result, indent=1) + "\n")
    if args.plot:
        plot(draws, args.plot)


if __name__ == "__main__":
    main()
