"""Plots of a row-unit passage (thesis chapter 8, in the style of Fig. 8.1 and 8.3).

Reads the CSV the lab writes (one row per communication step, the columns of
``maizedem_lab::experiment::ru::driver::OUTPUTS``; docs/row_unit.md):

    RU_SPEC='RU?gap=0.2' RU_T=1.2e-3 RU_CSV=/tmp/ru.csv \
        cargo test --release -p maizedem-lab --test row_unit passage -- --ignored --nocapture
    python3 -m maizedem.row_unit_plots /tmp/ru.csv --out out/row_unit

and draws (a) the torque on each stalk roller against the roller's revolutions since the
start of the passage (Fig. 8.1(a)) with the thesis's figures as reference lines (peak at the
first contact ≈ 180 N·m, steady-state peaks 40–70 N·m, mean 23.3 N·m), (b) the chopper
torque against its revolutions (Fig. 8.1(c), mean 11.8 N·m) and (c) the force on the ear and
its speed against time (Fig. 8.3, detachment ≈ 489.4 N). No physics here: only the lab's
outputs are drawn.
"""

import argparse
import csv
import math
import pathlib

# Thesis chapter 8 (reference lines, not fitted).
ROLLER_FIRST_PEAK = 180.0  # N·m, "approx. 180 Nm" at the first contact
ROLLER_STEADY_PEAKS = (40.0, 70.0)  # N·m
ROLLER_MEAN = 23.3  # N·m
CHOPPER_MEAN = 11.8  # N·m
DETACHMENT_FORCE = 489.4  # N


def read(path):
    """Columns of the CSV as lists of floats, by name."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    head, body = rows[0], rows[1:]
    return {name: [float(r[k]) for r in body] for k, name in enumerate(head)}


def revolutions(time, rpm):
    """Revolutions since the first sample at a constant speed (rpm)."""
    t0 = time[0]
    return [(t - t0) * rpm / 60.0 for t in time]


def summary(c):
    """The figures chapter 8 reports, from the run."""
    out = {}
    for side in ("left", "right"):
        tau = c[f"roller_{side}_torque"]
        out[f"roller_{side}_peak"] = max(tau)
        out[f"roller_{side}_mean"] = sum(tau) / len(tau)
    tau = c["chopper_torque"]
    out["chopper_mean"] = sum(tau) / len(tau)
    detached = [k for k, d in enumerate(c["detached"]) if d > 0.5]
    attached = c["ear_force"][: detached[0]] if detached else c["ear_force"]
    out["ear_force_peak_attached"] = max(attached) if attached else math.nan
    out["detachment_time"] = c["detachment_time"][-1]
    out["simulated_s"] = c["time"][-1] - c["time"][0]
    return out


def plot(c, out, roller_rpm=400.0, chopper_rpm=3500.0):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = pathlib.Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    t = c["time"]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    rev = revolutions(t, roller_rpm)
    ax[0].plot(rev, c["roller_left_torque"], label="left roller")
    ax[0].plot(rev, c["roller_right_torque"], label="right roller")
    ax[0].axhline(ROLLER_FIRST_PEAK, ls=":", c="k", lw=0.8, label="thesis: first-contact peak ≈ 180 N·m")
    ax[0].axhspan(*ROLLER_STEADY_PEAKS, color="0.9", label="thesis: steady peaks 40–70 N·m")
    ax[0].axhline(ROLLER_MEAN, ls="--", c="k", lw=0.8, label="thesis: mean 23.3 N·m")
    ax[0].set_xlabel("stalk roller rotation (revolutions)")
    ax[0].set_ylabel("torque on the roller axle (N·m)")
    ax[0].legend(fontsize=7)
    ax[0].set_title("(a) stalk rollers (cf. Fig. 8.1(a))")
    ax[1].plot(revolutions(t, chopper_rpm), c["chopper_torque"], c="C2", label="chopper")
    ax[1].axhline(CHOPPER_MEAN, ls="--", c="k", lw=0.8, label="thesis: mean 11.8 N·m")
    ax[1].set_xlabel("chopping blade rotation (revolutions)")
    ax[1].set_ylabel("torque on the blade axis (N·m)")
    ax[1].legend(fontsize=7)
    ax[1].set_title("(c) chopping blade (cf. Fig. 8.1(c))")
    fig.tight_layout()
    fig.savefig(out.with_name(out.name + "_torques.png"), dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    ax[0].plot(t, c["ear_force"], c="C3")
    ax[0].axhline(DETACHMENT_FORCE, ls="--", c="k", lw=0.8, label="thesis: detachment 489.4 N")
    ax[0].set_xlabel("time (s)")
    ax[0].set_ylabel("external force on the ear (N)")
    ax[0].legend(fontsize=7)
    ax[0].set_title("(a) force on the ear (cf. Fig. 8.3(a))")
    ax[1].semilogy(t, [max(v, 1e-9) for v in c["ear_speed"]], c="C4")
    ax[1].set_xlabel("time (s)")
    ax[1].set_ylabel("ear speed (m/s)")
    ax[1].set_title("(b) ear speed (cf. Fig. 8.3(b))")
    fig.tight_layout()
    fig.savefig(out.with_name(out.name + "_ear.png"), dpi=120)
    plt.close(fig)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("csv", help="CSV of a passage (lab row_unit passage test)")
    p.add_argument("--out", default="out/row_unit", help="stem of the PNG files")
    p.add_argument("--roller-rpm", type=float, default=400.0)
    p.add_argument("--chopper-rpm", type=float, default=3500.0)
    a = p.parse_args(argv)
    c = read(a.csv)
    for k, v in summary(c).items():
        print(f"{k} = {v:.4g}")
    plot(c, a.out, a.roller_rpm, a.chopper_rpm)


if __name__ == "__main__":
    main()
