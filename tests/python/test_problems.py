"""Bindings of problems/: constructed data and the plant give the command line's logs, bit for
bit (same seed, same bytes)."""
import numpy as np
import pytest

import longhaul


def assert_same_log(a, b):
    assert a.names == b.names
    for name in a.names:
        assert np.array_equal(a[name], b[name]), name


@pytest.mark.parametrize("kind", ["rich", "poor"])
def test_construct_equals_the_cli(tmp_path, cli, kind):
    path = tmp_path / "c.csv"
    cli("construct", "--kind", kind, "--duration", 30, "--seed", 7, "--out", path)
    assert_same_log(longhaul.construct(kind=kind, duration=30, seed=7), longhaul.read_log(path))


def test_construct_options_are_checked():
    with pytest.raises(longhaul.OptionError, match="kind 'rough'"):
        longhaul.construct(kind="rough")
    with pytest.raises(longhaul.OptionError):
        longhaul.construct(duration=-1.0)
    with pytest.raises(longhaul.OptionError, match="1e7 rows"):
        longhaul.construct(duration=5e5, dt=0.01)
    with pytest.raises(TypeError):
        longhaul.construct(seed="one")


def test_simulate_equals_the_cli(tmp_path, cli):
    road = longhaul.Road([0.0, 1000.0, 2000.0], [22.0, 22.0, 22.0], [0.0, 5.0, 0.0])
    road_path = tmp_path / "road.csv"
    longhaul.write_road(road_path, road)
    path = tmp_path / "plant.csv"
    cli("simulate", "--road", road_path, "--seed", 2, "--out", path)
    result = longhaul.simulate(road=road_path, seed=2)
    assert_same_log(result.log, longhaul.read_log(path, []))
    assert result.summary.distance_m > 1900.0
    assert "energy_J" in result.summary
