#!/usr/bin/env python3
"""The overhead of calling an estimator from Python (issue 23: <= 5 % of the estimator's own
time on a 600 s log), measured against its baseline in the same run: the estimator's own wall
time: the wall time of the library call RunEstimator, measured around it in the binding (summary
run_time_us; total_time_us is the estimator's own timer, which for the batch leaves out building
the result and freeing its solver).

    PYTHONPATH=build/python /usr/bin/python3 benchmarks/bench_python_estimate.py [--repetitions 21]

Per method: the median over the repetitions of (wall time of longhaul.estimate) and of
total_time_us, and the median of their per-call difference (the overhead: argument checks, the
config, the GIL hand-over, the result arrays K x (n + n + n^2), the summary dict) as a share of
the estimator's time. The log is a Log (read_log/construct: no copy) and, separately, a dict of
arrays (copied and checked once).
"""
import argparse
import statistics
import time

import longhaul

METHODS = {"ekf": {}, "rls": {}, "ukf": {}, "mhe": {"horizon": 70}, "batch": {}}


def measure(log, method, options, repetitions):
    walls, owns = [], []
    for _ in range(repetitions):
        begin = time.perf_counter()
        r = longhaul.estimate(log, method, estimate=["C_roll", "CdAf", "W"],
                              init={"C_roll": 0.0072, "CdAf": 7.155, "W": 2.5}, **options)
        walls.append((time.perf_counter() - begin) * 1e6)
        owns.append(r.summary.run_time_us)
    overheads = [w - o for w, o in zip(walls, owns)]
    return statistics.median(walls), statistics.median(owns), statistics.median(overheads)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repetitions", type=int, default=21)
    parser.add_argument("--duration", type=float, default=600.0)
    args = parser.parse_args()
    log = longhaul.construct(kind="rich", duration=args.duration, seed=1)
    arrays = {k: log[k].copy() for k in ["t", "s", "v", "tau", "theta"]}
    print("%-6s %-6s %12s %12s %12s %8s" % ("method", "log", "call [us]", "own [us]",
                                           "overhead", "share"))
    for method, options in METHODS.items():
        for label, given in [("Log", log), ("dict", arrays)]:
            wall, own, overhead = measure(given, method, options, args.repetitions)
            print("%-6s %-6s %12.0f %12.0f %12.0f %7.2f%%" % (method, label, wall, own, overhead,
                                                            100.0 * overhead / own))


if __name__ == "__main__":
    main()
