"""coman tune / check / bandwidth: the control-design tools over the C++ core."""
import json
import re
import subprocess
import sys

import numpy as np
import pytest

import coman
from coman import _core, gains_io, linear_analysis as la, lqr_tuning as lt


def coman_cli(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "coman.cli", *args], capture_output=True,
                          text=True, timeout=timeout)


@pytest.fixture(scope="module")
def gains():
    return gains_io.load()


def test_closed_loop_dc_gain_is_identity(models, gains):
    """Gravity compensation makes every set-point an exact equilibrium: H(0) = I."""
    for phase in ("DS", "LSS", "RSS"):
        m = models.model(phase)
        for ctrl in "ABC":
            A, B, C = la.closed_loop(m, ctrl, gains[phase][ctrl])
            assert la.max_real_eig(A) < 0
            np.testing.assert_allclose(-C @ np.linalg.solve(A, B), np.eye(m.dof), atol=1e-9)


def test_bandwidth_against_scipy_frequency_response(models, gains):
    m = models.model("RSS")
    A, B, C = la.closed_loop(m, "B", gains["RSS"]["B"])
    bw = la.link_bandwidths_hz(m, "B", gains["RSS"]["B"])
    # Independent evaluation: a direct complex solve (ours diagonalises A), and the first
    # crossing must lie between two frequencies bracketing the reported bandwidth.
    import scipy.linalg as sla
    for i in range(m.dof):
        h = lambda f: abs(C[i] @ sla.solve(2j * np.pi * f * np.eye(len(A)) - A, B[:, i]))
        assert h(bw[i]) == pytest.approx(1 / np.sqrt(2), rel=2e-3)
        fs = np.logspace(-2, np.log10(bw[i] * 0.99), 300)
        assert all(h(f) > 1 / np.sqrt(2) for f in fs)


def test_structured_never_costs_more_than_truncation(models):
    for phase in ("DS", "RSS"):
        m = models.model(phase)
        n = m.dof
        for qq, r in [(500.0, 1.0), (2000.0, 1.0), (2000.0, 10.0), (8000.0, 1.0)]:
            Q = np.diag(np.r_[np.full(n, qq), np.ones(6), np.ones(n), np.full(6, 0.01)])
            d = lt.design_phase(m, phase, Q, np.eye(6) * r, [np.zeros(n)])
            assert d.centralised_cost <= d.structured_cost * (1 + 1e-9)
            if np.isfinite(d.truncated_cost):
                assert d.structured_cost <= d.truncated_cost * (1 + 1e-12)


def test_tune_refuses_a_set_unstable_in_the_walks_posture_range(tmp_path, repo):
    """Issue 13: `coman tune` checks the closed loop over the posture range the walk visits
    (the paper walk's postures and seeded ones within 0.3 rad, posture_range.py), not only at
    the stance.  The truncated single-support B of the weights fitted with Q_qdot = 1 (the
    shipped weights before Q_qdot was fitted over the postures) is stable at the stance and
    unstable there: exit 1, the message names the phase, the controller and the posture;
    nothing written."""
    import yaml
    w = yaml.safe_load((repo / "config" / "lqr.yaml").read_text())
    w["RSS"]["Q_q"], w["RSS"]["Q_qdot"] = [8687, 9366, 2591, 2642, 5709, 5774], 1.0
    wf = tmp_path / "lqr.yaml"
    wf.write_text(yaml.safe_dump(w))
    out = tmp_path / "gains.yaml"
    r = coman_cli("tune", "--weights", str(wf), "--output", str(out))
    assert r.returncode == 1 and not out.exists()
    assert "nothing written" in r.stderr
    assert re.search(r"RSS controller B: unstable at posture q = \([-+0-9., ]+\) rad", r.stderr), r.stderr
    assert "DS controller B" not in r.stderr          # the DS set is stable over its range
    assert "UNSTABLE" in r.stdout


