"""examples/compare_estimators.py runs (a user estimator against the MHE and the EKF on 20 seeds,
scored by the study) and draws its figure."""
import os
import subprocess
import sys

from conftest import SOURCE_DIR


def test_compare_estimators_runs_and_draws(tmp_path):
    script = os.path.join(SOURCE_DIR, "examples", "compare_estimators.py")
    done = subprocess.run([sys.executable, script, "--out", str(tmp_path), "--duration", "120",
                           "--seeds", "20", "--threads", "2"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    rows = {line.split()[0]: line.split() for line in lines[1:4]}
    assert set(rows) == {"mhe", "ekf", "wls"}
    assert all(int(row[1]) == 20 for row in rows.values())  # ok runs of 20
    for name in ["compare.png", "compare.pdf"]:
        assert (tmp_path / name).stat().st_size > 1000
