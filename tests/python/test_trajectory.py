"""`coman trajectory`: the walking pattern generator (docs/trajectory.md).

The paper and short presets are generated once per module through the command line; the
file is then checked on its own terms (format, derivatives, ZMP, feet, phases) and against
the model (forward kinematics, CoM) and Pinocchio (multibody ZMP)."""
import json
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

import pinocchio_reference as ref
from coman import trajectory as tr

DRIVES = ["LA", "LK", "LH", "RH", "RK", "RA"]
COLUMNS = (["t", "phase"] + [f"{p}_{j}" for p in ("q", "qd", "qdd", "q3", "q4") for j in DRIVES]
           + ["com_x", "com_z", "zmp_x", "left_sole_x", "right_sole_x", "left_sole_z",
              "right_sole_z"])
G = 9.81


def coman(*args):
    return subprocess.run([sys.executable, "-m", "coman.cli", *args], capture_output=True,
                          text=True, timeout=120)


class Traj:
    def __init__(self, path, summary):
        self.path = path
        self.s = summary
        lines = path.read_text().splitlines()
        self.comments = [l for l in lines if l.startswith("#")]
        n = len(self.comments)
        assert all(l.startswith("#") for l in lines[:n])
        self.header = lines[n].split(",")
        numeric = [i for i, c in enumerate(self.header) if c != "phase"]
        self.num = np.loadtxt(path, delimiter=",", skiprows=n + 1, usecols=numeric)
        self.phase = np.loadtxt(path, delimiter=",", skiprows=n + 1, usecols=[1], dtype=str)
        self.col = {c: self.num[:, k] for k, c in enumerate(c for c in self.header if c != "phase")}
        self.t = self.col["t"]

    def joints(self, prefix):
        return np.column_stack([self.col[f"{prefix}_{j}"] for j in DRIVES])


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    out = {}
    d = tmp_path_factory.mktemp("traj")
    for preset in ("paper", "short", "long"):
        path = d / f"{preset}.csv"
        r = coman("trajectory", "--preset", preset, "--output", str(path), "--json")
        assert r.returncode == 0, r.stderr
        out[preset] = Traj(path, json.loads(r.stdout))
    return out


@pytest.fixture(params=["paper", "short", "long"])
def traj(request, generated):
    return generated[request.param]


def test_help_lists_trajectory():
    r = coman("--help")
    assert r.returncode == 0 and "trajectory" in r.stdout


def test_presets_pass_every_check(traj):
    s = traj.s
    assert s["ok"] and all(s["checks"].values()), s["checks"]
    assert s["joint_limit_margin"]["worst_rad"] >= 0.05
    assert s["written"] == str(traj.path)
    for z in ("cart_table", "multibody_com", "multibody_full"):
        assert s["zmp_margin"][z]["worst_m"] >= 0.01


def test_file_format(traj):
    assert traj.header == COLUMNS
    assert len(traj.comments) >= 5
    text = "\n".join(traj.comments)
    for key in ("preset:", "parameters:", "gait:", "schedule:", "switching times t_d:",
                "margins:"):
        assert key in text
    assert traj.num.shape == (traj.s["samples"], len(COLUMNS) - 1)
    assert np.all(np.isfinite(traj.num))
    assert traj.s["samples"] == round(traj.s["duration_s"] * 1000) + 1
    np.testing.assert_allclose(traj.t, np.arange(len(traj.t)) / 1000.0, atol=1e-12)
    assert set(traj.phase) == {"DS", "LSS", "RSS"}
    body = traj.path.read_text().splitlines()[len(traj.comments) + 1]
    assert '"' not in body and " " not in body and body.split(",")[1] in ("DS", "LSS", "RSS")


def test_read_csv_helper(traj):
    cols, phase, num = tr.read_csv(traj.path)
    assert cols == COLUMNS and (phase == traj.phase).all()
    np.testing.assert_array_equal(num, traj.num)


def test_read_csv_refuses_an_empty_file(tmp_path):
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    with pytest.raises(ValueError, match=r"empty\.csv: not a trajectory file: empty"):
        tr.read_csv(empty)
    empty.write_text("# a comment\n")
    with pytest.raises(ValueError, match=r"empty\.csv: .*no column header"):
        tr.read_csv(empty)


