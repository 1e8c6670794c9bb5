"""The paper's experiments through coman_daemon on the simulated robot: pushes recovered and
a large push reported as a fall, a short walk completed with the FSM in order, and the
main job's report written."""
import json
import subprocess
import sys

import numpy as np
import pytest

from coman import DRIVES, analyze, logs
from coman.daemon_proc import daemon_binary


def cli(*args, timeout=600):
    r = subprocess.run([sys.executable, "-m", "coman.cli", *map(str, args)], capture_output=True,
                       text=True, timeout=timeout)
    assert r.returncode == 0, r.stdout + r.stderr
    return r


def test_rear_pushes_paper_forces_and_speeds(tmp_path):
    """Sec. 5.1 under controller A: the paper's 5-25 N as 0.2 s hand pushes are withstood on
    the contact plant; shoves sized for its 0.2-0.6 m/s initial CoM speeds (each plant's own
    force) are withstood on the reduced plant (the paper's own model: feet bolted); on the
    contact plant 0.2-0.4 m/s are withstood (0.3 and 0.4 m/s with a recovery step: beyond the
    capture-point bound of a 0.09 m toe no ankle strategy stops the CoM) and the fastest tips
    the robot over all the same: the fall is reported and the daemon goes safe."""
    cli("experiment", "push", "--out", tmp_path)
    runs = json.loads((tmp_path / "runs.json").read_text())
    res = {}
    for r in runs:
        lg = logs.read(r["log"])
        assert np.abs(lg.volts).max() <= 24.0
        pm = analyze.push_metrics(lg, r["push_start_s"], r["push_duration_s"])
        res[(r["series"], r["plant"], r["v0_target_m_s"] or r["force_N"])] = (r, pm, lg)

    forces = [k for k in res if k[0] == "forces"]
    assert sorted(k[2] for k in forces) == [5, 10, 15, 20, 25]
    for k in forces:
        r, pm, lg = res[k]
        assert not pm["fell"] and lg.mode[-1] == 2, f"{k}: fell"        # still balancing
        assert pm["cop_excursion_m"] > 0.002                             # the push moved it
        assert pm["recovery_s"] < 3.0
        assert not pm["stepped"], f"{k}: stepped"                         # in place
    speeds = [res[("forces", "contact", F)][1]["peak_com_speed_m_s"] for F in (5, 10, 15, 20, 25)]
    assert all(b > a for a, b in zip(speeds, speeds[1:]))            # harder pushes, faster CoM

    for v in (0.2, 0.3, 0.4, 0.5, 0.6):
        for plant in ("reduced", "contact"):   # each plant's own force (coman.shove), its truth
            assert res[("speeds", plant, v)][0]["v0_sized_m_s"] == pytest.approx(v, rel=0.01)
        r, pm, lg = res[("speeds", "reduced", v)]
        assert pm["peak_com_speed_m_s"] == pytest.approx(v, rel=0.1)      # the shove was sized right
        assert not pm["fell"] and lg.mode[-1] == 2, f"reduced {v} m/s: fell"
        assert pm["recovery_s"] < 3.0
    # The contact plant: 0.2-0.4 m/s recovered, 0.2 in place, 0.4 with a step (each controller:
    # tests/python/test_push_recovery.py); 0.5 reported as it comes out.
    for v in (0.2, 0.3, 0.4):
        r, pm, lg = res[("speeds", "contact", v)]
        assert not pm["fell"] and lg.mode[-1] == 2, f"contact {v} m/s: fell"
        print(f"contact {v} m/s: recovered in {pm['recovery_s']:.2f} s" + (" after a step" if pm["stepped"] else ""))
    assert not res[("speeds", "contact", 0.2)][1]["stepped"]
    assert res[("speeds", "contact", 0.4)][1]["stepped"]
    print("contact 0.5 m/s: " + ("fell" if res[("speeds", "contact", 0.5)][1]["fell"] else "recovered"))
    fast = res[("speeds", "contact", 0.6)]
    assert fast[1]["fell"]
    assert fast[2].status[-1].fault_flags & 2     # the plant stopped: stale sensors, fall reported
    assert fast[2].mode[-1] == 4                  # safe mode
    # The bound it broke: an ankle strategy stops a CoM at speed v only if its capture point
    # x + v / omega stays on the sole (toe 0.09 m ahead of the ankle, CoM over the ankle).
    from coman import sim
    tr = sim.make_plant("contact").truth()
    omega = np.sqrt(9.81 / tr["com"][1])
    bound = omega * (0.09 - (tr["com"][0] - tr["left"]["sole"][0]))
    print(f"capture-point bound: CoM {tr['com'][1]:.3f} m high, "
          f"{1e3 * (tr['com'][0] - tr['left']['sole'][0]):.1f} mm ahead of the ankle, "
          f"toe 0.09 m: v <= {bound:.2f} m/s")
    assert 0.2 < bound < 0.6


