"""The campaign runner's throughput and its overhead against a bare run of the same trials,
measured in one run, with where a trial's time goes (docs/performance.md "Campaigns").

"Bare" is the same trial in this process, no Dask: campaign_trial.run_cell, i.e. the daemon
walk (a coman_daemon process on simulated time: config, models, trajectory parsing, plant and
loop set-up, the run, the log flush, from its --timing line), the log read and analysed, the
row.  The trajectory a trial needs is planned once per campaign, on both sides.

1. Per trial, interleaved (the machine is shared: bare and runner alternate in rounds so
   that load from elsewhere falls on both): a LocalCluster of W workers is started once
   (start_client, timed apart); in each of --rounds rounds, --per-round new cells are run
   bare, one after another, and through campaign.run_campaign on that cluster (its table
   read, the Dask tasks, the parts written, the merge), in alternating order.  The
   runner's time is run_campaign's "trials_s" (first task submitted to last row received)
   and, separately, its whole call (with the table and git-revision work of each
   campaign).  Overhead = runner / bare - 1, summed over the rounds.  The rows must equal.
2. The whole campaign, as `coman campaign` runs it: --trials cells bare (planning
   included) and through run_campaign starting and closing its own cluster (planning
   overlapped with the cluster start), for 1 and 2 workers.

Not a test: nothing about speed is asserted.

    .venv/bin/python bench/bench_campaign.py [--rounds 3] [--per-round 8] [--trials 16]
        [--plant reduced] [--trajectory short]
"""
import argparse
import tempfile
import time
from pathlib import Path

from coman import campaign, campaign_trial


def spec(tmp: Path, n: int, plant: str, trajectory: str, duration, base: int) -> dict:
    p = tmp / f"bench-{base}.yaml"
    p.write_text(f"campaign: bench\nplants: [{plant}]\ncontrollers: [A]\nimperfections: [paper-like]\n"
                 f"seeds: {n}\nbase_seed: {base}\ntrajectories: [{trajectory}]\n"
                 + (f"duration: {duration}\n" if duration else ""))
    return campaign.load_spec(p)


def result(r):
    return tuple(r[k] for k in campaign.RESULT_COLUMNS)


def bare_run(cells, trajectories):
    t0 = time.perf_counter()
    rows = [campaign_trial.run_cell(c, trajectories) for c in cells]
    assert all(r["status"] != "failed" for r in rows), [r["error"] for r in rows]
    return time.perf_counter() - t0, rows


def check_rows(out: Path, bare_rows):
    ref = {r["key"]: result(r) for r in bare_rows}
    rows = campaign.ResultsTable(out).rows()
    assert len(rows) == len(ref) and all(result(r) == ref[r["key"]] for r in rows), \
        "a cell gave another row on the cluster than in this process"


def phases(timings: list) -> dict:
    """Mean seconds per trial of each phase."""
    out = {}
    for t in timings:
        for k, v in t.items():
            out[k] = out.get(k, 0.0) + v / len(timings)
    return out


