"""longhaul: truck speed and torque prediction and the identification behind it, from Python.

The library itself (C++, pybind11): every function below calls it, with the options of the
command of the same name (docs/cli.md) as keywords, and raises InputError (bad data: the message
names file, line and column) or OptionError (a bad option), both ValueError, with the one-line
message the command line prints; a failed computation raises RuntimeError.

    import longhaul
    log = longhaul.construct(kind="rich", duration=600, seed=1)
    r = longhaul.estimate(log, "ekf", estimate=["C_roll", "CdAf"])
    r.estimates[-1], r.covariance[-1]          # (n,), (n, n)
    study = longhaul.study(spec, estimators={"mine": my_estimator})
    study.runs                                  # pandas DataFrame: the rows of runs.csv

Results are Result objects: dicts whose keys are also attributes (as scipy's OptimizeResult).
"""
import io
import json
import os

from ._longhaul import (  # noqa: F401  (the module's public names)
    DriverFile,
    InputError,
    Log,
    OptionError,
    Road,
    Truck,
    construct,
    default_truck,
    format_driver_file,
    format_log,
    format_road,
    format_truck,
    parse_driver_file,
    parse_log,
    parse_road,
    parse_truck,
    read_driver_file,
    read_log,
    read_road,
    read_truck,
    write_driver_file,
    write_log,
    write_road,
    write_truck,
)
from . import _longhaul

__all__ = [
    "DriverFile", "InputError", "Log", "OptionError", "Result", "Road", "Truck", "construct",
    "default_truck", "estimate", "evaluate", "fit_predictor", "format_driver_file", "format_log",
    "format_road", "format_truck", "parse_driver_file", "parse_log", "parse_road", "parse_truck",
    "predict", "read_driver_file", "read_log", "read_road", "read_truck", "simulate", "study",
    "uncertainty", "write_driver_file", "write_log", "write_road", "write_truck",
]


class Result(dict):
    """A result: a dict whose keys are also attributes (r.estimates is r["estimates"])."""

    def __getattr__(self, name):
        try:
            return self[name]
        except KeyError:
            raise AttributeError(name) from None

    def __dir__(self):
        return list(self.keys())

    def __repr__(self):
        return "Result(" + ", ".join(sorted(self.keys())) + ")"


def _wrap(value):
    if isinstance(value, dict) and not isinstance(value, Result):
        return Result({k: _wrap(v) for k, v in value.items()})
    return value


def estimate(log, method="mhe", estimate=("C_roll", "CdAf", "W"), init=None, sigma=None,
             arrival_weight=None, truck=None, **options):
    """One estimator over a whole log: method "mhe" (RTI/SQP/Ceres/Ipopt, Section 3.2) or a
    baseline ("ekf", "ukf", "rls", "batch"; estimation/baseline_estimators.h), as
    `longhaul estimate` and as a study spec names it.

    log: a Log, a path, a dict of arrays or a DataFrame with t,s,v,tau,theta.
    estimate: the parameters (any subset of the names --estimate takes, in output order).
    init: {name: value}, the initial values and prior means (default: the truck's).
    sigma: {s, v, tau, theta}, the noise deviations (default Table 6.3).
    arrival_weight: q_A, a number or {name: value} (default 0.5).
    truck: None (Table 6.1), a Truck, a path or a dict.
    options: the study spec's options of the method: mhe: solver, kkt, horizon, iterations,
      arrival, random_walk; ekf/ukf: random_walk, alpha, beta, kappa; rls: window, forgetting;
      batch: solver, kkt.

    Returns a Result with, per output sample k (K rows, n = len(estimate)):
      names (n), t (K) [s], estimates (K, n), std (K, n), covariance (K, n, n) (the full
      covariance the estimator reports, NaN where unavailable), failed (K) bool, step_time_us (K),
      and summary: the keys of `longhaul estimate --summary` (estimates, std, covariance
      {cov_<a>_<b>}, steps, failed_steps, step_time_us {median, p90, max}, total_time_us, ...).
    """
    return _wrap(_longhaul._estimate(log, method, list(estimate) if not isinstance(estimate, str)
                                     else estimate, init, sigma, arrival_weight, truck, options))