@pytest.mark.parametrize("plant", ["reduced", "contact"])
def test_short_walk_on_both_plants(tmp_path, plant):
    traj = tmp_path / "short.csv"
    cli("trajectory", "--preset", "short", "--output", traj)
    for ctrl in "ABC":
        log = tmp_path / f"walk_{ctrl}.lcmlog"
        subprocess.run([str(daemon_binary()), "--lcm-url", "memq://", "--plant", plant, "--mode", "walk",
                        "--trajectory", traj, "--controller", ctrl, "--log", log], check=True, capture_output=True)
        lg = logs.read(log)
        m = analyze.metrics(lg)
        # docs/experiments.md (sensor plausibility): the fastest link, from the logged link
        # positions (backward differences), and how long it stays above half that speed.
        qd = np.abs(np.diff(lg.q, axis=0) / np.diff(lg.t)[:, None])
        k, j = np.unravel_index(np.argmax(qd), qd.shape)
        above = qd[:, j] > 0.5 * qd[k, j]
        a, b = k, k
        while a > 0 and above[a - 1]:
            a -= 1
        while b + 1 < len(above) and above[b + 1]:
            b += 1
        print(f"[{plant}, {ctrl}] peak link speed {qd[k, j]:.1f} rad/s ({DRIVES[j]}, phase "
              f"{lg.phase[k + 1]}, t = {lg.t[k + 1] - lg.t[0]:.3f} s), above half of it for "
              f"{1e3 * (lg.t[b + 1] - lg.t[a]):.0f} ms")
        assert m["voltage"]["peak_V"] <= 24.0
        assert m["loop"]["fault_flags"] & (2 | 1) == 0               # no fall, no sensor fault
        assert m["switches"]["sequence"][:5] == [0, 1, 0, 2, 0]     # DS -> LSS -> DS -> RSS -> DS
        assert m["switches"]["count"] == 8
        # Bumpless at the motors: what reaches them at a switch tick is one tick's ordinary
        # change of the output (0.98 V with the Routh-tuned A of config/gains.yaml), within the
        # 1 V/tick slew limit and far below the raw controller jump it replaces.
        assert m["switches"]["max_applied_jump_V"] <= 1.0 + 1e-9
        assert m["switches"]["max_applied_jump_V"] < 0.5 * m["switches"]["max_voltage_jump_V"]
        assert max(m["joint_error_rad"].values()) < 0.1


def test_ten_second_walk_on_the_contact_plant(tmp_path):
    """The `long` preset, bench/run_plant's 10 s closed-loop walk, is walked to the end."""
    traj = tmp_path / "long.csv"
    cli("trajectory", "--preset", "long", "--output", traj)
    log = tmp_path / "long.lcmlog"
    subprocess.run([str(daemon_binary()), "--lcm-url", "memq://", "--plant", "contact", "--mode", "walk",
                    "--trajectory", traj, "--controller", "A", "--log", log], check=True, capture_output=True)
    m = analyze.metrics(logs.read(log))
    # Every fault but the switching-condition warning (256): on this plant the FT-driven
    # switches (the default) come at the t_s bound, where eq. (27) is not met (docs/daemon.md).
    assert m["loop"]["fault_flags"] & ~256 == 0
    assert m["switches"]["count"] == 28 and m["duration_s"] > 9.85


