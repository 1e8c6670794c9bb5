"""The paper's experiments through coman_daemon on the simulated robot, each run writing
an LCM log:
  step   0.3 rad set-point steps on all sagittal joints in double support (Fig. 2), controller A,
         on the reduced and contact plants (--plants)
  push   rear pushes on the standing robot (Fig. 5), controller A: the paper's forces, 5-25 N
         for 0.2 s on the contact plant; and shoves sized for its initial CoM speeds,
         0.2-0.6 m/s, on both plants (docs/experiments.md)
  walk   the walking trajectory with controllers A, B, C, trials with seeded sensor noise
         (Tables 9, 10, Figs. 9-15), on the reduced and contact plants, with each
         --feedforward variant (exact, gravity, none or terms joined by '+')
  all    step + push + walk, then `coman report` (the README's main job; short by default,
         --full for the paper's 10 trials of the paper preset on both plants, and a second walk
         set with the jump-free switch options, report_jump_free.py)
  feedforward  why the exact feed-forward falls on the contact plant: the paper walk with the
         feed-forward split into its terms and K_m1 scaled per phase (feedforward_study.py;
         <out>/feedforward.md)
Runs execute in parallel on the available cores and print progress.  Each run records the
simulated robot's fall as the daemon reports it (plant_fall: its time and reason, the
plant's own truth) beside what `coman analyze` finds in the log (metrics.fall).
--logs: full keeps each run's log as the daemon wrote it; compressed gzips it right after
the run (coman analyze and report read .lcmlog.gz directly; the default with --full);
none deletes the logs once they are analysed (runs.json and, for all, the report): the
analysis works from logs only, so they are written and analysed, then not kept."""
from __future__ import annotations

import concurrent.futures as cf
import gzip
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from . import analyze, logs, shove, strict_json
from .cli_types import comma_choices, output_dir, positive_int
from .daemon_proc import daemon_binary
from .typed import registered_controllers

HELP = "run the paper's experiments (step, push, walk, all) through coman_daemon on the simulator"
# Fig. 2: 0.3 rad on every joint; ankle and hip negative so the robot crouches forward with
# its trunk pitched 0.3 rad rather than folding backwards (docs/experiments.md).
STEP = [-0.3, 0.3, -0.3, -0.3, 0.3, -0.3]
PUSH_FORCES = [5.0, 10.0, 15.0, 20.0, 25.0]
PUSH_DURATION = 0.2   # s, a hand push
PUSH_SPEEDS = [0.2, 0.3, 0.4, 0.5, 0.6]   # m/s, initial CoM speeds of sec. 5.1
SHOVE_DURATION = shove.DURATION  # s
PUSH_START = 1.0      # s
# Fig. 5 (below): the robot pushed several times in a row; three 15 N hand pushes 1 s apart.
MULTI_PUSH_FORCE = 15.0
MULTI_PUSH_STARTS = [1.0, 2.0, 3.0]
FF_TERMS = ("gravity", "coriolis", "inertia", "friction", "motor", "motor-inertia", "motor-damping",
            "rates")   # coman/core/feedforward.hpp
# What varies between walk trials, as between the paper's ten trials on the robot: the initial
# posture (uniform within +-TRIAL_POSTURE_RAD per drive), the start against the gait phase (the
# trajectory entered up to TRIAL_START_S in) and the sensor noise; all from the trial's seed.
TRIAL_POSTURE_RAD = 0.003
TRIAL_START_S = 0.05
TRIAL_SEED0 = 1000
FALL_LINE = re.compile(r"the simulated robot fell at t = (\S+) s: (.*)")


def feedforward_list(s: str) -> str:
    """argparse type: comma list of feed-forward variants (exact, gravity, none or terms
    joined by '+', coman/core/feedforward.hpp)."""
    import argparse
    for v in s.split(","):
        if v in ("exact", "none") or (v and all(t in FF_TERMS for t in v.split("+"))):
            continue
        raise argparse.ArgumentTypeError(
            f"'{v}': expected exact, gravity, none or terms joined by '+' ({', '.join(FF_TERMS)}), "
            "comma-separated")
    return s


