"""`coman model`: the model summary beside the paper's Table 4, as text and JSON."""
import json
import subprocess
import sys

import numpy as np
import pytest


def coman_gains():
    from coman import gains_io
    return gains_io.load()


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
    km1 = np.asarray(coman_gains()["DS"]["A"]["K_m1"], float)      # the gains in use
    assert s["models"]["DS"]["lambda_min_T"] == pytest.approx(
        np.linalg.eigvalsh(ds.stiffness_matrix(km1)).min(), rel=1e-12)
    # LSS and RSS are mirror images: same numbers.
    assert s["models"]["LSS"]["alpha"] == pytest.approx(s["models"]["RSS"]["alpha"], rel=1e-12)
    # docs/model.md: the paper's alpha_SS is close to the support-ankle entry of dtau_g/dq at
    # the stance, not to the supremum (`pytest -s` prints both).
    dtau_sa = models.model("LSS").gravity_jacobian(np.zeros(6))[0, 0]
    print(f"LSS at the stance: dtau_sa/dq_sa = {dtau_sa:.2f} (alpha_SS {s['models']['LSS']['alpha']:.2f}, "
          f"paper {s['models']['LSS']['paper']['alpha']})")


def table_rows(stdout):
    """model -> (K_m1, lmin(T), criterion column) from the printed table."""
    rows = {}
    for l in stdout.splitlines():
        if l.startswith(("DS ", "LSS", "RSS")):
            cols = l.split("|")
            k, lam, _paper = cols[2].split()
            k4, lam4 = cols[4].split()
            rows[l.split()[0]] = (float(k), float(lam), cols[3].strip(), float(k4), float(lam4))
    return rows


def test_model_table_and_km1_option(models):
    r = coman("model")
    assert r.returncode == 0, r.stderr
    assert "68.0360" in r.stdout and "51.2735" in r.stdout and "74.6880" in r.stdout
    default = table_rows(r.stdout)
    assert set(default) == {"DS", "LSS", "RSS"}
    # Default: the gains in use (controller A of config/gains.yaml: 33 V/rad in DS, 55 in
    # single support), as `coman check` evaluates them, so the two agree (issue 13: model
    # said "NO" at Table 4's 27 V/rad while check said "ok" at 55).  Table 4's implied
    # K_m1 (33 / 27) and its lambda_min(T) sit beside: 27 V/rad fails Theorem 1 here.
    gains = coman_gains()
    assert default["DS"][0] == pytest.approx(min(gains["DS"]["A"]["K_m1"]), abs=0.05)
    assert default["LSS"][0] == default["RSS"][0] == pytest.approx(min(gains["RSS"]["A"]["K_m1"]), abs=0.05)
    assert default["DS"][2] == "yes (T_D)" and default["RSS"][2] == "yes (T_S)"
    assert default["DS"][3] == 33.0 and default["LSS"][3] == default["RSS"][3] == 27.0
    assert default["RSS"][4] < 123.9        # lambda_min(T_S) at 27 V/rad < alpha_SS
    chk = json.loads(coman("check", "--json").stdout)
    for name in ("DS", "RSS"):
        assert chk["criteria"][name]["lambda_min_T"] == pytest.approx(default[name][1], abs=1e-4)
    # Softer gains than the file's flip the criterion's verdicts: lambda_min(T_D) 40.4 <
    # alpha_DS 67.6 at 10 V/rad, lambda_min(T_S) < alpha_SS 123.9 at 20 V/rad.
    r = coman("model", "--km1", "20", "--km1-ds", "10")
    assert r.returncode == 0, r.stderr
    assert "68.0360" in r.stdout and "51.2735" in r.stdout and "74.6880" in r.stdout
    rows = table_rows(r.stdout)
    assert set(rows) == {"DS", "LSS", "RSS"}
    for name, k in (("DS", 10.0), ("LSS", 20.0), ("RSS", 20.0)):
        assert rows[name][0] == k
        lam = np.linalg.eigvalsh(models.model(name).stiffness_matrix(k)).min()
        assert rows[name][1] == pytest.approx(lam, abs=1e-4)
        assert abs(rows[name][1] - default[name][1]) > 10.0
    assert rows["DS"][2] == "NO (T_D)"
    assert rows["LSS"][2] == rows["RSS"][2] == "NO (T_S)"


def test_bad_config_is_a_clear_error(tmp_path, config_path):
    bad = tmp_path / "coman.yaml"
    bad.write_text(config_path.read_text().replace("stiffness_P: [395.46, ", "stiffness_P: ["))
    r = coman("model", "--config", str(bad))
    assert r.returncode == 2
    assert "sea.stiffness_P" in r.stderr and "expected 6 entries" in r.stderr
    assert "Traceback" not in r.stderr
