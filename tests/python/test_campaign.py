"""coman campaign (campaign.py) on Dask: a small campaign on a two-worker LocalCluster and its
resume; a real `dask scheduler` and two `dask worker` processes on loopback with one worker
killed mid-campaign and no result lost; the same cell giving the same row on any worker;
spec errors naming the file and field.  Trials are short (reduced plant, the short walk cut
to 1.5 s) so that the file stays lean."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from coman import campaign, campaign_analysis

SMALL = """campaign: test-small
plants: [reduced]
controllers: [A, B]
imperfections: [paper-like]
seeds: {seeds}
trajectories: [short]
duration: 1.5
"""


def spec_file(tmp_path, text, name="spec.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def result(row):
    return {k: row[k] for k in ("key", "seed", "controller") + campaign.RESULT_COLUMNS}


def test_spec_errors_name_the_file_and_field(tmp_path):
    cases = {"campaign: x\ncontrollers: [A, D]\n": "controllers: 'D' is not one of A, B, C",
             "campaign: x\nseeds: 0\n": "seeds: expected a count >= 1",
             "campaign: x\nimperfections: [robot-like]\n": "imperfections[0]: 'robot-like' is not a preset",
             "campaign: x\nimperfections: [{name: s, seed: 3}]\n": "imperfections[0]: seed: the campaign sets",
             "campaign: x\npushes: [{magnitude: 10}]\n": "pushes[0]: magnitude, start and duration must be numbers",
             "campaign: x\ndesign: random\n": "draws: the random design needs",
             "campaign: x\ntrials: 3\n": "unknown field 'trials'",
             "controllers: [A]\n": "campaign: expected the campaign's name"}
    for text, msg in cases.items():
        p = spec_file(tmp_path, text)
        with pytest.raises(campaign.SpecError) as e:
            campaign.load_spec(p)
        assert str(e.value).startswith(str(p)) and msg in str(e.value), (text, str(e.value))
    # Through the command line: one line, exit 2.
    r = subprocess.run([sys.executable, "-m", "coman.cli", "campaign", str(p), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "campaign: expected the campaign's name" in r.stderr and "Traceback" not in r.stderr


def test_grid_and_random_designs_pair_the_controllers(tmp_path):
    grid = campaign.cells(campaign.load_spec(spec_file(tmp_path, SMALL.format(seeds=3))))
    assert len(grid) == 6 and len({c["key"] for c in grid}) == 6
    conds = {}
    for c in grid:
        conds.setdefault(c["condition"], []).append(c["controller"])
    assert sorted(map(sorted, conds.values())) == [["A", "B"]] * 3   # each condition under both
    rnd = spec_file(tmp_path, SMALL.format(seeds=1) + "design: random\ndraws: 4\nbase_seed: 9\n"
                    "pushes: [none, {magnitude: 20, start: 1.0, duration: 0.1}]\n", "r.yaml")
    a, b = campaign.cells(campaign.load_spec(rnd)), campaign.cells(campaign.load_spec(rnd))
    assert [c["key"] for c in a] == [c["key"] for c in b] and len(a) == 8   # reproducible draw
    assert sorted({c["seed"] for c in a}) == [9, 10, 11, 12]


def test_local_cluster_campaign_resumes_and_rows_are_reproducible(tmp_path):
    """Two workers; then the spec grows by one seed and only the new cells run; a cell run
    in this process gives the row the cluster gave."""
    out = tmp_path / "out"
    spec = campaign.load_spec(spec_file(tmp_path, SMALL.format(seeds=2)))
    c1 = campaign.run_campaign(spec, out, workers=2, progress=False)
    assert c1 == {"cells": 4, "skipped": 0, "ran": 4, "fell": 0, "failed": 0}
    rows = campaign.ResultsTable(out).rows()
    assert len(rows) == 4 and {r["status"] for r in rows} == {"ok"}
    assert all(r["git_revision"] and r["campaign"] == "test-small" for r in rows)
    assert (out / campaign.RESULTS).exists() and not list((out / "results.parts").glob("*.parquet"))
    # The imperfections make trials differ: two seeds, two different errors under A.
    a = sorted(r["ankle_rad"] for r in rows if r["controller"] == "A")
    assert a[0] != a[1]

    spec2 = campaign.load_spec(spec_file(tmp_path, SMALL.format(seeds=3), "spec2.yaml"))
    c2 = campaign.run_campaign(spec2, out, workers=2, progress=False)
    assert c2["skipped"] == 4 and c2["ran"] == 2
    rows2 = campaign.ResultsTable(out).rows()
    assert len(rows2) == 6 and sorted(r["seed"] for r in rows2) == [1, 1, 2, 2, 3, 3]
    old = {r["key"]: result(r) for r in rows}
    assert all(result(r) == old[r["key"]] for r in rows2 if r["key"] in old)

    # The same cell in this process: the same row.
    cell = campaign.cells(spec)[0]
    here = campaign.run_cell(cell)
    assert result(here) == next(result(r) for r in rows if r["key"] == cell["key"])
    assert here["worker"] != next(r["worker"] for r in rows if r["key"] == cell["key"])

    # The analysis of the table: intervals, pairs and the ordering sentence.
    md = (campaign_analysis.write(out, rows2)).read_text()
    assert "B-A (rad)" in md and "3 pairs" in md and "fall rate" in md
    assert (out / "figures").is_dir() and any((out / "figures").glob("campaign_joint_error_*.png"))


def children(pid):
    """Child processes of pid, whichever of its threads started them."""
    out = []
    for t in Path(f"/proc/{pid}/task").glob("*"):
        try:
            out += [int(x) for x in (t / "children").read_text().split()]
        except OSError:
            pass
    return out


def test_real_scheduler_two_workers_one_killed_mid_campaign(tmp_path):
    """dask scheduler + two dask worker processes on 127.0.0.1, the campaign through
    --scheduler; the first worker is killed (SIGKILL, with its daemon) while it runs a trial:
    every cell still ends in the table, none failed."""
    dask = Path(sys.executable).parent / "dask"
    sched_file = tmp_path / "scheduler.json"
    env = dict(os.environ, DASK_DISTRIBUTED__WORKER__DAEMON="False")
    procs = []

    def start(*args):
        p = subprocess.Popen([str(dask), *args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
                             start_new_session=True)
        procs.append(p)
        return p
    try:
        start("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard", "--scheduler-file",
              str(sched_file))
        for _ in range(300):
            if sched_file.exists() and sched_file.stat().st_size:
                break
            time.sleep(0.1)
        import json
        addr = json.loads(sched_file.read_text())["address"]
        assert addr.startswith("tcp://127.0.0.1:")
        workers = [start("worker", addr, "--nthreads", "1", "--no-nanny", "--no-dashboard", "--host", "127.0.0.1")
                   for _ in range(2)]
        spec = spec_file(tmp_path, SMALL.format(seeds=3).replace("test-small", "test-kill"))
        out = tmp_path / "out"
        run = subprocess.Popen([sys.executable, "-m", "coman.cli", "campaign", str(spec), "--out", str(out),
                                "--scheduler", addr, "--no-progress"], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
        killed = False
        deadline = time.time() + 120
        while time.time() < deadline and run.poll() is None and not killed:
            # The worker's trial: a coman_daemon among its children.
            for c in children(workers[0].pid):
                try:
                    if "coman_daemon" in Path(f"/proc/{c}/cmdline").read_text():
                        os.killpg(workers[0].pid, signal.SIGKILL)
                        killed = True
                        break
                except OSError:
                    pass
            time.sleep(0.02)
        assert killed, "the first worker never ran a trial"
        so, se = run.communicate(timeout=300)
        assert run.returncode == 0, so + se
        rows = campaign.ResultsTable(out).rows()
        assert len(rows) == 6 and {r["status"] for r in rows} == {"ok"}, rows
        assert len({r["key"] for r in rows}) == 6
        survivors = {r["worker"].split(":")[1] for r in rows}
        assert str(workers[1].pid) in survivors
    finally:
        for p in procs:
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.wait(timeout=30)


def test_trajectory_is_shipped_by_content_and_equals_the_cli_file(tmp_path):
    """The driver plans a preset in process (campaign_trial.trajectory_text); a worker keeps
    one file per distinct text (named by its SHA-1): the text is what `coman trajectory`
    writes, so a trial reads the same reference wherever it runs."""
    from coman import campaign_trial
    cli = tmp_path / "short.csv"
    r = subprocess.run([sys.executable, "-m", "coman.cli", "trajectory", "--preset", "short", "--output", str(cli)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    text = campaign_trial.trajectory_text("short")
    assert text == cli.read_text()
    f1, f2 = campaign_trial.trajectory_file(text), campaign_trial.trajectory_file(text)
    assert f1 == f2 and Path(f1).read_text() == text
    other = campaign_trial.trajectory_file(text + "# another\n")
    assert other != f1 and Path(f1).read_text() == text


def test_a_trial_reports_where_its_time_went(tmp_path):
    """run_cell's row["timing"]: the daemon's own phases (coman_daemon --timing), its process
    and the analysis, which add up to no more than the trial."""
    spec = campaign.load_spec(spec_file(tmp_path, SMALL.format(seeds=1).replace("duration: 1.5", "duration: 0.3")))
    row = campaign.run_cell(campaign.cells(spec)[0])
    assert row["status"] == "ok", row["error"]
    t = row["timing"]
    for k in ("trajectory", "daemon_config", "daemon_models", "daemon_trajectory", "daemon_setup", "daemon_run",
              "daemon_flush", "daemon_process", "analysis", "trial"):
        assert k in t and t[k] >= 0.0, (k, t)
    assert sum(v for k, v in t.items() if k != "trial") <= t["trial"] + 1e-6
    from coman import campaign_trial
    p = campaign_trial.daemon_phases("x\ncoman_daemon: timing: config 1.500 ms, run 2000.000 ms\n")
    assert p == {"config": 0.0015, "run": 2.0} and campaign_trial.daemon_phases("no timing\n") == {}