def test_unknown_controller_is_refused(tmp_path):
    r = subprocess.run([sys.executable, "-m", "coman.cli", "experiment", "walk", "--controllers", "A,X",
                        "--out", str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "--controllers: unknown controller 'X'" in r.stderr
    assert "Traceback" not in r.stderr and not (tmp_path / "logs").exists()   # refused before any run


def test_main_job_writes_logs_and_report(tmp_path):
    """The main job with compressed logs (scripts/run --full's choice): the report is drawn
    from the .lcmlog.gz files and says they are complete."""
    cli("experiment", "all", "--trials", "1", "--controllers", "A,B", "--logs", "compressed", "--out", tmp_path)
    assert (tmp_path / "report.md").stat().st_size > 2000
    assert (tmp_path / "report.html").read_text().startswith("<!doctype html>")
    text = (tmp_path / "report.md").read_text()
    for needle in ("Table 4", "Table 7", "Table 9", "Table 10", "Fig. 5", "Every log is complete: 25 runs",
                   "Fig. 5 (below)", "Switching (eqs. 24-27", "Coverage of each average", "Fig. 13"):
        assert needle in text
    html_text = (tmp_path / "report.html").read_text()
    assert "`" not in html_text and "<code>" in html_text          # no raw backticks
    # every switch of every walk listed beside the stiction band
    sw = (tmp_path / "switches_reduced.md").read_text()
    assert sw.count("| A |") + sw.count("| B |") >= 2 * 8
    # step on each plant, 5 force pushes, 5 speed shoves on each plant, a multiple push on
    # each plant, one walk per controller and plant, and one per controller on the contact plant
    # with the CoP layer off (issue 11: the joint-tracking-only runs and where they fall)
    assert len(list((tmp_path / "logs").glob("*.lcmlog.gz"))) == 2 + 5 + 2 * 5 + 2 + 2 * 2 + 2
    assert len(list((tmp_path / "logs").glob("walk_*_contact_no_cop_00.lcmlog.gz"))) == 2
    off = text[text.index("## Walking on the contact plant, CoP feedback layer off"):]
    assert "**fell** at" in off.split("### Table 9")[0]         # where they fall, with time and step
    assert not list((tmp_path / "logs").glob("*.lcmlog"))
    assert "jump-free" not in text      # the jump-free walk set is --full's only (issue 13)
    assert len(list((tmp_path / "figures").glob("*.png"))) >= 5
    assert len(list((tmp_path / "animations").glob("*.gif"))) == 2 * 2    # each walk, animated
    assert text.count("](animations/walk_") == 2 * 2


def _strict(text):
    def refuse(name):
        raise ValueError(f"not JSON: {name}")
    return json.loads(text, parse_constant=refuse)


def test_step_with_compressed_and_without_logs(tmp_path):
    import gzip
    from pathlib import Path
    from coman import strict_json
    c = tmp_path / "compressed"
    r = cli("experiment", "step", "--plants", "reduced", "--logs", "compressed", "--out", c)
    assert "logs (compressed): 1 files" in r.stdout and "MB as the daemon wrote them" in r.stdout
    run = _strict((c / "runs.json").read_text())[0]
    log = Path(run["log"])
    assert log.name == "step_A_reduced.lcmlog.gz" and [p.name for p in (c / "logs").iterdir()] == [log.name]
    assert run["metrics"]["log_gaps"]["missing_ticks"] == 0 and run["metrics"]["ticks"] >= 4000
    plain = tmp_path / "plain.lcmlog"
    plain.write_bytes(gzip.decompress(log.read_bytes()))
    from_plain = strict_json.finite(analyze.metrics(logs.read(plain)))
    from_plain["log"] = str(log)
    assert from_plain == run["metrics"]                     # the same numbers as from the plain log
    n = tmp_path / "none"
    r = cli("experiment", "step", "--plants", "reduced", "--logs", "none", "--out", n)
    assert "deleted after the analysis" in r.stdout
    run_n = _strict((n / "runs.json").read_text())[0]
    assert run_n["log"] is None and not list((n / "logs").iterdir())
    assert run_n["metrics"]["joint_error_rad"] == run["metrics"]["joint_error_rad"]   # deterministic
    rep = subprocess.run([sys.executable, "-m", "coman.cli", "report", str(n)], capture_output=True,
                         text=True, timeout=120)
    assert rep.returncode == 2 and "--logs none" in rep.stderr and "Traceback" not in rep.stderr


def test_force_driven_phase_switching_on_the_contact_plant(tmp_path):
    """walk.switch_on = forces: every switch happens inside [t_d - early, t_d + max delay],
    on the measured foot loads or, at the latest, forced at the bound (reported)."""
    traj = tmp_path / "short.csv"
    cli("trajectory", "--preset", "short", "--json", "--output", traj)
    t_d = [float(x.split("(")[0]) for x in
           next(l for l in traj.read_text().splitlines() if l.startswith("# switching times t_d:"))
           .split(":", 1)[1].split()]
    log = tmp_path / "walk.lcmlog"
    subprocess.run([str(daemon_binary()), "--lcm-url", "memq://", "--plant", "contact", "--mode", "walk",
                    "--trajectory", traj, "--controller", "B", "--switch-on", "forces", "--log", log],
                   check=True, capture_output=True)
    m = analyze.metrics(logs.read(log))
    assert m["switches"]["sequence"] == [0, 1, 0, 2, 0, 1, 0, 2, 0]
    for t_sw, td in zip(m["switches"]["times_s"], t_d):
        assert td - 0.05 - 1e-3 <= t_sw <= td + 0.05 + 2e-3
    assert m["loop"]["fault_flags"] & (1 | 2) == 0


def _walk_run(plant, c, trial, jumps, applied, err, fell=False, n_viol=0, walk_set=None):
    r = {"experiment": "walk", "plant": plant, "controller": c, "trial": trial, "bumpless": "off",
         "ds_law": "per_leg" if walk_set else "auto", "ds_feedforward": "whole_body" if walk_set else "paper",
         "gain_blend": 0.05 if walk_set else 0.0,
         "metrics": {"switches": {"jumps_V": jumps, "applied_jumps_V": applied,
                                  "violations": [{"time_s": 1.0, "margin": -0.01}] * n_viol},
                     "joint_error_rad": dict(zip(("ankle", "knee", "hip"), err)),
                     "fall": {"time_s": 2.0} if fell else None}}
    if walk_set:
        r["walk_set"] = walk_set
    return r


def test_the_report_sets_the_jump_free_walks_beside_the_paper_law_ones():
    """Issue 13: from a tiny input the report's section gives, per set, controller and plant, the
    raw jumps against the 0.8-1.2 V band, the applied step, the eq. (27) violations and Table 9
    over the runs that walked, with the B vs A vs C ordering per set."""
    from coman import report_jump_free as jf
    paper_set = [_walk_run("reduced", "A", 0, [1.0, 3.0, 5.0], [1.0, 1.0, 1.0], (0.02, 0.03, 0.04), n_viol=2),
                 _walk_run("reduced", "B", 0, [0.9, 1.1], [1.0, 0.5], (0.01, 0.02, 0.03)),
                 _walk_run("reduced", "B", 1, [9.0], [1.0], (0.5, 0.5, 0.5), fell=True),
                 _walk_run("reduced", "C", 0, [2.0], [1.0], (0.03, 0.04, 0.05))]
    free = [_walk_run("reduced", c, 0, [0.0, 0.0], [0.1, 0.2], e, walk_set=jf.JUMP_FREE_SET)
            for c, e in (("A", (0.01, 0.01, 0.01)), ("B", (0.02, 0.02, 0.02)), ("C", (0.03, 0.03, 0.03)))]
    assert not any(jf.is_jump_free(r) for r in paper_set) and all(jf.is_jump_free(r) for r in free)
    text = "\n".join(jf.section(paper_set, free))
    assert "| reduced | A | paper law | 3 | 1.00 / 3.00 / 5.00 | 1 of 3 | 1 of 3 | 1.00 | 2 |" in text
    assert "| reduced | B | paper law | 3 | 0.90 / 1.10 / 9.00 | 2 of 3 | 2 of 3 | 1.00 | 0 |" in text
    assert "| reduced | B | jump-free | 2 | 0.00 / 0.00 / 0.00 | 2 of 2 | 0 of 2 | 0.20 | 0 |" in text
    # Table 9: B's fallen trial left out of its average, the count beside it
    assert "0.0100 / 0.0200 / 0.0300 (1 of 2)" in text
    assert "reduced plant, paper law set: ankle B < A < C; knee B < A < C; hip B < A < C: the paper's " \
           "B < A < C holds at every joint." in text
    assert "reduced plant, jump-free set: ankle A < B < C; knee A < B < C; hip A < B < C: the paper's " \
           "B < A < C does not hold at every joint." in text
    assert "ds_law per_leg, ds_feedforward whole_body, gain_blend 0.05 s, bumpless off" in text
    assert jf.section(paper_set, []) == []      # no jump-free set (the quick report): no section
