"""Issue 13: the shipped single-support B (LQR, PPDD) meets Table 7 within 15 % at every
joint and is stable over the walk's posture range, and it is what `coman tune --fit-table7`
chooses: the smallest link-velocity weight Q_qdot of lqr_tuning.QQDOT_GRID whose fitted
truncated set keeps max Re(eig) <= -1 1/s over those postures (with Q_qdot = 1 the
truncated set met Table 7 within 8 % but was unstable off the stance, +0.78 1/s)."""
import re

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
    g = gains_io.load()
    pr = posture_range.check(models, "B", {p: g[p]["B"] for p in ("DS", "LSS", "RSS")}, walk)
    assert pr["failures"] == []
    for phase in ("RSS", "LSS"):
        assert pr["postures"][phase]["count"] > 150
        assert pr["postures"][phase]["worst_max_real_eig"] <= -1.0, pr["postures"][phase]


def test_fit_chooses_the_first_q_qdot_stable_over_the_postures_and_ships_its_weights(models, walk, repo):
    """The search, one grid value at a time: with Q_qdot = 1 the fitted set is unstable over
    the postures (refused, the worst eigenvalue named); with 2.5 it keeps the margin, meets
    Table 7 within 15 %, and its fitted Q_q (rounded to four figures) are config/lqr.yaml's."""
    m = models.model("RSS")
    target = np.array(paper.TABLE7_PPDD["RSS"])
    target = np.array([target[np.argmax(m.S[:, i])] for i in range(m.dof)])

    def worst(g):
        gs = {"RSS": g, "LSS": _core.mirror_gains(g)}
        return max(posture_range.worst_posture(models, "B", p, gs[p], walk)[0] for p in gs)

    with pytest.raises(lt.TuningError, match=r"no Q_qdot of 1 keeps") as e:
        lt.fit_weights_over_postures(m, "RSS", target, [np.zeros(m.dof)], worst, 1.0, grid=(1.0,))
    assert float(re.search(r"\(worst: (\S+) 1/s\)", str(e.value)).group(1)) > 0.0   # unstable off the stance
    qq, qqd, d, bw, vpk, capped, w, tried = lt.fit_weights_over_postures(
        m, "RSS", target, [np.zeros(m.dof)], worst, 1.0, grid=(2.5,))
    assert qqd == 2.5 and w <= -1.0 and vpk <= m.voltage_limit
    assert np.all(np.abs(bw / target - 1.0) <= 0.15)
    shipped = yaml.safe_load((repo / "config" / "lqr.yaml").read_text())["RSS"]
    assert shipped["Q_qdot"] == qqd
    np.testing.assert_allclose(shipped["Q_q"], qq, rtol=5e-4)
