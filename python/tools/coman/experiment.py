"""The paper's experiments through coman_daemon on the simulated robot, each run writing
an LCM log:
  step   0.3 rad set-point steps on all sagittal joints in double support (Fig. 2), controller A
  push   rear pushes of 5-25 N on the standing robot (Fig. 5), contact plant, controller A
  walk   the walking trajectory with controllers A, B, C, trials with seeded sensor noise
         (Tables 9, 10, Figs. 9-15), on the reduced and contact plants
  all    step + push + walk, then `coman report` (the README's main job; short by default,
         --full for the paper's 10 trials of the paper preset on both plants)
Runs execute in parallel on the available cores and print progress."""
from __future__ import annotations

import concurrent.futures as cf
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from . import analyze, logs
from .daemon_proc import daemon_binary

HELP = "run the paper's experiments (step, push, walk, all) through coman_daemon on the simulator"
MASS = 17.28
# Fig. 2: 0.3 rad on every joint; ankle and hip negative so the robot crouches forward with
# its trunk pitched 0.3 rad rather than folding backwards (docs/experiments.md).
STEP = [-0.3, 0.3, -0.3, -0.3, 0.3, -0.3]
PUSH_FORCES = [5.0, 10.0, 15.0, 20.0, 25.0]
PUSH_DURATION = 0.1   # s


def add_arguments(p):
    p.add_argument("which", choices=["step", "push", "walk", "all"])
    p.add_argument("--out", help="output folder (default out/experiment-<time>)")
    p.add_argument("--plants", default=None, help="walk: comma list of reduced, contact")
    p.add_argument("--controllers", default="A,B,C")
    p.add_argument("--trials", type=int, default=None, help="walk trials per controller")
    p.add_argument("--preset", default=None, help="walk trajectory preset (paper, short)")
    p.add_argument("--full", action="store_true",
                   help="the paper's comparison: paper preset, 10 trials, both plants")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1)


def _daemon(args, log):
    cmd = [str(daemon_binary()), "--lcm-url", "memq://", "--log", str(log), *map(str, args)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
    if r.returncode != 0:
        raise RuntimeError(f"coman_daemon {' '.join(map(str, args))}: exit {r.returncode}: {r.stderr.strip()}")
    return r.stderr.strip().splitlines()[-1] if r.stderr.strip() else ""


def _parallel(jobs, n_workers, label):
    results = [None] * len(jobs)
    t0 = time.time()
    with cf.ThreadPoolExecutor(max_workers=max(1, n_workers)) as ex:
        futs = {ex.submit(fn): i for i, fn in enumerate(jobs)}
        for k, f in enumerate(cf.as_completed(futs), 1):
            results[futs[f]] = f.result()
            print(f"  [{label}] {k}/{len(jobs)} runs done ({time.time() - t0:.1f} s)", flush=True)
    return results


def run_step(out: Path, jobs: int):
    log = out / "logs" / "step_A_reduced.lcmlog"
    _daemon(["--plant", "reduced", "--controller", "A", "--mode", "balance", "--setpoint",
             ",".join(map(str, STEP)), "--duration", "4"], log)
    return [{"experiment": "step", "controller": "A", "plant": "reduced", "log": str(log)}]


def run_push(out: Path, jobs: int):
    def one(F):
        # A 0.1 s shove at the upper body (docs/experiments.md): the paper names forces and
        # initial velocities, not durations; its 0.2-0.6 m/s are the pushed body's speed.
        v0 = 0.2 + 0.4 * (F - 5.0) / 20.0
        dur = PUSH_DURATION
        log = out / "logs" / f"push_{F:g}N_A_contact.lcmlog"
        _daemon(["--plant", "contact", "--controller", "A", "--mode", "balance", "--duration", "6",
                 "--push", f"{F},1.0,{dur}"], log)
        return {"experiment": "push", "controller": "A", "plant": "contact", "force_N": F,
                "push_duration_s": dur, "v0_target_m_s": v0, "log": str(log)}
    return _parallel([lambda F=F: one(F) for F in PUSH_FORCES], jobs, "push")


def make_trajectory(out: Path, preset: str) -> Path:
    path = out / f"trajectory_{preset}.csv"
    r = subprocess.run([sys.executable, "-m", "coman.cli", "trajectory", "--preset", preset,
                        "--output", str(path)], capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        raise RuntimeError(f"coman trajectory --preset {preset}: {r.stderr.strip()}")
    return path


def run_walk(out: Path, jobs: int, plants, controllers, trials, preset):
    traj = make_trajectory(out, preset)
    todo = [(p, c, k) for p in plants for c in controllers for k in range(trials)]

    def one(p, c, k):
        log = out / "logs" / f"walk_{c}_{p}_{k:02d}.lcmlog"
        summary = _daemon(["--plant", p, "--controller", c, "--mode", "walk", "--trajectory", traj,
                           "--sensor-noise", 1000 + k], log)
        return {"experiment": "walk", "controller": c, "plant": p, "trial": k, "preset": preset,
                "log": str(log), "daemon": summary}
    return _parallel([lambda a=a: one(*a) for a in todo], jobs, "walk")


def run(args) -> int:
    out = Path(args.out or f"out/experiment-{time.strftime('%Y%m%d-%H%M%S')}").resolve()
    (out / "logs").mkdir(parents=True, exist_ok=True)
    plants = (args.plants or "reduced,contact").split(",")
    for p in plants:
        if p not in ("reduced", "contact"):
            print(f"coman experiment: --plants: unknown plant '{p}'", file=sys.stderr)
            return 2
    controllers = args.controllers.split(",")
    trials = args.trials or (10 if args.full else 2)
    preset = args.preset or ("paper" if args.full else "short")
    runs = []
    t0 = time.time()
    try:
        if args.which in ("step", "all"):
            print("step: 0.3 rad set-point steps, double support, controller A", flush=True)
            runs += run_step(out, args.jobs)
        if args.which in ("push", "all"):
            print(f"push: rear pushes {PUSH_FORCES} N, contact plant, controller A", flush=True)
            runs += run_push(out, args.jobs)
        if args.which in ("walk", "all"):
            print(f"walk: preset {preset}, controllers {controllers}, {trials} trials, plants {plants}",
                  flush=True)
            runs += run_walk(out, args.jobs, plants, controllers, trials, preset)
    except (RuntimeError, subprocess.TimeoutExpired) as e:
        print(f"coman experiment: {e}", file=sys.stderr)
        return 1
    for r in runs:
        try:
            r["metrics"] = analyze.metrics(logs.read(r["log"]))
        except logs.LogError as e:
            print(f"coman experiment: {e}", file=sys.stderr)
            return 1
    (out / "runs.json").write_text(json.dumps(runs, indent=1))
    print(f"{len(runs)} runs in {time.time() - t0:.1f} s; results: {out / 'runs.json'}")
    if args.which == "all":
        from . import report
        report.write_report(out, runs)
        print(f"report: {out / 'report.md'} (and report.html)")
    return 0
