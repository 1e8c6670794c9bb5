"""Falls are first-class results (issue 11): `coman analyze` reports a fall with its time,
the step it happened in and its cause, from the log alone, within 0.1 s of the simulated
plant's own fall (which the daemon reports on stderr and the experiment runner keeps); a
walk that does not fall reports none; the report marks fallen runs and leaves them out of
the Table 9-10 averages with a count of the runs each average covers; the step experiment
runs on the contact plant.  One set of daemon runs serves every test (module fixture)."""
import json
import subprocess
import sys

import numpy as np
import pytest

import coman

from coman import analyze, experiment, falls, logs, report
from coman.daemon_proc import daemon_binary
from coman.msgs import controller_status_t


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """paper preset on the contact plant, controller A, the joint controllers alone (the CoP
    feedback layer off: with it the paper walk walks): exact feed-forward (falls at about
    4 s) and gravity compensation (walks); the short preset (walks); Fig. 2's step on the
    contact plant without the layer (tips over) and with it (stands)."""
    base = tmp_path_factory.mktemp("falls")
    out = {}
    for name, preset, ffs in (("paper", "paper", ["exact", "gravity"]), ("short", "short", ["exact"])):
        d = base / name
        (d / "logs").mkdir(parents=True)
        # the hand-set gains these outcomes were measured with (issue 13's A falls with gravity
        # compensation alone here: docs/experiments.md)
        study = str(coman.data_path("config", "gains-feedforward-study.yaml"))
        for r in experiment.run_walk(d, 2, ["contact"], ["A"], 1, preset, feedforwards=ffs,
                                     extra=("--no-cop-feedback", "--gains", study)):
            out[(name, r["feedforward"])] = r
    d = base / "step"
    (d / "logs").mkdir(parents=True)
    out["step"] = experiment.run_step(d, ["contact"], extra=("--no-cop-feedback",))[0]
    out["step_cop"] = experiment.run_step(d, ["contact"])[0]
    for r in out.values():
        r["metrics"] = analyze.metrics(logs.read(r["log"]))
    return out


def test_a_fall_is_reported_with_its_time_step_and_cause(runs):
    r = runs[("paper", "exact")]
    truth, f = r["plant_fall"], r["metrics"]["fall"]
    assert truth is not None, "the paper walk on the contact plant no longer falls with the joint controllers alone"
    assert f is not None and r["metrics"]["fell"]
    assert abs(f["time_s"] - truth["time_s"]) < 0.1
    assert f["detected_by"] == "FAULT_FALL"
    # the step: the phases the log shows up to the fall, counted from the walk's start
    lg = logs.read(r["log"])
    i = int(np.searchsorted(lg.t, f["time_s"]))
    seq = lg.phase[:i + 1]
    assert f["phase_index"] == int(np.count_nonzero(np.diff(seq)))
    assert f["phase"] == ("DS", "LSS", "RSS")[int(lg.phase[i])]
    assert f["swing"] == (f["phase_index"] + 1) // 2   # DS, swing, DS, swing, ...
    assert str(f["swing"]) in f["step"]
    # a cause found in the log, and its direction agrees with the plant's own (its
    # upper-body pitch bound: below = backwards)
    assert f["cause"] in ("cop_heel_edge", "cop_toe_edge"), f
    assert f["onset_s"] < f["time_s"] - falls.EDGE_MIN
    assert f["direction"] == ("backward" if "below" in truth["reason"] else "forward")
    # time and distance walked end at the fall
    assert r["metrics"]["time_walked_s"] == pytest.approx(f["walk_time_s"], abs=2e-3)
    assert 0.0 < r["metrics"]["distance_walked_m"] < 0.98


