"""Bindings of estimation/: every estimator from Python gives the command line's est.csv (every
column, the covariance included, to the bit), arrays per row with the full covariance, and
errors as exceptions with the CLI's message."""
import gc
import json
import resource

import numpy as np
import pytest

import longhaul

METHODS = ["mhe", "ekf", "ukf", "rls", "batch"]
NAMES = ["C_roll", "CdAf", "W"]


@pytest.fixture(scope="module")
def rich(tmp_path_factory):
    path = tmp_path_factory.mktemp("data") / "rich.csv"
    longhaul.write_log(path, longhaul.construct(kind="rich", duration=120, seed=5))
    return path


@pytest.mark.parametrize("method", METHODS)
def test_estimate_equals_the_cli_est_csv(tmp_path, cli, rich, method):
    out, summary = tmp_path / "est.csv", tmp_path / "est.json"
    init = "C_roll=0.0072,CdAf=7.155,W=2.5"
    cli("estimate", "--method", method, "--data", rich, "--estimate", ",".join(NAMES),
        "--init", init, "--out", out, "--summary", summary)
    r = longhaul.estimate(rich, method, estimate=NAMES,
                          init={"C_roll": 0.0072, "CdAf": 7.155, "W": 2.5})
    est = longhaul.read_log(out, [])
    k, n = len(r.t), len(NAMES)
    assert r.estimates.shape == (k, n) and r.std.shape == (k, n) and r.covariance.shape == (k, n, n)
    assert np.array_equal(est["t"], r.t)
    for a, name in enumerate(NAMES):
        assert np.array_equal(est[name], r.estimates[:, a])
        std = np.where(np.isfinite(r.std[:, a]), r.std[:, a], -1.0)
        assert np.array_equal(est["std_" + name], std)
        for b in range(a, n):  # cov_<a>_<b>, a <= b in --estimate order
            column = est["cov_%s_%s" % (name, NAMES[b])]
            cov = np.where(np.isfinite(r.covariance[:, a, b]), r.covariance[:, a, b], 0.0)
            assert np.array_equal(column, cov)
    s = json.loads(summary.read_text())
    assert s["estimates"] == r.summary.estimates
    assert s["covariance"] == r.summary.covariance
    assert set(s["covariance"]) == {"cov_%s_%s" % (NAMES[a], NAMES[b])
                                    for a in range(n) for b in range(a, n)}


def test_covariance_is_symmetric_and_std_its_diagonal(rich):
    r = longhaul.estimate(rich, "ekf", estimate=["C_roll", "CdAf"])
    assert np.array_equal(r.covariance, np.swapaxes(r.covariance, 1, 2))
    # σ is the square root of the diagonal: both correctly rounded, so equal to the bit.
    assert np.array_equal(r.std, np.sqrt(np.diagonal(r.covariance, axis1=1, axis2=2)))
    assert r.summary.step_time_us["median"] > 0.0 and not r.failed.any()


def test_inputs_as_arrays_and_dataframe_give_the_same_result(rich):
    log = longhaul.read_log(rich)
    a = longhaul.estimate(log, "ekf", estimate="C_roll,CdAf")
    b = longhaul.estimate(log.to_dict(), "ekf", estimate=["C_roll", "CdAf"])
    import pandas
    c = longhaul.estimate(pandas.DataFrame(log.to_dict()), "ekf", estimate=["C_roll", "CdAf"])
    assert np.array_equal(a.estimates, b.estimates) and np.array_equal(a.estimates, c.estimates)


def test_bad_input_raises_with_the_message(rich):
    log = longhaul.read_log(rich)
    with pytest.raises(longhaul.OptionError, match="unknown parameter 'C_rol'"):
        longhaul.estimate(log, "ekf", estimate=["C_rol"])
    with pytest.raises(longhaul.OptionError, match="unknown method 'kalman'"):
        longhaul.estimate(log, "kalman")
    with pytest.raises(longhaul.OptionError, match="unknown key 'horizon'"):
        longhaul.estimate(log, "ekf", horizon=10)
    with pytest.raises(longhaul.OptionError, match="'horizon' must be an integer"):
        longhaul.estimate(log, "mhe", horizon=0)
    with pytest.raises(longhaul.OptionError, match="init names W, which is not estimated"):
        longhaul.estimate(log, "ekf", estimate=["C_roll"], init={"W": 3.0})
    with pytest.raises(longhaul.OptionError, match="sigma v must be positive"):
        longhaul.estimate(log, "ekf", sigma={"v": -1.0})
    with pytest.raises(longhaul.InputError, match="column 'tau' is missing"):
        longhaul.estimate({"t": log["t"], "s": log["s"], "v": log["v"]}, "ekf")
    columns = log.to_dict()
    columns["tau"] = columns["tau"].astype(np.float32).astype(object)
    with pytest.raises(TypeError, match="dtype object"):
        longhaul.estimate(columns, "ekf")
    columns = dict(log.to_dict(), v=np.where(np.arange(len(log)) == 7, np.nan, log["v"]))
    with pytest.raises(longhaul.InputError, match="row 8, column 'v'"):
        longhaul.estimate(columns, "ekf")
    with pytest.raises(longhaul.InputError, match="fewer|too short|at least"):
        longhaul.estimate({k: v[:3] for k, v in log.to_dict().items()}, "mhe")


def rss_kb():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def test_no_leak_over_1000_calls():
    log = longhaul.construct(kind="rich", duration=30, seed=1)

    def calls(count):
        for _ in range(count):
            r = longhaul.estimate(log, "ekf", estimate=["C_roll", "CdAf"])
            r.covariance.sum()
            log["v"]
            try:
                longhaul.estimate(log, "ekf", estimate=["nothing"])
            except longhaul.OptionError:
                pass

    calls(100)  # warm up the allocator's pools
    gc.collect()
    before = rss_kb()
    calls(1000)
    gc.collect()
    grown = rss_kb() - before
    # One call's result is 300 rows x (2 + 2 + 4 + 3) doubles = 26 kB; a leak of it per call would
    # be 26 MB over 1000 calls. 4 MB allows the allocator's own growth (arenas, fragmentation).
    assert grown < 4096, "RSS grew by %d kB over 1000 calls" % grown
