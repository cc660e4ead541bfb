"""Plot the dam-break surge front of each output folder against Martin & Moyce (1952).

    python3 plot.py [OUT_DIR ...]      (default: every out_res* folder here) -> front.png
Prints the error of each resolution with the gate-release shift used by the tests.
"""
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import front  # noqa: E402

SHIFT = 0.2  # gate-release time shift in T, the same at every resolution (see README)


def main(dirs):
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for name, (T, Z) in front.measured().items():
        ax.plot(T, Z, "o", mfc="none", label=f"Martin & Moyce ({name})")
    for d in dirs:
        res = int(str(d.name).split("res")[-1]) if "res" in d.name else 40
        T, Z = front.simulated_front(d, 0.1, 0.1 / res)
        err = front.front_error(T, Z, shift=SHIFT)
        print(f"{d.name}: a/r0 = {res}, max error for 1 <= T <= 3 (shift {SHIFT}) = {err:.3f}")
        ax.plot(T + SHIFT, Z, "-", label=f"ISPH a/r0 = {res} (T + {SHIFT}), err {100 * err:.1f} %")
    ax.axvspan(1, 3, color="0.92", zorder=0)
    ax.set_xlabel("T = t sqrt(2g/a)")
    ax.set_ylabel("Z = x_front / a")
    ax.set_xlim(0, 4)
    ax.set_ylim(0.8, 5)
    ax.legend(fontsize=7)
    ax.set_title("Dam break H/a = 2: surge front")
    out = pathlib.Path(dirs[0]).resolve().parent / "front.png" if dirs else pathlib.Path("front.png")
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    print("wrote", out)


if __name__ == "__main__":
    here = pathlib.Path(__file__).resolve().parent
    args = [pathlib.Path(a) for a in sys.argv[1:]]
    main(args or sorted(p for p in pathlib.Path(".").glob("out_res*") if p.is_dir()))