def test_analyze_json_and_text_carry_the_fall(runs):
    fallen, walked = runs[("paper", "exact")]["log"], runs[("short", "exact")]["log"]
    res = subprocess.run([sys.executable, "-m", "coman.cli", "analyze", "--json", fallen, walked],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    a, b = json.loads(res.stdout)
    for k in ("time_s", "step", "phase", "phase_index", "swing", "cause", "cause_text", "onset_s"):
        assert k in a["fall"], k
    assert b["fall"] is None and b["fell"] is False
    res = subprocess.run([sys.executable, "-m", "coman.cli", "analyze", fallen], capture_output=True,
                         text=True, timeout=120)
    assert "FELL at" in res.stdout and a["fall"]["step"] in res.stdout


def test_a_walk_that_does_not_fall_reports_none(runs):
    for key in (("short", "exact"), ("paper", "gravity")):
        r = runs[key]
        assert r["plant_fall"] is None, key
        assert r["metrics"]["fall"] is None, key
        assert r["metrics"]["time_walked_s"] > 3.8
    assert runs[("paper", "gravity")]["metrics"]["distance_walked_m"] == pytest.approx(0.98, abs=1e-6)


def test_logs_without_the_fall_bit_are_read_from_the_stopped_sensors(runs):
    """Older logs: the fallen plant stops stepping, its frames repeat and the daemon goes safe
    on FAULT_SENSOR_STALE; the fall is the last new frame."""
    r = runs[("paper", "exact")]
    old = logs.read(r["log"])
    for s in old.status:
        s.fault_flags &= ~controller_status_t.FAULT_FALL
    i, how = falls.fall_tick(old)
    assert "stale" in how.lower()
    assert abs(old.t[i] - r["plant_fall"]["time_s"]) < 0.1


def test_the_step_experiment_runs_on_the_contact_plant(runs):
    r = runs["step"]
    assert r["plant"] == "contact"
    f = r["metrics"]["fall"]
    assert r["plant_fall"] is not None and f is not None
    assert abs(f["time_s"] - r["plant_fall"]["time_s"]) < 0.1
    assert f["step"].startswith("balance")
    # With the CoP feedback layer (the default on the contact plant) the same step stands:
    # the layer leans the legs back and pitches the trunk so the CoP stays on the sole.
    c = runs["step_cop"]
    assert c["plant_fall"] is None and c["metrics"]["fall"] is None


def test_report_leaves_fallen_runs_out_of_the_averages(runs, tmp_path):
    """Table 9 and 10 average the runs that walked to the end and say how many they cover;
    the fallen run is listed with its fall.  (Two real logs, the fallen one and one that
    walked, filed as two trials of controller A.)"""
    fallen, walked = dict(runs[("paper", "exact")]), dict(runs[("paper", "gravity")])
    fallen["trial"], walked["trial"] = 0, 1
    walked["feedforward"] = "exact"
    step = runs["step"]
    report.write_report(tmp_path, [step, fallen, walked])
    md = (tmp_path / "report.md").read_text()
    assert "A (1 of 2 runs)" in md
    assert "1 of 2 runs walked to the end; 1 fell" in md
    table9 = md[md.index("### Table 9"):md.index("### Table 10")]
    w = walked["metrics"]["joint_error_rad"]
    for j in ("ankle", "knee", "hip"):
        assert f"| {j} | {w[j]:.4f} / " in table9   # the walked run alone
    assert f"**fell** at {fallen['metrics']['fall']['time_s']:.3f} s" in md
    assert "0.3 rad set-point steps in double support (controller A, contact plant)" in md
    assert "**The robot fell**" in md
    assert (tmp_path / "figures" / "fig2_step_contact.png").is_file()


def test_bad_feedforward_is_refused_in_one_line(tmp_path):
    r = subprocess.run([sys.executable, "-m", "coman.cli", "experiment", "walk", "--feedforward", "gravity+spring",
                        "--out", str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--feedforward: 'gravity+spring': expected exact, gravity, none" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "logs").exists()
    r = subprocess.run([str(daemon_binary()), "--feedforward", "gravity+spring", "--print-config"],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 2 and "feedforward (--feedforward)" in r.stderr and "'spring' unknown" in r.stderr