def add_arguments(p):
    from . import sim   # the plant registry's names
    p.add_argument("which", choices=["step", "push", "walk", "all", "feedforward"])
    p.add_argument("--out", type=output_dir,
                   help="output folder, created if missing (default out/experiment-<time>)")
    p.add_argument("--plants", type=comma_choices(tuple(sim.plant_names()), "plant"), default=None,
                   help=f"step, walk: comma list of the plants {', '.join(sim.plant_names())} "
                        "(default reduced,contact)")
    p.add_argument("--feedforward", type=feedforward_list, default="exact",
                   help="walk: comma list of feed-forward variants, each run with every one "
                        "(exact, gravity, none or terms joined by '+'; default exact)")
    p.add_argument("--controllers", type=comma_choices(registered_controllers(), "controller"),
                   default=",".join(registered_controllers()))
    p.add_argument("--trials", type=positive_int, default=None, help="walk trials per controller")
    p.add_argument("--preset", choices=("paper", "short", "long"), default=None,
                   help="walk trajectory preset (default paper)")
    p.add_argument("--bumpless", choices=("on", "off"), default="off",
                   help="walk: the daemon's decaying offset at phase switches (default off: the raw "
                        "controller jump reaches the motors, as in the paper)")
    p.add_argument("--switch-instant", choices=("first", "least_jump"), default="first",
                   help="walk: where in the switching window a phase switch happens (the daemon's "
                        "--switch-instant; least_jump: the first allowed tick whose raw controller jump is "
                        "within 1.2 V, docs/controllers.md)")
    p.add_argument("--ds-law", choices=("auto", "paper", "per_leg"), default="auto",
                   help="walk: the double-support law's legs (the daemon's --ds-law; paper: the lumped "
                        "DS model's mean of the legs, per_leg: each leg its own; auto: per_leg with the "
                        "CoP layer; docs/controllers.md \"Switching jumps\")")
    p.add_argument("--ds-feedforward", choices=("paper", "whole_body"), default="paper",
                   help="walk: the double support's feed-forward load split (the daemon's "
                        "--ds-feedforward; whole_body: the load moves between the feet over the DS, "
                        "continuous with the SS models' feed-forward at the switches)")
    p.add_argument("--gain-blend", type=float, default=0.0, metavar="S",
                   help="walk: the daemon's --gain-blend (walk.gain_blend): the DS law's gains blended "
                        "with the single supports' over S seconds at each end of a double support, so "
                        "the gain part of the switch jump is zero (default 0: off)")
    p.add_argument("--full", action="store_true",
                   help="the paper's comparison: paper preset, 10 trials, both plants; with all, a "
                        "second walk set with the jump-free options (--ds-law per_leg --ds-feedforward "
                        "whole_body --gain-blend 0.05, bumpless off) beside the first in the report")
    p.add_argument("--jobs", type=positive_int, default=os.cpu_count() or 1,
                   help="runs in parallel (default: the number of cores)")
    p.add_argument("--logs", choices=LOG_MODES, default=None,
                   help="full: keep the LCM logs as written; compressed: gzip each after its run; "
                        "none: delete them once analysed (default: full, compressed with --full)")


LOG_MODES = ("full", "compressed", "none")
WRITTEN = re.compile(r"(\d+) bytes written")   # in the daemon's run summary line


def compress(log: Path) -> Path:
    """log -> log.gz, the plain log deleted.  gzip level 6: 1.7x (a noisy walk) to 4x smaller,
    under a second per 10 MB log; xz gains 10-20 % more for two to three times the time."""
    packed = log.with_name(log.name + ".gz")
    with open(log, "rb") as src, gzip.open(packed, "wb", compresslevel=6) as dst:
        shutil.copyfileobj(src, dst, 1 << 20)
    log.unlink()
    return packed