def study(spec, estimators=None, threads=0, seeds=None, select=None, base=None):
    """A study (`longhaul study`): every estimator of the spec over every data set, scored against
    the truth (estimation/study.h, docs/formats.md "Study spec").

    spec: a dict (the spec's JSON object) or a path to a spec file. Relative paths in a dict are
      taken from `base` (default: the current folder), in a file from the file's folder.
    estimators: {name: callable}: estimators in Python, run in process and scored exactly as the
      built-in ones. Each is called once per data set as
        callable(log, estimate=[names], init={name: value}, truck=Truck, sigma={s, v, tau, theta},
                 seed=int or None)
      with log a dict of float64 arrays t, s, v, tau, theta (and the log's other columns, without
      the truth: no *_true column), and returns a dict (or an object) with t (K,), estimates
      (K, n) in the order of `estimate`, and covariance (K, n, n) (or std (K, n): then the
      covariance is diag(std^2)). An exception or a malformed result makes that run an `error`
      row with the message; the study goes on.
    threads: worker threads (0: one per core); Python estimators hold the GIL while they run.
    seeds: (A, B) overrides the spec's seeds with A..B (constructed data).
    select: a list of the spec's estimator names to run (the Python estimators always run).

    Returns a Result: runs (pandas DataFrame, the rows and columns of runs.csv), summary (the
    object of summary.json), stderr ({run: text}: a command's stderr, a Python traceback).
    """
    import pandas

    if isinstance(spec, dict):
        text = json.dumps(spec, indent=1, allow_nan=False)
        folder = os.fspath(base) if base is not None else os.getcwd()
        source = os.path.join(folder, "<study spec dict>")
    elif isinstance(spec, (str, os.PathLike)):
        with open(spec, encoding="utf-8") as f:
            text = f.read()
        source = os.fspath(spec)
    else:
        raise TypeError("spec: expected a dict (the spec's JSON object) or a path, not "
                        + type(spec).__name__)
    if estimators is not None and not isinstance(estimators, dict):
        raise TypeError("estimators: expected {name: callable}")
    out = _longhaul._study(text, source, dict(estimators or {}), int(threads),
                           None if seeds is None else (int(seeds[0]), int(seeds[1])),
                           None if select is None else list(select))
    text = out["runs_csv"]
    columns = text.split("\n", 1)[0].split(",")
    names = ["estimator", "data", "status", "message"]  # text: a name may be "nan"
    runs = pandas.read_csv(io.StringIO(text), keep_default_na=False,
                           na_values={c: ["nan"] for c in columns if c not in names},
                           dtype={c: str for c in names}, float_precision="round_trip")
    return Result(runs=runs, summary=_wrap(out["summary"]), stderr=out["stderr"],
                  estimate=out["estimate"])


def simulate(road=None, truck=None, seed=1, dt=0.1, noise=True, initial_speed=0.0):
    """The reference plant's drive on a road (`longhaul simulate`): engine, 12-speed AMT, cruise
    control; a log with Table 6.3 noise (noise=False: none), the truth, gear and engine speed.
    road: None (the embedded default road), a Road, a path or a dict; truck: None, a Truck, a
    path or a dict (its powertrain, or the VECTO 40 t one). Returns a Result: log (a Log) and
    summary (duration_s, distance_m, shifts, stops, energy_J {...}, wall_time_s).
    """
    return _wrap(_longhaul._simulate(road, truck, seed, dt, noise, initial_speed))


def predict(road, v0, s0=None, I0=None, p0=None, horizon=3000.0, ds=1.0, driver=None,
            driver_file=None, truck=None, integrator="thesis", speed_floor=1.0, gear=0,
            **driver_parameters):
    """A prediction over the road ahead (`longhaul predict`, Chapter 5): the road plan (5.2.1)
    and closed loop #1 (5.3), #2 (5.6) or #3 (powertrain and preview), by Function 1 (thesis) or
    the fast form. driver_parameters: Kp, Ki, Kb, pmax (and #3's overspeed, ...), over the driver
    file's. Returns a Result with s [m], t [s], v [m/s], tau [Nm], p [W], I (and gear,
    brake_power for #3) on the plan's grid, and summary.
    """
    return _wrap(_longhaul._predict(road, v0, s0, I0, p0, horizon, ds, driver, driver_file, truck,
                                    integrator, speed_floor, gear, **driver_parameters))


def uncertainty(road, v0, s0=None, I0=None, p0=None, horizon=3000.0, ds=1.0, driver=None,
                driver_file=None, truck=None, method="mc", samples=10000, seed=1, threads=0,
                saturation=None, speed_floor=1.0, gear=0, **driver_parameters):
    """The spread of a prediction (`longhaul uncertainty`, Section 5.4) under the Table 5.1
    perturbations: method "mc" (seeded Monte Carlo) or "linear" (first order, closed loop #2).
    Returns a Result: final_v, final_tau ({mean, std, ...}) [m/s], [Nm], time_s, bands (s,
    v_mean, v_std, tau_mean, tau_std along the horizon) and, for mc, the final samples.
    """
    return _wrap(_longhaul._uncertainty(road, v0, s0, I0, p0, horizon, ds, driver, driver_file,
                                        truck, method, samples, seed, threads, saturation,
                                        speed_floor, gear, **driver_parameters))


def evaluate(log, road, truck=None, driver=None, driver_file=None, every=1000.0, horizon=3000.0,
             ds=1.0, from_s=None, to_s=None, start_window=0.0, reference=None,
             **driver_parameters):
    """Predictions from every start along a measured drive, scored against it
    (`longhaul evaluate`, prediction/drive_evaluation.h). log: t, s, v, p (gear, vref). Returns a
    Result: starts, v_rmse [m/s], tau_rmse, tau100_rmse [Nm], work_error_rms, yardsticks, at
    (per horizon), per_start (arrays), skipped_stop, failed.
    """
    return _wrap(_longhaul._evaluate(log, road, truck, driver, driver_file, every, horizon, ds,
                                     from_s, to_s, start_window, reference, **driver_parameters))


def fit_predictor(log, road, truck=None, driver=None, driver_file=None, every=1000.0,
                  horizon=3000.0, ds=1.0, from_s=None, to_s=None, start_window=0.0,
                  max_evaluations=600, keys=(), **driver_parameters):
    """Output-error fit of a driver to a measured drive (`longhaul fit-predictor`). Returns a
    Result: driver_file (a DriverFile, for predict/evaluate/uncertainty), cost, evaluations,
    fitted, held, training (the evaluation on the training starts).
    """
    return _wrap(_longhaul._fit_predictor(log, road, truck, driver, driver_file, every, horizon,
                                          ds, from_s, to_s, start_window, max_evaluations,
                                          list(keys), **driver_parameters))
