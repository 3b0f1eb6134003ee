"""The study on equal terms: the same spec through the command line and longhaul.study gives the
same runs; an estimator in Python is scored exactly as the same estimator run as a `command`;
every NEES can be recomputed from the reported covariance; failures are rows, not lost studies,
and an estimator without a successful run makes `study` exit 1."""
import io
import json
import os
import stat
import sys

import numpy as np
import pandas
import pytest

import longhaul
from window_least_squares import window_least_squares

TIME_COLUMNS = ["step_time_median_us", "step_time_p90_us", "step_time_max_us", "total_time_us"]
SCORE_COLUMNS = ["status", "final_error_C_roll", "final_error_CdAf", "final_std_C_roll",
                 "final_std_CdAf", "mean_error_last_third_C_roll", "mean_error_last_third_CdAf",
                 "rmse_last_third_C_roll", "rmse_last_third_CdAf", "nees_last_third",
                 "coverage_2sigma", "within_3sigma", "steps", "failed_steps"]
INIT = {"C_roll": 0.0072, "CdAf": 7.155}
WLS = os.path.join(os.path.dirname(__file__), "..", "..", "examples", "window_least_squares.py")
COMMAND = [sys.executable, os.path.abspath(WLS), "{data}", "{out}", "{estimate}", "{init}",
           "{truck}", "{sigma}", "{seed}"]


def spec(seeds=(1, 3), estimators=None, duration=120):
    return {"estimate": ["C_roll", "CdAf"], "init": INIT,
            "data": {"constructed": {"kind": "rich", "duration": duration,
                                     "seeds": {"from": seeds[0], "to": seeds[1]}}},
            "estimators": estimators or [{"name": "ekf", "method": "ekf"}]}


def write_spec(folder, content):
    path = folder / "spec.json"
    path.write_text(json.dumps(content, indent=1))
    return path


def without_times(text):
    names = ["estimator", "data", "status", "message"]
    columns = text.split("\n", 1)[0].split(",")
    frame = pandas.read_csv(io.StringIO(text), keep_default_na=False,
                            na_values={c: ["nan"] for c in columns if c not in names},
                            dtype={c: str for c in names}, float_precision="round_trip")
    return frame.drop(columns=TIME_COLUMNS)


def test_cli_and_python_give_the_same_runs(tmp_path, cli):
    estimators = [{"name": "mhe", "method": "mhe", "horizon": 30},
                  {"name": "ekf", "method": "ekf"},
                  {"name": "rls", "method": "rls"},
                  {"name": "wls", "method": "command", "command": COMMAND}]
    path = write_spec(tmp_path, spec(estimators=estimators))
    cli("study", "--spec", path, "--out", tmp_path / "out", "--threads", 2, "--no-figures")
    from_cli = without_times((tmp_path / "out" / "runs.csv").read_text())
    result = longhaul.study(path, threads=2)
    pandas.testing.assert_frame_equal(result.runs.drop(columns=TIME_COLUMNS), from_cli)
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    for name, s in summary["estimators"].items():
        assert result.summary.estimators[name]["nees_last_third"] == s["nees_last_third"]
        assert result.summary.estimators[name]["final_error"] == s["final_error"]


def test_in_process_estimator_is_scored_as_the_same_command(tmp_path):
    content = spec(estimators=[{"name": "command", "method": "command", "command": COMMAND}])
    result = longhaul.study(write_spec(tmp_path, content),
                            estimators={"in_process": window_least_squares}, threads=2)
    runs = result.runs
    command = runs[runs.estimator == "command"].reset_index(drop=True)
    in_process = runs[runs.estimator == "in_process"].reset_index(drop=True)
    assert (command.status == "ok").all(), command.message.tolist()
    # The same log bits in (the command's CSV has 17 digits), the same code, the same bits out.
    pandas.testing.assert_frame_equal(command[SCORE_COLUMNS], in_process[SCORE_COLUMNS])
    assert list(command.data) == list(in_process.data)


