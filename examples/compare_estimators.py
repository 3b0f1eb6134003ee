#!/usr/bin/env python3
"""A user's estimator against the MHE and the EKF on 20 seeds, scored by longhaul's study.

    PYTHONPATH=build/python python3 examples/compare_estimators.py [--out DIR] [--duration S]

Runs the study in process: the built-in MHE (RTI, N = 70) and EKF, and window_least_squares.py
(a NumPy estimator of C_roll and CdAf, W known) called from Python with the same log, initial
values, truck, noise deviations and seed, scored identically (final error, NEES from the full
covariance, 2-sigma coverage, step time). Prints the summary table and draws DIR/compare.png
(and .pdf): the final error of each estimator on each seed with its 2-sigma bar.
"""
import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import longhaul  # noqa: E402
from window_least_squares import window_least_squares  # noqa: E402

UNITS = {"C_roll": "-", "CdAf": "m$^2$", "W": "m/s", "m": "kg"}


def spec(duration, seeds):
    return {
        "description": "a user estimator against the MHE and the EKF (examples/compare_estimators.py)",
        "estimate": ["C_roll", "CdAf"],
        "init": {"C_roll": 0.0072, "CdAf": 7.155},
        "data": {"constructed": {"kind": "rich", "duration": duration,
                                 "seeds": {"from": 1, "to": seeds}}},
        "estimators": [{"name": "mhe", "method": "mhe", "horizon": 70},
                       {"name": "ekf", "method": "ekf"}],
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="compare-output", help="folder for the figure")
    parser.add_argument("--duration", type=float, default=300.0, help="seconds of data per seed")
    parser.add_argument("--seeds", type=int, default=20, help="seeds 1..N")
    parser.add_argument("--threads", type=int, default=0, help="0: one per core")
    args = parser.parse_args()
    result = longhaul.study(spec(args.duration, args.seeds),
                            estimators={"wls": window_least_squares}, threads=args.threads)
    runs, summary = result.runs, result.summary
    names = result.estimate
    print("%-6s %6s %12s %12s %10s %10s %12s" % ("", "ok", "err C_roll", "err CdAf [m2]",
                                                 "NEES", "cover 2s", "step [us]"))
    for estimator, s in summary.estimators.items():
        print("%-6s %6d %12.3g %12.3g %10.3g %10.3g %12.3g" % (
            estimator, s.ok_runs, s.final_error.C_roll.mean, s.final_error.CdAf.mean,
            s.nees_last_third.mean, s.coverage_2sigma.mean, s.step_time_median_us.mean))
    failed = [e for e, s in summary.estimators.items() if s.ok_runs == 0]
    if failed:
        raise SystemExit("no successful run of " + ", ".join(failed))

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    os.makedirs(args.out, exist_ok=True)
    plt.rcParams.update({"font.size": 8, "figure.dpi": 150})
    figure, axes = plt.subplots(len(names), 1, figsize=(3.35, 1.6 * len(names) + 0.6),
                                sharex=True)
    estimators = list(summary.estimators.keys())
    markers = ["o", "s", "^", "D", "v"]
    for j, name in enumerate(names):
        ax = axes[j]
        for i, estimator in enumerate(estimators):
            rows = runs[(runs.estimator == estimator) & (runs.status == "ok")]
            seed = np.array([int(d.split("=")[1]) for d in rows.data]) + 0.25 * (i - 1)
            ax.errorbar(seed, rows["final_error_" + name], yerr=2 * rows["final_std_" + name],
                        fmt=markers[i % len(markers)], ms=3, lw=0.8, capsize=1.5,
                        label=estimator)
        ax.axhline(0.0, color="black", lw=0.6)
        ax.set_ylabel("final error %s [%s]" % (name, UNITS.get(name, "")))
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("seed (constructed rich data, %g s)" % args.duration)
    axes[0].legend(ncol=len(estimators), loc="upper center", bbox_to_anchor=(0.5, 1.35),
                   frameon=False)
    figure.tight_layout()
    for extension in ("png", "pdf"):
        figure.savefig(os.path.join(args.out, "compare." + extension))
    print("wrote", os.path.join(args.out, "compare.png"), "and compare.pdf")


if __name__ == "__main__":
    main()