def interleaved(a, tmp: Path, w: int, traj: dict) -> dict:
    t0 = time.perf_counter()
    client, cluster = campaign.start_client(workers=w)
    out = {"start": time.perf_counter() - t0, "bare": 0.0, "trials": 0.0, "calls": 0.0, "n": 0,
           "bare_timing": [], "timing": [], "spans": []}
    try:
        for r in range(a.rounds):
            s = spec(tmp, a.per_round, a.plant, a.trajectory, a.duration, 10000 * w + 100 * r)
            cells = campaign.cells(s)
            order = ("bare", "runner") if r % 2 == 0 else ("runner", "bare")
            for side in order:
                if side == "bare":
                    t, rows = bare_run(cells, traj)
                    out["bare"] += t
                    out["bare_timing"] += [x["timing"] for x in rows]
                else:
                    prof = {}
                    t0 = time.perf_counter()
                    c = campaign.run_campaign(s, tmp / f"il{w}-{r}", client=client, progress=False, profile=prof,
                                              batch=a.batch)
                    out["calls"] += time.perf_counter() - t0
                    assert c["ran"] == len(cells) and c["failed"] == 0, c
                    out["trials"] += prof["trials_s"]
                    out["timing"] += prof["trials"]
                    sp = sorted(prof["spans"])
                    out["spans"].append((prof["submitted"], sp))
            check_rows(tmp / f"il{w}-{r}", rows)
            out["n"] += len(cells)
    finally:
        client.close()
        cluster.close()
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--per-round", type=int, default=8)
    ap.add_argument("--trials", type=int, default=16, help="trials of the whole-campaign measurement")
    ap.add_argument("--plant", default="reduced", choices=campaign.PLANTS)
    ap.add_argument("--trajectory", default="short", choices=campaign.TRAJECTORIES)
    ap.add_argument("--duration", type=float, default=None)
    ap.add_argument("--batch", type=int, default=None, help="trials per Dask task (default: run_campaign's)")
    a = ap.parse_args()
    campaign_trial.warm()   # this process imports what a trial needs, as each worker does at start
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        # 2. the whole campaign (first: the trajectory is planned from cold on both sides)
        n = a.trials
        s = spec(tmp, n, a.plant, a.trajectory, a.duration, 1000)
        campaign_trial.trajectory_text.cache_clear()
        t0 = time.perf_counter()
        text = campaign_trial.trajectory_text(a.trajectory)
        t_traj = time.perf_counter() - t0
        _, bare_rows = bare_run(campaign.cells(s), {a.trajectory: text})
        bare = time.perf_counter() - t0
        whole = {}
        for w in (1, 2):
            campaign_trial.trajectory_text.cache_clear()   # the runner plans the trajectory, as bare did
            prof = {}
            t0 = time.perf_counter()
            c = campaign.run_campaign(s, tmp / f"out{w}", workers=w, progress=False, profile=prof, batch=a.batch)
            whole[w] = {"total": time.perf_counter() - t0, "prof": prof}
            assert c["failed"] == 0 and c["ran"] == n, c
            check_rows(tmp / f"out{w}", bare_rows)
        # 1. per trial, interleaved
        traj = {a.trajectory: campaign_trial.trajectory_text(a.trajectory)}
        il = {w: interleaved(a, tmp, w, traj) for w in (1, 2)}

    walk = f"{a.plant} plant, {a.trajectory} walk" + (f" cut to {a.duration:g} s" if a.duration else "")
    print(f"Per trial ({walk}, paper-like imperfections, controller A), {a.rounds} rounds of {a.per_round} "
          "trials, bare and runner alternating; rows equal:")
    for w in (1, 2):
        x = il[w]
        print(f"  {w} worker{'s' if w > 1 else ' '}: bare {x['n'] / x['bare']:6.3f} trials/s, runner "
              f"{x['n'] / x['trials']:6.3f} trials/s (run_campaign calls: {x['n'] / x['calls']:6.3f}); "
              f"time ratio runner / bare {x['trials'] / x['bare']:.3f}, calls / bare {x['calls'] / x['bare']:.3f}; "
              f"cluster start {x['start']:.2f} s")
    x1 = il[1]
    print(f"runner overhead per trial, 1 worker vs bare: {100 * (x1['trials'] / x1['bare'] - 1):+.1f} % "
          f"(run_campaign's whole calls of {a.per_round}: {100 * (x1['calls'] / x1['bare'] - 1):+.1f} %)   "
          "(target <= 10 %)")
    print(f"throughput 2 workers / 1 worker: {x1['trials'] / il[2]['trials']:.2f}x")
    firsts = [sp[0][0] - sub for sub, sp in x1["spans"]]
    gaps = [b[0] - a_[1] for _, sp in x1["spans"] for a_, b in zip(sp, sp[1:])]
    print(f"  1 worker: first trial of a campaign started {sum(firsts) / len(firsts):.3f} s after submission "
          f"(mean); between trials on the worker {sum(gaps) / len(gaps):.4f} s mean, {max(gaps):.4f} s max")
    pb, pw = phases(x1["bare_timing"]), phases(x1["timing"])
    print("  per trial, mean s      bare    1 worker")
    for k in sorted(set(pb) | set(pw), key=lambda k: (k == "trial", k)):
        print(f"    {k:<18} {pb.get(k, 0.0):7.4f}  {pw.get(k, 0.0):7.4f}")

    print(f"Whole campaign of {n} trials, as `coman campaign` runs it (cluster start and close included):")
    print(f"  bare, in process : {bare:7.2f} s  {n / bare:6.3f} trials/s  (planning the trajectory {t_traj:.2f} s)")
    for w in (1, 2):
        r, p = whole[w], whole[w]["prof"]
        print(f"  runner, {w} worker{'s' if w > 1 else ' '}: {r['total']:7.2f} s  {n / r['total']:6.3f} trials/s  "
              f"(planning with the cluster starting {p['start_s']:.2f} s, trials {p['trials_s']:.2f} s, "
              f"closing and merging {p['finish_s']:.2f} s, table and git revision {p['setup_s']:.2f} s)")
    print(f"  whole-campaign overhead, 1 worker vs bare: {100 * (whole[1]['total'] / bare - 1):+.1f} %")


if __name__ == "__main__":
    main()
