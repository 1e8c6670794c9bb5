"""The campaign runner's throughput and its overhead against a bare run of the same trials,
measured in one run, with where the time goes (docs/performance.md "Campaigns").

The same N cells (same spec, same seeds) are run three times, each into its own table:

  bare       in this process, one after another, no Dask: the trajectory planned once
             (campaign_trial.trajectory_text, as the runner's driver does), then
             campaign_trial.run_cell for each cell: the daemon walk (its own phases from
             coman_daemon --timing), the log read and analysed, the row;
  1 worker   campaign.run_campaign on a one-worker LocalCluster started beforehand
             (start_client: cluster start and the workers' imports are timed apart);
             the trajectory cache cleared first, so the runner plans it again, as bare did;
  2 workers  the same on two workers.

The rows of the three runs must be equal (RESULT_COLUMNS): the same cell gives the same row
in this process and on any worker.  Printed: trials/s of each; the runner's overhead
(t_runner - t_bare) / t_bare, with the cluster start excluded (the per-trial overhead: what
each further trial costs beyond its bare run) and included (this campaign's whole cost); the
phases of a trial, bare and on the worker; the runner's own time (driver, Dask scheduling and
serialisation: the 1-worker wall time minus its trials' time on the worker).  Not a test:
nothing about speed is asserted.

    .venv/bin/python bench/bench_campaign.py [--trials N] [--plant reduced] [--trajectory short]
"""
import argparse
import tempfile
import time
from pathlib import Path

from coman import campaign, campaign_trial


def spec(tmp: Path, n: int, plant: str, trajectory: str, duration) -> dict:
    p = tmp / "bench.yaml"
    p.write_text(f"campaign: bench\nplants: [{plant}]\ncontrollers: [A]\nimperfections: [paper-like]\n"
                 f"seeds: {n}\nbase_seed: 1000\ntrajectories: [{trajectory}]\n"
                 + (f"duration: {duration}\n" if duration else ""))
    return campaign.load_spec(p)


def phases(timings: list) -> dict:
    """Mean seconds per trial of each phase."""
    out = {}
    for t in timings:
        for k, v in t.items():
            out[k] = out.get(k, 0.0) + v / len(timings)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", type=int, default=8)
    ap.add_argument("--plant", default="reduced", choices=campaign.PLANTS)
    ap.add_argument("--trajectory", default="short", choices=campaign.TRAJECTORIES)
    ap.add_argument("--duration", type=float, default=None)
    a = ap.parse_args()
    n = a.trials
    campaign_trial.warm()   # this process imports what a trial needs, as each worker does at start
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        s = spec(tmp, n, a.plant, a.trajectory, a.duration)
        cells = campaign.cells(s)

        campaign_trial.trajectory_text.cache_clear()
        t0 = time.perf_counter()
        text = campaign_trial.trajectory_text(a.trajectory)
        t_traj = time.perf_counter() - t0
        bare_rows = [campaign_trial.run_cell(c, {a.trajectory: text}) for c in cells]
        bare = time.perf_counter() - t0
        assert all(r["status"] != "failed" for r in bare_rows), [r["error"] for r in bare_rows]
        ref = {r["key"]: tuple(r[k] for k in campaign.RESULT_COLUMNS) for r in bare_rows}

        res = {}
        for w in (1, 2):
            t0 = time.perf_counter()
            client, cluster = campaign.start_client(workers=w)
            start = time.perf_counter() - t0
            campaign_trial.trajectory_text.cache_clear()   # the runner plans the trajectory, as bare did
            prof = {}
            try:
                t0 = time.perf_counter()
                c = campaign.run_campaign(s, tmp / f"out{w}", client=client, progress=False, profile=prof)
                run = time.perf_counter() - t0
            finally:
                client.close()
                cluster.close()
            assert c["failed"] == 0 and c["ran"] == n, c
            rows = campaign.ResultsTable(tmp / f"out{w}").rows()
            same = all(tuple(r[k] for k in campaign.RESULT_COLUMNS) == ref[r["key"]] for r in rows)
            assert same and len(rows) == n, "a cell gave another row on the cluster than in this process"
            res[w] = {"start": start, "run": run, "timings": prof["trials"], "prof": prof}

    print(f"{n} trials ({a.plant} plant, {a.trajectory} trajectory"
          + (f" cut to {a.duration:g} s" if a.duration else "")
          + ", paper-like imperfections, controller A); rows equal in all three runs")
    print(f"  bare, in process : {bare:7.2f} s  {n / bare:6.3f} trials/s  (trajectory planned once: "
          f"{t_traj:.2f} s)")
    for w in (1, 2):
        r = res[w]
        print(f"  runner, {w} worker{'s' if w > 1 else ' '}: {r['run']:7.2f} s  {n / r['run']:6.3f} trials/s  "
              f"(+ cluster start {r['start']:.2f} s: {n / (r['run'] + r['start']):6.3f} trials/s)")
    r1 = res[1]
    print(f"runner overhead, 1 worker vs bare: {100 * (r1['run'] - bare) / bare:+.1f} % per trial (cluster "
          f"started), {100 * (r1['run'] + r1['start'] - bare) / bare:+.1f} % with the cluster start   "
          "(target <= 10 % per trial)")
    print(f"speed-up 2 workers / 1 worker: {r1['run'] / res[2]['run']:.2f}x")
    pb, pw = phases([r["timing"] for r in bare_rows]), phases(r1["timings"])
    print("per trial, mean s      bare    1 worker")
    for k in sorted(set(pb) | set(pw), key=lambda k: (k == "trial", k)):
        print(f"  {k:<18} {pb.get(k, 0.0):7.4f}  {pw.get(k, 0.0):7.4f}")
    in_tasks = sum(t["trial"] for t in r1["timings"])
    p1 = r1["prof"]
    dask = r1["run"] - in_tasks - p1["setup_s"] - p1["trajectory_s"] - p1["finish_s"]
    print(f"once per campaign: trajectory planning bare {t_traj:.3f} s, runner {p1['trajectory_s']:.3f} s; "
          f"runner's table read and git revision {p1['setup_s']:.3f} s, last flush and merge {p1['finish_s']:.3f} s")
    print(f"runner's Dask scheduling and serialisation (1 worker: wall - trials on the worker - the above): "
          f"{dask:.3f} s, {dask / n:.4f} s per trial")


if __name__ == "__main__":
    main()
