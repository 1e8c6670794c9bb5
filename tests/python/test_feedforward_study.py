"""Why the exact feed-forward falls where gravity compensation walks (issue 11,
docs/experiments.md): on the paper walk on the contact plant, controller A, the exact
feed-forward falls; without its motor-damping term (D thd_d) it walks; with the position
gain halved in double support only it walks; gravity compensation with that term added
falls.  The cases of `coman experiment feedforward` that carry the finding."""
import pytest

from coman import feedforward_study as study


def case(label):
    return next(k for k, c in enumerate(study.CASES) if c[0] == label)


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    labels = ["exact (eqs. C1-C2)", "exact without motor-damping (D thd_d)", "exact, DS K_m1 x 0.5",
              "gravity + rates + motor-damping", "exact, SS K_m1 x 0.5"]
    res = study.run_study(tmp_path_factory.mktemp("ff"), 2, cases=[case(l) for l in labels],
                          controllers="A", trajectory_measures_too=False)
    return {study.CASES[r["case"]][0]: r for r in res["runs"]}


def test_the_exact_feed_forward_falls_in_the_fourth_step(result):
    f = result["exact (eqs. C1-C2)"]["fall"]
    assert f is not None and 3.9 < f["time_s"] < 4.3 and f["swing"] == 4


def test_the_motor_damping_term_decides(result):
    assert result["exact without motor-damping (D thd_d)"]["fall"] is None
    assert result["gravity + rates + motor-damping"]["fall"] is not None


def test_the_double_support_gain_decides(result):
    walks, falls = result["exact, DS K_m1 x 0.5"], result["exact, SS K_m1 x 0.5"]
    assert walks["fall"] is None and falls["fall"] is not None
    # softer in DS: the feet pitch less against each other there, and the joints track better
    exact = result["exact (eqs. C1-C2)"]
    assert walks["relative_foot_pitch_max_rad"] < 0.6 * exact["relative_foot_pitch_max_rad"]
    assert walks["joint_error_3_swings_rad"] < exact["joint_error_3_swings_rad"]