def _daemon(args, log, keep="full"):
    """Runs coman_daemon with its log at `log`; returns its summary line, the log's path as
    kept (log.gz when keep is 'compressed') and the simulated robot's fall as it reports it
    ({"time_s", "reason"} or None)."""
    cmd = [str(daemon_binary()), "--lcm-url", "memq://", "--log", str(log), *map(str, args)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
    if r.returncode != 0:
        raise RuntimeError(f"coman_daemon {' '.join(map(str, args))}: exit {r.returncode}: {r.stderr.strip()}")
    lines = r.stderr.strip().splitlines()
    fall = next((FALL_LINE.search(l) for l in lines if FALL_LINE.search(l)), None)
    summary = next((l for l in reversed(lines) if "stopped after" in l), lines[-1] if lines else "")
    return (summary, compress(log) if keep == "compressed" else log,
            {"time_s": float(fall.group(1)), "reason": fall.group(2)} if fall else None)


def _parallel(jobs, n_workers, label):
    results = [None] * len(jobs)
    t0 = time.time()
    with cf.ThreadPoolExecutor(max_workers=max(1, n_workers)) as ex:
        futs = {ex.submit(fn): i for i, fn in enumerate(jobs)}
        for k, f in enumerate(cf.as_completed(futs), 1):
            results[futs[f]] = f.result()
            print(f"  [{label}] {k}/{len(jobs)} runs done ({time.time() - t0:.1f} s)", flush=True)
    return results


def run_step(out: Path, plants, jobs: int = 1, keep: str = "full", extra=()):
    """extra: more coman_daemon options for every run (e.g. --no-cop-feedback)."""
    def one(plant):
        tag = "_no_cop" if "--no-cop-feedback" in extra else ""
        log = out / "logs" / f"step_A_{plant}{tag}.lcmlog"
        summary, log, fall = _daemon(["--plant", plant, "--controller", "A", "--mode", "balance", "--setpoint",
                                      ",".join(map(str, STEP)), "--duration", "4", *extra], log, keep)
        return {"experiment": "step", "controller": "A", "plant": plant, "daemon_options": list(extra),
                "log": str(log), "daemon": summary, "plant_fall": fall}
    return _parallel([lambda p=p: one(p) for p in plants], jobs, "step")


def run_push(out: Path, jobs: int, keep: str = "full"):
    def one(series, plant, F, dur, v0, v0_sized=None):
        log = out / "logs" / f"push_{series}_{F:.3g}N_{dur:g}s_A_{plant}.lcmlog"
        starts = MULTI_PUSH_STARTS if series == "multiple" else [PUSH_START]
        pushes = [a for t0 in starts for a in ("--push", f"{F},{t0},{dur}")]
        summary, log, fall = _daemon(["--plant", plant, "--controller", "A", "--mode", "balance", "--duration", "6",
                                      *pushes], log, keep)
        # a train of pushes is analysed as one disturbance from the first push to the end of the last
        return {"experiment": "push", "series": series, "controller": "A", "plant": plant,
                "force_N": F, "push_start_s": starts[0], "push_duration_s": starts[-1] + dur - starts[0],
                "push_starts_s": starts, "single_push_duration_s": dur,
                "v0_target_m_s": v0, "v0_sized_m_s": v0_sized, "log": str(log), "daemon": summary,
                "plant_fall": fall}
    # The paper's forces as hand pushes; then shoves sized for the paper's initial CoM
    # speeds, each plant's own force (coman.shove: the plant's CoM speed at the shove's end):
    # 5-25 N cannot give 0.6 m/s (docs/experiments.md).
    todo = [("forces", "contact", F, PUSH_DURATION, None) for F in PUSH_FORCES]
    for p in ("reduced", "contact"):
        for v in PUSH_SPEEDS:
            F, got = shove.shove_force(p, v, SHOVE_DURATION)
            todo.append(("speeds", p, round(F, 1), SHOVE_DURATION, v, got))
    todo += [("multiple", p, MULTI_PUSH_FORCE, PUSH_DURATION, None) for p in ("reduced", "contact")]
    return _parallel([lambda a=a: one(*a) for a in todo], jobs, "push")


def make_trajectory(out: Path, preset: str) -> Path:
    path = out / f"trajectory_{preset}.csv"
    r = subprocess.run([sys.executable, "-m", "coman.cli", "trajectory", "--preset", preset,
                        "--output", str(path)], capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        raise RuntimeError(f"coman trajectory --preset {preset}: {r.stderr.strip()}")
    return path


def trial_variation(k: int) -> dict:
    """Trial k's seeded variation: the noise seed, the initial posture offset per drive (rad)
    and the walk's start into the trajectory (s)."""
    seed = TRIAL_SEED0 + k
    rng = np.random.default_rng(seed)
    return {"noise_seed": seed,
            "initial_offset_rad": [round(float(x), 6) for x in rng.uniform(-TRIAL_POSTURE_RAD, TRIAL_POSTURE_RAD, 6)],
            "walk_start_s": round(float(rng.uniform(0.0, TRIAL_START_S)), 4)}


def run_walk(out: Path, jobs: int, plants, controllers, trials, preset, keep: str = "full",
             feedforwards=("exact",), extra=(), bumpless="on", switch_instant="first", ds_law="auto",
             ds_feedforward="paper", gain_blend=0.0, walk_set=None):
    """extra: more coman_daemon options for every run (e.g. --no-cop-feedback); bumpless: the
    daemon's switch offset (coman experiment walk passes off, its --bumpless default);
    walk_set: a name recorded in each run and in its log's name (the jump-free set of --full)."""
    traj = make_trajectory(out, preset)
    todo = [(p, c, k, ff) for ff in feedforwards for p in plants for c in controllers for k in range(trials)]

    def one(p, c, k, ff):
        tag = ("" if tuple(feedforwards) == ("exact",) else f"_{ff.replace('+', '-')}") + \
              ("_no_cop" if "--no-cop-feedback" in extra else "") + (f"_{walk_set}" if walk_set else "")
        log = out / "logs" / f"walk_{c}_{p}{tag}_{k:02d}.lcmlog"
        v = trial_variation(k)
        summary, log, fall = _daemon(["--plant", p, "--controller", c, "--mode", "walk", "--trajectory", traj,
                                      "--sensor-noise", v["noise_seed"],
                                      "--initial-offset", ",".join(map(str, v["initial_offset_rad"])),
                                      "--walk-start", v["walk_start_s"], "--bumpless", bumpless,
                                      "--feedforward", ff, "--switch-instant", switch_instant,
                                      "--ds-law", ds_law, "--ds-feedforward", ds_feedforward,
                                      "--gain-blend", gain_blend, *extra], log, keep)
        return {"experiment": "walk", "controller": c, "plant": p, "trial": k, "preset": preset,
                "feedforward": ff, "bumpless": bumpless, "switch_instant": switch_instant, "ds_law": ds_law,
                "ds_feedforward": ds_feedforward, "gain_blend": gain_blend, "trial_variation": v, "daemon_options": list(extra),
                **({"walk_set": walk_set} if walk_set else {}), "log": str(log), "daemon": summary, "plant_fall": fall}
    return _parallel([lambda a=a: one(*a) for a in todo], jobs, "walk")


def run(args) -> int:
    out = Path(args.out or f"out/experiment-{time.strftime('%Y%m%d-%H%M%S')}").resolve()
    (out / "logs").mkdir(parents=True, exist_ok=True)
    from . import sim
    plants = (args.plants or "reduced,contact").split(",")
    for p in plants:
        if p not in sim.plant_names():
            print(f"coman experiment: --plants: unknown plant '{p}' (expected a comma list of "
                  f"{', '.join(sim.plant_names())})", file=sys.stderr)
            return 2
    controllers = args.controllers.split(",")
    for c in controllers:
        if c not in registered_controllers():
            print(f"coman experiment: --controllers: unknown controller '{c}' "
                  f"({', '.join(registered_controllers())})", file=sys.stderr)
            return 2
    trials = args.trials or (10 if args.full else 2)
    preset = args.preset or "paper"
    keep = args.logs or ("compressed" if args.full else "full")
    runs = []
    t0 = time.time()
    try:
        if args.which in ("step", "all"):
            print(f"step: 0.3 rad set-point steps, double support, controller A, plants {plants}", flush=True)
            runs += run_step(out, plants, args.jobs, keep)
        if args.which in ("push", "all"):
            print(f"push: rear pushes of {PUSH_FORCES} N for {PUSH_DURATION} s (contact plant), "
                  f"shoves for CoM speeds {PUSH_SPEEDS} m/s and {len(MULTI_PUSH_STARTS)} pushes of "
                  f"{MULTI_PUSH_FORCE:g} N in a row (both plants), controller A", flush=True)
            runs += run_push(out, args.jobs, keep)
        if args.which == "feedforward":
            from . import feedforward_study
            print("feedforward: the paper walk on the contact plant, the feed-forward split into its "
                  "terms and K_m1 scaled per phase", flush=True)
            feedforward_study.run_study(out, args.jobs)
            print(f"{time.time() - t0:.1f} s; results: {out / 'feedforward.md'}")
            return 0
        if args.which in ("walk", "all"):
            ffs = args.feedforward.split(",")
            print(f"walk: preset {preset}, controllers {controllers}, {trials} trials, plants {plants}, "
                  f"feed-forward {ffs}, bumpless transfer {args.bumpless}", flush=True)
            runs += run_walk(out, args.jobs, plants, controllers, trials, preset, keep, ffs,
                             bumpless=args.bumpless, switch_instant=args.switch_instant, ds_law=args.ds_law,
                             ds_feedforward=args.ds_feedforward, gain_blend=args.gain_blend)
            if args.which == "all" and "contact" in plants:
                # Issue 11: the joint-tracking-only runs (CoP layer off) and where they fall; one
                # seed each in the quick report, every trial with --full.
                n_off = trials if args.full else 1
                print(f"walk: the same with the CoP feedback layer off (--no-cop-feedback), contact plant, "
                      f"{n_off} trial(s)", flush=True)
                runs += run_walk(out, args.jobs, ["contact"], controllers, n_off, preset, keep, ffs,
                                 extra=("--no-cop-feedback",), bumpless=args.bumpless,
                                 switch_instant=args.switch_instant, ds_law=args.ds_law,
                                 ds_feedforward=args.ds_feedforward, gain_blend=args.gain_blend)
            if args.which == "all" and args.full:
                # Issue 13: the same walks with the jump-free options beside the paper-law set
                # (report_jump_free.py), bumpless offset off, the same trials, seeds and variations.
                from .report_jump_free import JUMP_FREE_OPTIONS, JUMP_FREE_SET
                print(f"walk: the same with the jump-free options {JUMP_FREE_OPTIONS}, bumpless off, "
                      f"plants {plants}, {trials} trials", flush=True)
                runs += run_walk(out, args.jobs, plants, controllers, trials, preset, keep, ffs,
                                 bumpless="off", switch_instant=args.switch_instant,
                                 walk_set=JUMP_FREE_SET, **JUMP_FREE_OPTIONS)
    except (RuntimeError, subprocess.TimeoutExpired) as e:
        print(f"coman experiment: {e}", file=sys.stderr)
        return 1
    incomplete = 0
    for r in runs:
        try:
            r["metrics"] = analyze.metrics(logs.read(r["log"]))
        except logs.LogError as e:
            print(f"coman experiment: {e}", file=sys.stderr)
            return 1
        for w in analyze.completeness_warnings(r["metrics"]):
            print(f"coman experiment: warning: {r['log']}: {w}", file=sys.stderr)
            incomplete += 1
    sizes = [Path(r["log"]).stat().st_size for r in runs]
    written = sum(int(m.group(1)) for r in runs for m in [WRITTEN.search(r.get("daemon", ""))] if m)
    print(f"logs ({keep}): {len(runs)} files, {sum(sizes) / 1e6:.1f} MB in {out / 'logs'}"
          + (f" ({written / 1e6:.1f} MB as the daemon wrote them)" if keep == "compressed" else "")
          + (", deleted after the analysis" if keep == "none" else "")
          + (f"; {incomplete} completeness warnings" if incomplete else ""), flush=True)
    if args.which == "all":
        from . import report
        report.write_report(out, runs)
        print(f"report: {out / 'report.md'} (and report.html)")
    if keep == "none":
        for r in runs:
            Path(r["log"]).unlink()
            r["log"] = None          # analysed, not kept (--logs none)
    (out / "runs.json").write_text(strict_json.dumps(runs, indent=1))
    print(f"{len(runs)} runs in {time.time() - t0:.1f} s; results: {out / 'runs.json'}")
    return 0
