"""Issue 13: the shipped single-support B (LQR, PPDD) meets Table 7 within 15 % at every
joint and is stable over the walk's posture range, and it is what `coman tune --fit-table7`
chooses: the smallest link-velocity weight Q_qdot of lqr_tuning.QQDOT_GRID whose fitted
truncated set keeps max Re(eig) <= -lqr_tuning.POSTURE_MARGIN (1.5 1/s) over those postures (with Q_qdot = 1 the
truncated set met Table 7 within 8 % but was unstable off the stance, +0.78 1/s)."""
import re
import subprocess
import sys

import numpy as np
import pytest
import yaml

from coman import _core, gains_io, paper, posture_range
from coman import bandwidth as bwmod
from coman import lqr_tuning as lt


@pytest.fixture(scope="module")
def walk(models):
    return posture_range.walk_postures(models)


def test_shipped_single_support_b_meets_table7_within_15_percent(models):
    b = bwmod.bandwidths(models, gains_io.load())["B"]
    for phase in ("RSS", "LSS"):
        ours, ref = np.array(b["phases"][phase]["ours"]), np.array(b["phases"][phase]["paper"])
        rel = ours / ref - 1.0
        assert np.all(np.abs(rel) <= 0.15), f"{phase} B: {np.round(rel, 3)} of Table 7"
    np.testing.assert_allclose(b["phases"]["LSS"]["ours"], b["phases"]["RSS"]["ours"][::-1], rtol=1e-9)


def test_shipped_b_is_stable_over_the_walks_posture_range_with_the_fits_margin(models, walk):
    assert lt.POSTURE_MARGIN > 0
    g = gains_io.load()
    pr = posture_range.check(models, "B", {p: g[p]["B"] for p in ("DS", "LSS", "RSS")}, walk)
    assert pr["failures"] == []
    for phase in ("RSS", "LSS"):
        assert pr["postures"][phase]["count"] > 150
        assert pr["postures"][phase]["worst_max_real_eig"] <= -lt.POSTURE_MARGIN, pr["postures"][phase]


def test_fit_chooses_the_first_q_qdot_stable_over_the_postures_and_ships_its_weights(models, walk, repo):
    """The search, one grid value at a time: with Q_qdot = 1 the fitted set is unstable over
    the postures (refused, the worst eigenvalue named); with 3 it keeps the margin, meets
    Table 7 within 15 %, and its fitted Q_q (rounded to four figures) are config/lqr.yaml's."""
    m = models.model("RSS")
    target = np.array(paper.TABLE7_PPDD["RSS"])
    target = np.array([target[np.argmax(m.S[:, i])] for i in range(m.dof)])

    def worst(g):
        gs = {"RSS": g, "LSS": _core.mirror_gains(g)}
        return max(posture_range.worst_posture(models, "B", p, gs[p], walk)[0] for p in gs)

    with pytest.raises(lt.TuningError, match=r"no Q_qdot of 1 keeps") as e:
        lt.fit_weights_over_postures(m, "RSS", target, [np.zeros(m.dof)], worst, lt.POSTURE_MARGIN, grid=(1.0,))
    assert float(re.search(r"\(worst: (\S+) 1/s\)", str(e.value)).group(1)) > 0.0   # unstable off the stance
    qq, qqd, d, bw, vpk, capped, w, tried = lt.fit_weights_over_postures(
        m, "RSS", target, [np.zeros(m.dof)], worst, lt.POSTURE_MARGIN, grid=(3.0,))
    assert qqd == 3.0 and w <= -lt.POSTURE_MARGIN and vpk <= m.voltage_limit
    assert np.all(np.abs(bw / target - 1.0) <= 0.15)
    shipped = yaml.safe_load((repo / "config" / "lqr.yaml").read_text())["RSS"]
    assert shipped["Q_qdot"] == qqd
    np.testing.assert_allclose(shipped["Q_q"], qq, rtol=5e-4)


def test_b_walks_the_reduced_plant_with_the_per_leg_ds_law(tmp_path):
    """Why the fit asks 1.5 1/s of the posture range, not 1: with Q_qdot 2.5 (-1.04 1/s) B fell
    on the reduced plant with the per-leg DS law at 7.5 s, its switch jumps growing from step
    to step to 33 V (Q_qdot 2: 6.0 s, 57 V); with Q_qdot 3 (-1.55 1/s) it walks with steady
    jumps.  The paper walk, coman experiment walk's trial 0 (its noise seed, initial offset
    and walk start), bumpless transfer off."""
    from coman import analyze, logs
    from coman.daemon_proc import daemon_binary
    traj = tmp_path / "paper.csv"
    r = subprocess.run([sys.executable, "-m", "coman.cli", "trajectory", "--preset", "paper", "--output", str(traj)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    log = tmp_path / "w.lcmlog"
    subprocess.run([str(daemon_binary()), "--lcm-url", "memq://", "--plant", "reduced", "--mode", "walk",
                    "--trajectory", str(traj), "--controller", "B", "--log", str(log), "--ds-law", "per_leg",
                    "--sensor-noise", "1000", "--initial-offset",
                    "0.000128,0.000623,-0.000174,-0.001781,0.000173,-0.001854", "--walk-start", "0.0141",
                    "--bumpless", "off"], check=True, capture_output=True, timeout=600)
    m = analyze.metrics(logs.read(log))
    assert m.get("fall") is None, m["fall"]
    assert m["switches"]["count"] == 20
    assert m["switches"]["max_voltage_jump_V"] < 20.0, m["switches"]["jumps_V"]
