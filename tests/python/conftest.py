"""Shared fixtures of the Python module's tests: the CLI built beside it and the sources."""
import os
import subprocess
import sys

import pytest

SOURCE_DIR = os.environ.get("LONGHAUL_SOURCE_DIR",
                            os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..")))
CLI = os.environ.get("LONGHAUL_CLI", os.path.join(SOURCE_DIR, "build", "apps", "longhaul"))
sys.path.insert(0, os.path.join(SOURCE_DIR, "examples"))


def run_cli(*args, check=True):
    """Runs `longhaul ARGS`; returns the CompletedProcess (text)."""
    done = subprocess.run([CLI, *map(str, args)], capture_output=True, text=True)
    if check and done.returncode != 0:
        raise AssertionError("longhaul %s exited %d: %s" % (" ".join(map(str, args)),
                                                            done.returncode, done.stderr))
    return done


@pytest.fixture
def cli():
    return run_cli


@pytest.fixture(scope="session")
def source_dir():
    return SOURCE_DIR