def test_derivatives_match_the_numerical_derivative(traj):
    """5-point central differences of each column against the next derivative.  Away from
    lift-off / touch-down the match is limited by the 10 printed digits; at the switches q is
    C4 only (the swing polynomials), so q4 is compared there with a looser bound."""
    h = 1e-3
    switch = np.flatnonzero(traj.phase[1:] != traj.phase[:-1]) + 1
    far = np.ones(len(traj.t), bool)
    for k in switch:
        far[max(0, k - 3):k + 4] = False
    far = far[2:-2]
    limits = {("q", "qd"): (1e-6, 1e-6), ("qd", "qdd"): (1e-6, 1e-5), ("qdd", "q3"): (1e-6, 2e-4),
              ("q3", "q4"): (2e-6, 5e-2)}
    for (a, b), (tight, anywhere) in limits.items():
        y, d = traj.joints(a), traj.joints(b)
        fd = (-y[4:] + 8 * y[3:-1] - 8 * y[1:-3] + y[:-4]) / (12 * h)
        err = np.abs(fd - d[2:-2]) / np.abs(d).max(axis=0)
        assert err[far].max() < tight, (a, b, err[far].max())
        assert err.max() < anywhere, (a, b, err.max())


def test_starts_and_ends_at_rest(traj):
    for p in ("qd", "qdd", "q3"):
        x = traj.joints(p)
        assert np.abs(x[0]).max() < 1e-3 and np.abs(x[-1]).max() < 1e-3, p


def _polygon(phase, xl, xr):
    lo = np.where(phase == "LSS", xl, np.where(phase == "RSS", xr, np.minimum(xl, xr))) - 0.05
    hi = np.where(phase == "LSS", xl, np.where(phase == "RSS", xr, np.maximum(xl, xr))) + 0.09
    return lo, hi


def test_zmp_stays_in_the_support_polygon(traj):
    c, h = traj.col, 1e-3
    lo, hi = _polygon(traj.phase, c["left_sole_x"], c["right_sole_x"])
    x, z = c["com_x"], c["com_z"]
    xdd = np.gradient(np.gradient(x, h), h)
    zdd = np.gradient(np.gradient(z, h), h)
    zmps = {"file (multibody, with angular momentum)": c["zmp_x"],
            "cart-table of the planned CoM": x - traj.s["lipm_zc_m"] / G * xdd,
            "multibody CoM": x - z * xdd / (G + zdd)}
    for name, p in zmps.items():
        margin = np.minimum(p - lo, hi - p)[2:-2]
        assert margin.min() > 0.01, (name, margin.min())
    # the file's ZMP is the planned reference up to the correction's residual
    assert traj.s["multibody_zmp_vs_reference_max_m"] < 0.01


def test_feet_never_penetrate_and_the_swing_clears(traj):
    c = traj.col
    clearance = traj.s["parameters"]["clearance"]
    assert min(c["left_sole_z"].min(), c["right_sole_z"].min()) >= -1e-12
    ds = traj.phase == "DS"
    assert np.abs(c["left_sole_z"][ds]).max() == 0 and np.abs(c["right_sole_z"][ds]).max() == 0
    # the support sole is on the ground; every swing reaches the clearance height
    assert np.abs(c["left_sole_z"][traj.phase == "LSS"]).max() == 0
    assert np.abs(c["right_sole_z"][traj.phase == "RSS"]).max() == 0
    runs = np.split(np.arange(len(traj.t)), np.flatnonzero(traj.phase[1:] != traj.phase[:-1]) + 1)
    for r in runs:
        ph = traj.phase[r[0]]
        if ph != "DS":
            swing = c["right_sole_z"] if ph == "LSS" else c["left_sole_z"]
            assert swing[r].max() == pytest.approx(clearance, abs=1e-6)


def test_kinematics_against_the_model(traj, models):
    """Soles, foot pitch, upper-body pitch and whole-body CoM from the model's forward
    kinematics equal the file's columns (every 20th sample)."""
    lss, rss = models.model("LSS"), models.model("RSS")
    c = traj.col
    q = traj.joints("q")
    for k in range(0, len(traj.t), 20):
        rs = lss.frame_position("r_sole", q[k])
        assert rs[0] + c["left_sole_x"][k] == pytest.approx(c["right_sole_x"][k], abs=1e-8)
        assert rs[1] + c["left_sole_z"][k] == pytest.approx(c["right_sole_z"][k], abs=1e-8)
        assert abs(lss.frame_pitch("r_sole", q[k])) < 1e-8
        assert abs(lss.frame_pitch("upper_body", q[k])) < 1e-8
        com = lss.com(q[k])
        assert com[0] + c["left_sole_x"][k] == pytest.approx(c["com_x"][k], abs=1e-8)
        assert com[1] + c["left_sole_z"][k] == pytest.approx(c["com_z"][k], abs=1e-8)
        if traj.phase[k] == "RSS":  # the phase's own model gives the same CoM
            cr = rss.com(q[k][::-1])
            assert cr[0] + c["right_sole_x"][k] == pytest.approx(c["com_x"][k], abs=1e-8)
        lower, upper = lss.lower + 0.05, lss.upper - 0.05
        assert np.all(q[k] >= lower) and np.all(q[k] <= upper)
        assert q[k][1] > 0.1 and q[k][4] > 0.1  # knees flexed, away from the singularity