def test_tune_verifies_and_writes(tmp_path):
    """`coman tune` with its defaults (posture range of the walk included) verifies, exits 0
    and writes B as config/gains.yaml has it (issue 13: single support included)."""
    out = tmp_path / "gains.yaml"
    r = coman_cli("tune", "--output", str(out), "--json")
    assert r.returncode == 0, r.stderr
    rep = json.loads(r.stdout)
    assert rep["verified"] and rep["posture_range"]["failures"] == []
    shipped = gains_io.load()
    written = gains_io.load(out)
    for phase in ("DS", "LSS", "RSS"):
        for k, v in shipped[phase]["B"].items():
            np.testing.assert_allclose(written[phase]["B"][k], v, rtol=1e-8, atol=1e-9, err_msg=f"{phase}.B.{k}")
    for phase in ("DS", "LSS", "RSS"):
        p = rep["phases"][phase]
        assert p["stable"] and p["max_real_eig"] < -1e-6 and p["lambda_min_gamma_lqr"] > 0
        assert p["step_peak_voltage"] <= 24.0
    g = _core.load_gains(str(out))
    assert g["lss_mirrored"]["B"]
    np.testing.assert_allclose(g["LSS"]["B"]["K_m1"], g["RSS"]["B"]["K_m1"][::-1])
    # The header says which command wrote each controller's blocks, naming files inside the
    # repository, not a machine's folders.
    text = out.read_text()
    assert text.splitlines()[0] == "# Written by `coman tune`; per controller, the command that wrote its blocks:"
    assert "# controller B: `coman tune --controller B --method truncate` (LQR, weights config/lqr.yaml)" in text
    repo_header = coman.data_path("config", "gains.yaml").read_text()
    for ctrl in "ABC":
        assert f"# controller {ctrl}: `coman tune --controller {ctrl}" in repo_header
    assert "/work" not in text and "/tmp" not in text


def test_tune_refuses_an_unstable_set(tmp_path):
    """Truncating a high-gain centralised LQR destabilises the SS model: nothing written."""
    w = tmp_path / "lqr.yaml"
    w.write_text("DS: {Q_q: 100000, Q_theta: 1, Q_qdot: 1, Q_thetadot: 0.01, R: 1}\n"
                 "RSS: {Q_q: 100000, Q_theta: 1, Q_qdot: 1, Q_thetadot: 0.01, R: 1}\nLSS: mirror\n")
    out = tmp_path / "gains.yaml"
    r = coman_cli("tune", "--weights", str(w), "--method", "truncate", "--output", str(out))
    assert r.returncode == 1
    assert "UNSTABLE" in r.stdout and "nothing written" in r.stderr
    assert not out.exists()


def test_tune_refuses_an_uncontrollable_model(tmp_path, config_path):
    """With a vanishing joint spring the links cannot be reached from the motors."""
    cfg = tmp_path / "coman.yaml"
    cfg.write_text(config_path.read_text()
                   .replace("stiffness_P: [395.46, 395.46, 395.46, 395.46, 395.46, 395.46]",
                            "stiffness_P: [1e-14, 1e-14, 1e-14, 1e-14, 1e-14, 1e-14]")
                   .replace("../models/coman_sagittal.urdf", str(config_path.parent.parent / "models/coman_sagittal.urdf")))
    out = tmp_path / "gains.yaml"
    r = coman_cli("tune", "--config", str(cfg), "--output", str(out))
    assert r.returncode == 1
    assert "not controllable" in r.stderr
    assert not out.exists()


def test_check_passes_with_defaults_and_fails_on_weak_gains(tmp_path, gains):
    r = coman_cli("check", "--json")
    assert r.returncode == 0, r.stdout + r.stderr
    rep = json.loads(r.stdout)
    assert rep["all_conditions_hold"]
    assert rep["criteria"]["DS"]["paper"]["alpha"] == 68.0360
    # K_m1 = 27 V/rad (the gain Table 4 implies) cannot beat our alpha_SS: Theorem 1 fails.
    weak = {p: {c: dict(v) for c, v in gains[p].items()} for p in ("DS", "LSS", "RSS")}
    weak["RSS"]["A"]["K_m1"] = np.full(6, 27.0)
    path = tmp_path / "weak.yaml"
    gains_io.save(weak, path)
    r = coman_cli("check", "--gains", str(path))
    assert r.returncode == 1
    assert "FAILS" in r.stdout
    # docs/controllers.md: the smallest uniform K_m1 with lambda_min(T_S) > alpha_SS
    # (bisection; `pytest -s` prints it and lambda_min(T_S) at the configured gain).
    lss = coman.load_models().model("LSS")
    alpha_ss = lss.gravity_bound()["alpha"]
    lam = lambda k: np.linalg.eigvalsh(lss.stiffness_matrix(k)).min()
    lo, hi = 0.0, 200.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if lam(mid) <= alpha_ss else (lo, mid)
    km1 = float(np.min(gains["RSS"]["A"]["K_m1"]))
    print(f"Theorem 1 in single support: lambda_min(T_S) > alpha_SS = {alpha_ss:.2f} needs K_m1 > "
          f"{hi:.2f} V/rad; configured {km1:g}: lambda_min(T_S) = {lam(km1):.2f}")


