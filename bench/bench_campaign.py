"""The campaign runner's throughput and overhead, measured in one run (docs/performance.md
"Campaigns"):

  bare       the same trials called in this process one after another (campaign.run_cell:
             daemon walk, log analysis, no Dask) -- the reference;
  1 worker   coman campaign's runner on a one-worker LocalCluster (cluster start included);
  2 workers  the same on two workers.

Prints trials/s of each and the ratios; the per-trial overhead of the runner is
(t_1worker - t_bare) / t_bare (target <= 10 %).  Not a test: nothing is asserted.

    .venv/bin/python bench/bench_campaign.py [--trials N] [--plant reduced] [--trajectory short]
"""
import argparse
import tempfile
import time
from pathlib import Path

from coman import campaign


def spec(tmp: Path, n: int, plant: str, trajectory: str, duration, base: int) -> dict:
    p = tmp / f"bench-{base}.yaml"
    p.write_text(f"campaign: bench\nplants: [{plant}]\ncontrollers: [A]\nimperfections: [paper-like]\n"
                 f"seeds: {n}\nbase_seed: {base}\ntrajectories: [{trajectory}]\n"
                 + (f"duration: {duration}\n" if duration else ""))
    return campaign.load_spec(p)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", type=int, default=8)
    ap.add_argument("--plant", default="reduced", choices=campaign.PLANTS)
    ap.add_argument("--trajectory", default="short", choices=campaign.TRAJECTORIES)
    ap.add_argument("--duration", type=float, default=None)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        campaign._trajectory_file(a.trajectory)   # generated once, outside every timing
        # Different seeds for each measurement (a resumed table would skip them); same work.
        t0 = time.perf_counter()
        for c in campaign.cells(spec(tmp, a.trials, a.plant, a.trajectory, a.duration, 1000)):
            assert campaign.run_cell(c)["status"] != "failed"
        bare = time.perf_counter() - t0
        res = {}
        for w, base in ((1, 2000), (2, 3000)):
            s = spec(tmp, a.trials, a.plant, a.trajectory, a.duration, base)
            t0 = time.perf_counter()
            c = campaign.run_campaign(s, tmp / f"out{w}", workers=w, progress=False)
            res[w] = time.perf_counter() - t0
            assert c["failed"] == 0, c
    n = a.trials
    print(f"{n} trials ({a.plant} plant, {a.trajectory} trajectory, paper-like imperfections, controller A)")
    print(f"  bare, in process : {bare:7.2f} s  {n / bare:6.3f} trials/s  (reference)")
    for w in (1, 2):
        print(f"  campaign, {w} worker{'s' if w > 1 else ' '}: {res[w]:7.2f} s  {n / res[w]:6.3f} trials/s  "
              f"time ratio to bare {res[w] / bare:.3f}")
    print(f"per-trial overhead of the runner (1 worker vs bare, cluster start included): "
          f"{100 * (res[1] - bare) / bare:+.1f} %   (target <= 10 %)")
    print(f"speed-up 2 workers / 1 worker: {res[1] / res[2]:.2f}x")


if __name__ == "__main__":
    main()