def test_ds_legs_equal_with_the_feet_side_by_side(traj, models):
    q = traj.joints("q")
    c = traj.col
    together = (traj.phase == "DS") & (c["left_sole_x"] == c["right_sole_x"])
    assert together[0] and together[-1]
    np.testing.assert_allclose(q[together][:, :3], q[together][:, :2:-1], atol=1e-9)
    ds = models.model("DS")
    k = int(np.flatnonzero(together)[-1])
    assert ds.com(q[k][:3])[0] + c["left_sole_x"][k] == pytest.approx(c["com_x"][k], abs=1e-8)


def test_phase_sequence(traj):
    runs = [traj.phase[0]] + [b for a, b in zip(traj.phase, traj.phase[1:]) if a != b]
    n = traj.s["steps"]
    expect = ["DS"]
    for i in range(n):
        expect += ["LSS" if i % 2 == 0 else "RSS", "DS"]
    assert runs == expect
    sw = traj.s["switching_times"]
    assert len(sw) == 2 * n
    assert [w["from"] + "->" + w["to"] for w in sw[:3]] == ["DS->LSS", "LSS->DS", "DS->RSS"]
    for w in sw:  # the file's phase column switches at t_d
        k = int(round(w["t_d"] * 1000))
        assert traj.phase[k] == w["to"] and traj.phase[k - 1] == w["from"]
    # single support: only the swing foot moves
    c = traj.col
    lss, rss = traj.phase == "LSS", traj.phase == "RSS"
    for r in np.split(np.flatnonzero(lss), np.flatnonzero(np.diff(np.flatnonzero(lss)) > 1) + 1):
        assert np.ptp(c["left_sole_x"][r]) == 0
    for r in np.split(np.flatnonzero(rss), np.flatnonzero(np.diff(np.flatnonzero(rss)) > 1) + 1):
        assert np.ptp(c["right_sole_x"][r]) == 0


def test_paper_preset(generated):
    s = generated["paper"].s
    assert s["duration_s"] == pytest.approx(10.0)
    assert s["com_travel_m"] == pytest.approx(0.98, abs=0.01)
    assert s["steps"] == 10
    assert s["step_advances_m"][1:-2] == pytest.approx([0.12] * 7)
    assert sum(s["step_advances_m"]) == pytest.approx(0.98)
    c = generated["paper"].col
    assert c["left_sole_x"][-1] == pytest.approx(0.98) == c["right_sole_x"][-1]
    text = "\n".join(generated["paper"].comments)
    assert "preset: paper" in text and "0.07 0.12" in text


def test_multibody_zmp_against_pinocchio(generated, urdf_path):
    """The file's zmp_x from the total ground reaction of Pinocchio's model: its CoM
    acceleration and rate of centroidal angular momentum (independent of our dynamics)."""
    tj = generated["short"]
    pm = ref.phase_models(str(urdf_path))
    q, v, a = tj.joints("q"), tj.joints("qd"), tj.joints("qdd")
    c = tj.col
    checked = 0
    for k in range(0, len(tj.t), 97):
        rss = tj.phase[k] == "RSS"
        model, _ = pm["RSS" if rss else "LSS"]
        data = model.createData()
        qq, vv, aa = (x[k][::-1] if rss else x[k] for x in (q, v, a))
        pin.computeCentroidalMomentumTimeVariation(model, data, qq, vv, aa)
        pin.centerOfMass(model, data, qq, vv, aa)
        m_moving = sum(model.inertias[i].mass for i in range(1, model.njoints))
        cm, am = data.com[0], data.acom[0]
        base = model.inertias[0]  # the support foot, fixed
        m = m_moving + base.mass
        dL_origin = data.dhg.angular[1] + m_moving * np.cross(cm, am)[1]
        com_x = (m_moving * cm[0] + base.mass * base.lever[0]) / m
        fz = m * G + m_moving * am[2]
        zmp = (m * G * com_x - dL_origin) / fz
        sole = c["right_sole_x"][k] if rss else c["left_sole_x"][k]
        assert zmp + sole == pytest.approx(c["zmp_x"][k], abs=2e-5), k
        checked += 1
    assert checked > 30