def nees_last_third(t, estimates, covariance, truth):
    """The study's nees_last_third (estimation/study.h) recomputed with NumPy from the full
    covariance: the mean over k >= floor(2K/3) of e_k^T P_k^-1 e_k, finite values only. Solved on
    the correlation scale, as LDLT's error is (van der Sluis): relative error ~ cond(R) eps."""
    k = len(t)
    values = []
    for i in range(2 * k // 3, k):
        e, p = estimates[i] - truth, covariance[i]
        if not np.all(np.isfinite(p)):
            continue
        d = 1.0 / np.sqrt(np.diag(p))
        r = p * np.outer(d, d)
        assert np.linalg.cond(r) < 1e3  # the tolerance below assumes it
        y = e * d
        values.append(float(y @ np.linalg.solve(r, y)))
    return np.mean(values) if values else float("nan")


# cond(R) < 1e3 times eps 2.2e-16, with room for the two solvers' different operation order and
# the two summation orders: 1e-12 relative.
NEES_TOLERANCE = 1e-12


def test_in_process_nees_equals_the_nees_of_its_full_covariance():
    result = longhaul.study(spec(seeds=(4, 5)), estimators={"wls": window_least_squares})
    truck = longhaul.default_truck()
    truth = np.array([truck.C_roll, truck.CdAf])
    runs = result.runs[result.runs.estimator == "wls"]
    assert len(runs) == 2 and (runs.status == "ok").all()
    for _, row in runs.iterrows():
        seed = int(row.data.split("=")[1])
        log = longhaul.construct(kind="rich", duration=120, seed=seed)
        columns = {k: v for k, v in log.to_dict().items() if not k.endswith("_true")}
        r = window_least_squares(columns, ["C_roll", "CdAf"], INIT, truck,
                                 {"s": 7.0, "v": 0.5, "tau": 40.0, "theta": 1.7e-3})
        expected = nees_last_third(r["t"], r["estimates"], r["covariance"], truth)
        assert abs(row.nees_last_third - expected) <= NEES_TOLERANCE * expected


@pytest.mark.parametrize("method", ["mhe", "ekf", "ukf", "rls", "batch"])
def test_builtin_nees_equals_the_nees_of_its_est_csv(tmp_path, cli, method):
    data = tmp_path / "seed2.csv"
    cli("construct", "--kind", "rich", "--duration", 120, "--seed", 2, "--out", data)
    cli("estimate", "--method", method, "--data", data, "--estimate", "C_roll,CdAf", "--init",
        "C_roll=0.0072,CdAf=7.155", "--out", tmp_path / "est.csv")
    est = longhaul.read_log(tmp_path / "est.csv", [])
    names = ["C_roll", "CdAf"]
    estimates = np.stack([est[n] for n in names], axis=1)
    covariance = np.empty((len(est), 2, 2))
    for a in range(2):
        for b in range(a, 2):
            covariance[:, a, b] = covariance[:, b, a] = est["cov_%s_%s" % (names[a], names[b])]
    covariance[est["std_C_roll"] < 0] = np.nan  # unavailable rows (std -1)
    truck = longhaul.default_truck()
    expected = nees_last_third(est["t"], estimates, covariance,
                               np.array([truck.C_roll, truck.CdAf]))
    result = longhaul.study(spec(seeds=(2, 2), estimators=[{"name": method, "method": method}]))
    got = float(result.runs.nees_last_third[0])
    assert abs(got - expected) <= NEES_TOLERANCE * expected, (got, expected)


def raises(log, **kw):
    raise ValueError("no estimate today")


def wrong_shape(log, estimate, **kw):
    return {"t": log["t"], "estimates": np.zeros((len(log["t"]), len(estimate) + 1)),
            "covariance": np.zeros((len(log["t"]), 2, 2))}


def not_a_number(log, estimate, **kw):
    k = len(log["t"])
    return {"t": log["t"], "estimates": np.full((k, 2), np.nan), "std": np.ones((k, 2))}


def string_dtype(log, **kw):
    k = len(log["t"])
    return {"t": log["t"], "estimates": np.full((k, 2), "x"), "std": np.ones((k, 2))}


def test_bad_estimators_are_error_rows_and_the_study_goes_on():
    result = longhaul.study(spec(seeds=(1, 2)), threads=2,
                            estimators={"raises": raises, "shape": wrong_shape,
                                        "nan": not_a_number, "dtype": string_dtype})
    runs = result.runs.set_index(["estimator", "data"])
    assert (runs.loc["ekf"].status == "ok").all()
    # runs.csv has no ',' in a message (it becomes ';'); the DataFrame is read from it.
    for name, message in [("raises", "the estimator raised ValueError: no estimate today"),
                          ("shape", "estimates has shape (1201; 3); expected (1201; 2)"),
                          ("nan", "is not finite"), ("dtype", "not a real number type")]:
        rows = runs.loc[name]
        assert (rows.status == "error").all()
        assert all(message in m for m in rows.message), (name, list(rows.message))
    traceback = [t for t in result.stderr.values() if "no estimate today" in t]
    assert traceback and "Traceback" in traceback[0] and "raises" in traceback[0]
    assert result.summary.estimators["raises"]["ok_runs"] == 0


def test_study_arguments_are_checked(tmp_path):
    with pytest.raises(TypeError, match="spec: expected a dict"):
        longhaul.study(["not", "a", "spec"])
    with pytest.raises(TypeError, match="is not callable"):
        longhaul.study(spec(), estimators={"x": 3})
    with pytest.raises(longhaul.OptionError, match="two estimators are named 'ekf'"):
        longhaul.study(spec(), estimators={"ekf": raises})
    with pytest.raises(longhaul.InputError, match="unknown method 'kalman'"):
        longhaul.study(spec(estimators=[{"name": "k", "method": "kalman"}]))
    with pytest.raises(longhaul.OptionError, match="not to one of logs"):
        log = tmp_path / "log.csv"
        longhaul.write_log(log, longhaul.construct(duration=20))
        longhaul.study({"estimate": ["C_roll"], "data": {"logs": [str(log)]},
                        "estimators": [{"name": "ekf", "method": "ekf"}]}, seeds=(1, 2))


def executable(path, text):
    path.write_text(text)
    path.chmod(path.stat().st_mode | stat.S_IXUSR)
    return path


def test_command_inputs_timeout_stderr_and_exit_status(tmp_path, cli):
    # A program beside the spec, by a bare name: it records its arguments and fails on seed 2.
    executable(tmp_path / "record.py", """#!%s
import sys
sys.stderr.write("args " + " ".join(sys.argv[3:]) + "\\n")
if sys.argv[7] == "2":
    sys.stderr.write("seed 2 is not for me\\n")
    sys.exit(3)
header = open(sys.argv[1]).read().split("\\n")
names = [l for l in header if l and not l.startswith("#")][0].split(",")
assert not any(n.endswith("_true") for n in names), names
with open(sys.argv[2], "w") as f:
    f.write("t,C_roll,std_C_roll\\n1,0.005,0.001\\n2,0.005,0.001\\n")
""" % sys.executable)
    executable(tmp_path / "sleep.py", "#!%s\nimport time\ntime.sleep(30)\n" % sys.executable)
    content = spec(seeds=(1, 2), duration=20)
    content["estimate"] = ["C_roll"]
    content["init"] = {"C_roll": 0.0072}
    content["estimators"] = [
        {"name": "record", "method": "command",
         "command": ["record.py", "{data}", "{out}", "{estimate}", "{init}", "{truck}", "{sigma}",
                     "{seed}"]},
        {"name": "sleep", "method": "command", "command": ["./sleep.py"], "timeout": 0.5},
        {"name": "ekf", "method": "ekf"}]
    path = write_spec(tmp_path, content)
    out = tmp_path / "out"
    done = cli("study", "--spec", path, "--out", out, "--no-figures", check=False)
    assert done.returncode == 1
    last = done.stderr.strip().splitlines()[-1]
    assert last.startswith("longhaul: error: study: no successful run of sleep (2 runs")
    assert "killed after the timeout" in last and "record" not in last
    runs = pandas.read_csv(out / "runs.csv", keep_default_na=False, na_values=["nan"])
    assert list(runs.status) == ["ok", "error", "ok", "error", "error", "ok"]
    assert "exited with status 3" in runs.message[3]
    first = (out / "runs" / "0.stderr").read_text()
    assert first.startswith("args C_roll C_roll=0.0071999999999999998 ")
    assert " s=7,v=0.5,tau=40,theta=0.0016999999999999999 1" in first  # 17 digits of 1.7e-3
    assert "seed 2 is not for me" in (out / "runs" / "3.stderr").read_text()
    assert (out / "summary.json").exists() and (out / "report.md").exists()
    # --seeds and --estimators override the spec.
    cli("study", "--spec", path, "--out", tmp_path / "o2", "--no-figures", "--seeds", "1..1",
        "--estimators", "record,ekf")
    runs = pandas.read_csv(tmp_path / "o2" / "runs.csv")
    assert list(runs.estimator) == ["record", "ekf"] and list(runs.data) == ["seed=1"] * 2
    done = cli("study", "--spec", path, "--out", tmp_path / "o3", "--estimators", "nope",
               check=False)
    assert done.returncode == 2 and "names 'nope'" in done.stderr


def test_cli_figures_in_three_formats_and_redraw(tmp_path, cli):
    import shutil
    import subprocess
    if shutil.which("gnuplot") is None:
        pytest.skip("gnuplot is not installed")
    estimators = [{"name": "ekf", "method": "ekf"}, {"name": "rls", "method": "rls"}]
    path = write_spec(tmp_path, spec(seeds=(1, 2), estimators=estimators, duration=60))
    out = tmp_path / "out"
    cli("study", "--spec", path, "--out", out, "--threads", 1)
    for figure in ["fig_error", "fig_nees", "fig_cost"]:
        for extension in ["png", "pdf", "svg"]:
            (out / (figure + "." + extension)).unlink()
        # The redraw line of the kept script works: it draws all three again.
        script = (out / (figure + ".gp")).read_text()
        assert script.startswith("# Drawn by longhaul: `gnuplot %s.gp` in this folder" % figure)
        subprocess.run(["gnuplot", figure + ".gp"], cwd=out, check=True)
        for extension in ["png", "pdf", "svg"]:
            assert (out / (figure + "." + extension)).stat().st_size > 1000, (figure, extension)
    report = (out / "report.md").read_text()
    assert "final error CdAf [m^2]" in report and " ± " in report and "2σ coverage" in report
