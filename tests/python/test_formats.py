"""Bindings of formats/: logs, roads, trucks and driver files read, written and validated as the
command line reads and writes them (the same files, the same messages)."""
import json
import math
import os

import numpy as np
import pytest

import longhaul


def test_log_round_trip_is_exact(tmp_path):
    log = longhaul.construct(kind="rich", duration=20, seed=3)
    path = tmp_path / "log.csv"
    longhaul.write_log(path, log, ["a comment"])
    back = longhaul.read_log(path, ["t", "s", "v", "tau", "theta"])
    assert back.names == log.names
    for name in log.names:  # 17 significant digits read back to the same bits
        assert np.array_equal(back[name], log[name])
    assert path.read_text().startswith("# a comment\n")
    assert longhaul.format_log(log).splitlines()[0] == ",".join(log.names)


def test_log_column_is_a_read_only_view():
    log = longhaul.construct(kind="poor", duration=5, seed=1)
    v = log["v"]
    assert v.dtype == np.float64 and v.shape == (len(log),)
    assert not v.flags.writeable
    with pytest.raises(ValueError):
        v[0] = 1.0
    del log  # the view keeps the log alive
    assert math.isfinite(float(v.sum()))


def test_log_from_arrays_is_checked_as_a_file():
    t = np.arange(10) * 0.1
    good = longhaul.Log({"t": t, "v": np.full(10, 20.0)})
    assert good.rows == 10 and abs(good.dt - 0.1) < 1e-15
    bad_v = np.full(10, 20.0)
    bad_v[4] = float("nan")
    with pytest.raises(longhaul.InputError, match=r"row 5, column 'v': the value is not a finite"):
        longhaul.Log({"t": t, "v": bad_v})
    with pytest.raises(longhaul.InputError, match="v is out of range"):
        longhaul.Log({"t": t, "v": np.full(10, 80.0)})
    with pytest.raises(longhaul.InputError, match="differs from the first step"):
        longhaul.Log({"t": np.r_[t[:5], t[5:] + 0.05]})
    with pytest.raises(TypeError, match="dtype <U1 is not a real number type"):
        longhaul.Log({"t": np.array(list("abcdefghij"))})
    with pytest.raises(ValueError, match="not one-dimensional"):
        longhaul.Log({"t": np.zeros((5, 2))})
    with pytest.raises(ValueError, match="has 3 values"):
        longhaul.Log({"t": t, "v": np.ones(3)})
    with pytest.raises(KeyError, match="no column 'tau'"):
        good["tau"]


def test_read_log_errors_name_file_line_and_column(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("t,s,v,tau,theta\n0,0,20,100,0\n0.1,2,abc,100,0\n")
    with pytest.raises(longhaul.InputError) as error:
        longhaul.read_log(path)
    assert str(error.value) == str(path) + ":3:3: 'abc' is not a number (column 'v')"


def test_log_message_equals_the_cli_message(tmp_path, cli):
    path = tmp_path / "bad.csv"
    path.write_text("t,s,v,tau,theta\n0,0,20,100,0\n0.1,2,90,100,0\n")
    done = cli("estimate", "--method", "ekf", "--data", path, check=False)
    assert done.returncode == 1
    with pytest.raises(longhaul.InputError) as error:
        longhaul.estimate(str(path), "ekf")
    assert done.stderr.strip() == "longhaul: error: " + str(error.value)


def test_road_read_write_and_from_arrays(tmp_path, source_dir):
    road = longhaul.read_road(os.path.join(source_dir, "data", "roads", "default.csv"))
    assert len(road) > 2 and road.length > 60000
    path = tmp_path / "road.csv"
    longhaul.write_road(path, road)
    back = longhaul.read_road(path)
    assert np.array_equal(back.s, road.s) and np.array_equal(back.alt, road.alt)
    built = longhaul.Road([0.0, 100.0, 200.0], [20.0, 20.0, 22.0], [0.0, 1.0, 0.5])
    assert np.array_equal(built.vlim, [20.0, 20.0, 22.0])
    with pytest.raises(longhaul.InputError, match="increasing"):
        longhaul.Road([0.0, 100.0, 50.0], [20.0, 20.0, 22.0], [0.0, 1.0, 0.5])


def test_truck_keys_ranges_and_round_trip(tmp_path):
    truck = longhaul.default_truck()
    assert truck.m == 35737.0 and truck.C_roll == 4.8e-3 and truck.CdAf == 0.53 * 9.0
    custom = longhaul.Truck(m=40000.0, C_roll=0.005)
    assert custom.m == 40000.0 and custom.C_roll == 0.005
    with pytest.raises(longhaul.InputError, match="unknown key 'mass'"):
        longhaul.Truck(mass=1.0)
    path = tmp_path / "truck.json"
    longhaul.write_truck(path, custom)
    back = longhaul.read_truck(path)
    assert back.to_dict() == custom.to_dict()
    assert json.loads(longhaul.format_truck({"m": 40000.0, "C_roll": 0.005}))["m"] == 40000.0


def test_driver_file_round_trip(tmp_path):
    file = longhaul.DriverFile(driver=2, Kp=7.0e5, Ki=2.0e5)
    assert file.driver == 2 and file.to_dict()["Kp"] == 7.0e5
    path = tmp_path / "d.json"
    longhaul.write_driver_file(path, file)
    assert longhaul.read_driver_file(path).to_dict() == file.to_dict()
    with pytest.raises(longhaul.InputError, match="unknown key 'Kpp'"):
        longhaul.DriverFile(driver=1, Kpp=1.0)