def test_bandwidth_tables_and_plot(tmp_path):
    png = tmp_path / "bode.png"
    r = coman_cli("bandwidth", "--json", "--plot", str(png))
    assert r.returncode == 0, r.stderr
    b = json.loads(r.stdout)["bandwidth_hz"]
    assert set(b) == {"A", "B", "C"}
    assert b["B"]["paper_table"] == "Table 7"
    for ctrl in "ABC":
        ds = b[ctrl]["phases"]["DS"]["ours"]
        assert ds == pytest.approx(ds[::-1])        # both legs of the lumped model
        lss, rss = b[ctrl]["phases"]["LSS"]["ours"], b[ctrl]["phases"]["RSS"]["ours"]
        assert lss == pytest.approx(rss[::-1], rel=1e-6)   # mirror images
    assert png.stat().st_size > 10_000


def test_gains_file_errors(tmp_path):
    import re
    p = tmp_path / "g.yaml"
    base = (gains_io.default_gains_path()).read_text()   # edited by pattern: its numbers come from coman tune
    p.write_text(re.sub(r"    K_j2: \[[^\]]*\]\n", "", base, count=1))          # DS.A's K_j2
    with pytest.raises(coman.ConfigError, match=r"DS\.A\.K_j2: missing"):
        _core.load_gains(str(p))
    p.write_text(re.sub(r"(  C:\n    K_m1: \[[^,]*, [^,]*, )[^,]*,", r"\g<1>0,", base, count=1))
    with pytest.raises(coman.ConfigError, match=r"DS\.C\.K_m1\[2\]: expected a gain > 0"):
        _core.load_gains(str(p))
    p.write_text(re.sub(r"  C:\n", "  C:\n    K_j1: [1, 1, 1, 1, 1, 1]\n", base, count=1))
    with pytest.raises(coman.ConfigError, match=r"DS\.C\.K_j1: controller C does not use this gain"):
        _core.load_gains(str(p))
    rss = base.index("RSS:")
    p.write_text(base[:rss] + re.sub(r"K_m1: \[[^\]]*\]", "K_m1: [55, 55, 55]", base[rss:], count=1))
    with pytest.raises(coman.ConfigError, match=r"RSS\.A\.K_m1: expected a list of 6"):
        _core.load_gains(str(p))


def test_lqr_weights_non_numeric_value_names_file_and_field(tmp_path, models):
    p = tmp_path / "lqr.yaml"
    base = gains_io.default_weights_path().read_text()
    p.write_text(base.replace("Q_thetadot: 0.01", "Q_thetadot: lots", 1))
    with pytest.raises(ValueError, match=r"lqr\.yaml: DS\.Q_thetadot: expected a number or 6 numbers"):
        lt.load_weights(p, "DS", models.model("DS"))
    p.write_text(base.replace("Q_q: [40000, 47020, 62100]", "Q_q: [40000, x, 62100]", 1))
    with pytest.raises(ValueError, match=r"lqr\.yaml: DS\.Q_q: expected a number or 3 numbers"):
        lt.load_weights(p, "DS", models.model("DS"))


def test_controller_binding_saturates_and_flags_nan(models, gains):
    c = _core.Controller(models.model("DS"), "A", gains["DS"]["A"], True, 24.0)
    out = c.compute(np.zeros(6), np.zeros(6), np.full(6, -10.0), np.zeros(6), np.zeros(6))
    assert np.all(np.abs(out["volts"]) <= 24.0) and out["saturated"] == 0b111111
    q = np.zeros(6)
    q[3] = np.nan
    out = c.compute(q, np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(6))
    assert out["fault"] != 0 and np.all(out["volts"] == 0.0)


