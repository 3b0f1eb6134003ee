"""Bindings of prediction/: predict, uncertainty, evaluate and fit_predictor give the command
line's results (the same rows, the same figures)."""
import json
import os

import numpy as np
import pandas
import pytest

import longhaul


@pytest.fixture(scope="module")
def road(source_dir):
    return os.path.join(source_dir, "data", "roads", "default.csv")


@pytest.mark.parametrize("driver,integrator", [(1, "thesis"), (2, "fast"), (3, "thesis")])
def test_predict_equals_the_cli(tmp_path, cli, road, driver, integrator):
    out = tmp_path / "p.csv"
    cli("predict", "--road", road, "--s0", 10000, "--v0", 19, "--p0", 60000, "--horizon", 3000,
        "--driver", driver, "--integrator", integrator, "--out", out)
    r = longhaul.predict(road, v0=19.0, s0=10000.0, p0=60000.0, horizon=3000.0, driver=driver,
                         integrator=integrator)
    # Not a time log (its t is not uniform): read as plain CSV, exactly (17 digits round trip).
    csv = pandas.read_csv(out, comment="#", float_precision="round_trip")
    for name in ["s", "t", "v", "tau", "p", "I"] + (["gear"] if driver == 3 else []):
        assert np.array_equal(csv[name].to_numpy(), r[name]), name


def test_predict_driver_parameters_and_errors(road):
    base = longhaul.predict(road, v0=19.0, s0=10000.0, horizon=500.0)
    faster = longhaul.predict(road, v0=19.0, s0=10000.0, horizon=500.0, Kp=2 * 6.8e5)
    assert not np.array_equal(base.v, faster.v)
    file = longhaul.DriverFile(driver=1, Kp=2 * 6.8e5)
    assert np.array_equal(longhaul.predict(road, v0=19.0, s0=10000.0, horizon=500.0,
                                           driver_file=file).v, faster.v)
    with pytest.raises(longhaul.OptionError, match="unknown driver parameter 'Kq'"):
        longhaul.predict(road, v0=19.0, Kq=1.0)
    with pytest.raises(longhaul.OptionError, match="speed floor"):
        longhaul.predict(road, v0=0.1)
    with pytest.raises(longhaul.OptionError, match="v0 must be a finite number"):
        longhaul.predict(road, v0=float("nan"))
    with pytest.raises(longhaul.InputError):
        longhaul.predict("/nonexistent/road.csv", v0=19.0)


def test_uncertainty_equals_the_cli(tmp_path, cli, road):
    for method, extra in [("linear", []), ("mc", ["--samples", 200, "--seed", 3])]:
        summary = tmp_path / ("u_%s.json" % method)
        cli("uncertainty", "--road", road, "--v0", 22.22, "--p0", 60000, "--horizon", 5000,
            "--driver", 2, "--method", method, *extra, "--summary", summary)
        expected = json.loads(summary.read_text())
        kwargs = {"samples": 200, "seed": 3} if method == "mc" else {}
        r = longhaul.uncertainty(road, v0=22.22, p0=60000.0, horizon=5000.0, driver=2,
                                 method=method, **kwargs)
        for key in ["mean", "std"]:
            assert r.final_v[key] == expected["final_v"][key]
            assert r.final_tau[key] == expected["final_tau"][key]
    with pytest.raises(longhaul.OptionError, match="driver=2"):
        longhaul.uncertainty(road, v0=22.0, driver=1, method="linear")


@pytest.fixture(scope="module")
def drive(tmp_path_factory):
    folder = tmp_path_factory.mktemp("drive")
    s = np.arange(0.0, 8001.0, 500.0)
    road = longhaul.Road(s, np.full(s.size, 22.0), 20.0 * np.sin(s / 1500.0))
    longhaul.write_road(folder / "road.csv", road)
    result = longhaul.simulate(road=road, seed=1, noise=False, initial_speed=22.0)
    longhaul.write_log(folder / "log.csv", result.log)
    return folder


def test_evaluate_equals_the_cli(drive, cli):
    summary = drive / "e.json"
    cli("evaluate", "--data", drive / "log.csv", "--road", drive / "road.csv", "--driver", 2,
        "--every", 1000, "--horizon", 2000, "--to-s", 7900, "--summary", summary)
    expected = json.loads(summary.read_text())
    r = longhaul.evaluate(drive / "log.csv", drive / "road.csv", driver=2, every=1000.0,
                          horizon=2000.0, to_s=7900.0)
    assert r.starts == expected["starts"] > 0
    for key in ["v_rmse", "tau_rmse", "tau100_rmse", "work_error_rms"]:
        assert r[key] == expected[key], key
    assert len(r.per_start.s0) == r.starts


def test_fit_predictor_equals_the_cli(drive, cli):
    out = drive / "d.json"
    cli("fit-predictor", "--data", drive / "log.csv", "--road", drive / "road.csv", "--driver", 1,
        "--every", 2000, "--horizon", 2000, "--to-s", 7900, "--max-evaluations", 30, "--summary", out)
    expected = longhaul.read_driver_file(out).to_dict()
    r = longhaul.fit_predictor(drive / "log.csv", drive / "road.csv", driver=1, every=2000.0,
                               horizon=2000.0, to_s=7900.0, max_evaluations=30)
    got = r.driver_file.to_dict()
    for key in ["Kp", "Ki", "pmax"]:
        assert got[key] == expected[key], key
    assert r.cost == expected["fit"]["cost"]
