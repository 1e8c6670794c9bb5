"""`coman model`: the model summary beside the paper's Table 4, as text and JSON."""
import json
import subprocess
import sys

import numpy as np
import pytest


def coman(*args):
    return subprocess.run([sys.executable, "-m", "coman.cli", *args], capture_output=True,
                          text=True, timeout=300)


def test_help_lists_model():
    r = coman("--help")
    assert r.returncode == 0
    assert "model" in r.stdout


def test_model_json(models):
    r = coman("model", "--json")
    assert r.returncode == 0, r.stderr
    s = json.loads(r.stdout)
    assert set(s["models"]) == {"DS", "LSS", "RSS"}
    assert s["models"]["DS"]["dof"] == 3
    assert s["models"]["LSS"]["dof"] == 6 and s["models"]["RSS"]["dof"] == 6
    for r_ in s["models"].values():
        assert r_["total_mass_kg"] == pytest.approx(17.28, abs=1e-9)
    assert s["models"]["DS"]["paper"]["alpha"] == 68.0360
    assert s["models"]["LSS"]["paper"]["alpha"] == 51.2735
    # The printed lambda_min(T) is the smallest eigenvalue of the model's T for that K_m1.
    ds = models.model("DS")
    assert s["models"]["DS"]["lambda_min_T"] == pytest.approx(
        np.linalg.eigvalsh(ds.stiffness_matrix(33.0)).min(), rel=1e-12)
    # LSS and RSS are mirror images: same numbers.
    assert s["models"]["LSS"]["alpha"] == pytest.approx(s["models"]["RSS"]["alpha"], rel=1e-12)


def test_model_table_and_km1_option():
    r = coman("model", "--km1", "27", "--km1-ds", "33")
    assert r.returncode == 0, r.stderr
    assert "68.0360" in r.stdout and "51.2735" in r.stdout and "74.6880" in r.stdout
    lines = [l for l in r.stdout.splitlines() if l.startswith(("DS ", "LSS", "RSS"))]
    assert len(lines) == 3


def test_bad_config_is_a_clear_error(tmp_path, config_path):
    bad = tmp_path / "coman.yaml"
    bad.write_text(config_path.read_text().replace("stiffness_P: [395.46, ", "stiffness_P: ["))
    r = coman("model", "--config", str(bad))
    assert r.returncode == 2
    assert "sea.stiffness_P" in r.stderr and "expected 6 entries" in r.stderr
    assert "Traceback" not in r.stderr