def file_points(path, model, stride):
    """The rows of a `coman trajectory` file in the model's phase, every stride-th, in the
    model's link coordinates (each joint the mean of the drives S maps onto it)."""
    lines = [l for l in path.read_text().splitlines() if not l.startswith("#")]
    header = lines[0].split(",")
    ph, ix = header.index("phase"), [header.index(f"q_{d}") for d in coman.DRIVES]
    rows = [l.split(",") for l in lines[1:]]
    q = np.array([[float(r[i]) for i in ix] for r in rows if r[ph] == model.name])[::stride]
    return [model.S.T @ r / model.S.sum(axis=0) for r in q]


def test_tune_along_a_trajectory_file(tmp_path, models):
    traj = tmp_path / "short.csv"
    r = coman_cli("trajectory", "--preset", "short", "--output", str(traj))
    assert r.returncode == 0, r.stderr
    r = coman_cli("tune", "--trajectory", str(traj), "--stride", "400", "--method", "structured", "--json")
    rep = json.loads(r.stdout)
    assert all(rep["phases"][p]["stable"] for p in ("DS", "LSS", "RSS"))
    # The stable set designed along this walk is not one the daemon may load: its RSS
    # motor-velocity gain goes negative and its verification step needs more than 24 V, so
    # tune refuses to call it verified (issue 13) and says why.
    assert r.returncode == (0 if rep["verified"] else 1), r.stderr
    if not rep["verified"]:
        assert "would be refused" in r.stderr or "beyond the" in r.stderr, r.stderr
    # The design and its verification ran at the file's points, not at the stance: the
    # reported worst eigenvalue is the worst over those points (LSS: its own rows, with
    # the mirrored gains), and the structured cost is summed over them.
    rss_gains = {k: np.array(v) for k, v in rep["phases"]["RSS"]["gains"].items()}
    for phase in ("DS", "LSS", "RSS"):
        m = models.model(phase)
        pts = file_points(traj, m, 400)
        assert len(pts) >= 3
        g = (_core.mirror_gains(rss_gains) if phase == "LSS" else
             {k: np.array(v) for k, v in rep["phases"][phase]["gains"].items()})
        worst = max(la.max_real_eig(_core.closed_loop(m, "B", g, q)[0]) for q in pts)
        stance = la.max_real_eig(_core.closed_loop(m, "B", g, np.zeros(m.dof))[0])
        assert rep["phases"][phase]["max_real_eig"] == pytest.approx(worst, rel=1e-9)
        assert abs(worst - stance) > 1e-3      # so a stance-only check would not match
        if phase != "LSS":
            Q, R = lt.load_weights(gains_io.default_weights_path(), phase, m)
            K = _core.structured_feedback(m, g)
            cost = sum(la.lqr_cost(*_core.linearize(m, q, True), Q, R, K)[0] for q in pts)
            assert rep["phases"][phase]["cost_structured"] == pytest.approx(cost, rel=1e-9)


def test_tune_never_writes_a_set_check_or_the_daemon_would_refuse(tmp_path, repo):
    """Issue 13: with Q_q x 1.5 `coman tune` exited 0 and wrote a set in which
    RSS.B.K_m1[5] <= 0, which `coman check` then refused; it also wrote sets whose
    verification step needs 36-140 V.  Now it either refuses (exit 1, nothing written,
    the reason named) or writes a set `coman check` loads."""
    import yaml
    w = yaml.safe_load((repo / "config" / "lqr.yaml").read_text())
    for phase in ("DS", "RSS"):
        w[phase]["Q_q"] = [1.5 * x for x in w[phase]["Q_q"]]
    wf = tmp_path / "lqr.yaml"
    wf.write_text(yaml.safe_dump(w))
    for method in ("structured", "truncate"):
        out = tmp_path / f"gains-{method}.yaml"
        r = coman_cli("tune", "--weights", str(wf), "--method", method, "--output", str(out))
        if r.returncode == 0:
            assert out.exists()
            c = coman_cli("check", "--gains", str(out))
            assert c.returncode == 0, c.stdout + c.stderr
            _core.load_gains(str(out))
        else:
            assert r.returncode == 1
            assert "nothing written" in r.stderr and not out.exists()
            assert ("would be refused" in r.stderr or "beyond the" in r.stderr
                    or "unstable" in r.stderr or "gamma_LQR" in r.stderr), r.stderr
        print(method, r.returncode, r.stderr.strip()[-300:])