def test_impossible_request_is_refused(tmp_path):
    out = tmp_path / "bad.csv"
    r = coman("trajectory", "--preset", "short", "--step-length", "0.5", "--output", str(out))
    assert r.returncode == 1
    assert "refused" in r.stderr and "0.500 m apart" in r.stderr and "nothing written" in r.stderr
    assert "Traceback" not in r.stderr
    assert not out.exists() and not list(tmp_path.iterdir())


def test_failed_check_is_refused(tmp_path):
    out = tmp_path / "bad.csv"
    r = coman("trajectory", "--preset", "short", "--clearance", "0.2", "--output", str(out))
    assert r.returncode == 1 and "refused" in r.stderr and "leave the ground" in r.stderr
    assert not out.exists()


# ---- units -----------------------------------------------------------------------------


def test_preview_control_tracks_a_zmp_step():
    dt, zc, n_prev = 0.005, 0.34, 320
    gains = tr.preview_gains(dt, zc, G, n_prev)
    pref = np.where(np.arange(1200 + n_prev) * dt >= 2.0, 0.1, 0.0)
    states, zmp = tr.preview_control(pref, n_prev, 0.0, gains)
    assert abs(zmp[-1] - 0.1) < 1e-6 and abs(states[-1, 0] - 0.1) < 1e-5
    err = np.abs(zmp - pref[:1200])
    assert err.max() < 0.05 and err[400 + 60:].max() < 1e-3  # 0.3 s after the step
    # preview: the CoM starts moving before the step, the ZMP first goes backwards
    assert states[380, 0] > 1e-4 and zmp.min() < -1e-3


def test_smooth_primitives_vanish_to_the_fourth_derivative():
    from numpy.polynomial import Chebyshev
    from numpy.polynomial import polynomial as P
    # The module's functions themselves: on [0, 1] each is a polynomial of degree <= 10
    # (an exact fit through 41 samples), whose 1st..4th derivatives vanish at both ends
    # (a degree-7 smoothstep, 4th derivative 840 at 0, would fail); held outside [0, 1].
    s = np.linspace(0, 1, 41)
    for f, end in ((tr.smoothstep9, 1.0), (tr.bump10, 0.0)):
        fit = Chebyshev.fit(s, f(s), 10, domain=[0, 1])
        np.testing.assert_allclose(fit(s), f(s), rtol=0, atol=1e-12)
        assert f(0.0) == 0 and f(1.0) == pytest.approx(end, abs=1e-15)
        for d in range(1, 5):
            dc = fit.deriv(d)
            assert abs(dc(0.0)) < 1e-6 and abs(dc(1.0)) < 1e-6, (f.__name__, d)
        assert f(-0.5) == 0 and f(1.5) == pytest.approx(end, abs=1e-15)
    s9 = [0, 0, 0, 0, 0, 126, -420, 540, -315, 70]
    b10 = P.polypow([0, 4, -4], 5)
    s = np.linspace(0, 1, 11)
    np.testing.assert_allclose(tr.smoothstep9(s), P.polyval(s, s9), atol=1e-12)
    np.testing.assert_allclose(tr.bump10(s), P.polyval(s, b10), atol=1e-12)
    assert tr.bump10(0.5) == 1.0


def test_leg_ik_round_trip(models):
    kin = tr.Kinematics(models)
    lss = models.model("LSS")
    rng = np.random.default_rng(3)
    used = 0
    for _ in range(50):
        hip = (rng.uniform(-0.1, 0.1), rng.uniform(0.40, 0.48))
        left = (0.0, 0.0)
        right = (rng.uniform(-0.12, 0.12), rng.uniform(0.0, 0.04))
        q, el, er = kin.joints(hip, left, right)
        if max(el, er) > -1e-6:   # a leg at or beyond full stretch: no exact solution
            continue
        used += 1
        np.testing.assert_allclose(lss.frame_position("upper_body", q), hip, atol=1e-12)
        np.testing.assert_allclose(lss.frame_position("r_sole", q), right, atol=1e-12)
        assert abs(lss.frame_pitch("upper_body", q)) < 1e-12
        assert abs(lss.frame_pitch("r_sole", q)) < 1e-12
        assert q[1] > 0 and q[4] > 0
    assert used >= 40        # 48 of the 50 samples are within reach of both legs
