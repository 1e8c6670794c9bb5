"""`coman tune --robust`: controller B's LQR weights chosen over the plant's imperfection
distribution (docs/controllers.md "Robust tuning").

Each candidate is the weights file (--weights, default config/lqr.yaml) with every phase's
Q_q multiplied by one factor of --scales (a larger Q_q against the same R: stiffer tracking
for more voltage; scaling R by 1/s instead gives the same LQR gains, eq. 20 being invariant to
a common factor of Q and R).  Each candidate is designed and verified as `coman tune` does
(refused: unstable, over the voltage limit or not loadable) and then walked in --trials seeded
campaign trials (campaign_trial.run_cell: the daemon's walk with controller B and the
candidate's gains, --robust-imperfections drawn per seed, the same seeds for every
candidate, so that the candidates are compared on the same robots).  Per candidate: the mean
and the worst trial of the tracking error (the mean over ankle, knee and hip of Table 9's
mean absolute joint error, rad) and the fall rate.  Chosen: the lowest fall rate, then the
lowest mean error; its gains file is written to --output (for `coman check` and the daemon's
--gains)."""
from __future__ import annotations

import contextlib
import copy
import hashlib
import io
import sys
import tempfile
from pathlib import Path

import numpy as np
import yaml

from . import campaign, campaign_trial, gains_io, strict_json
from .cli_types import nonnegative_int, positive_float, positive_int
from .errors import InputError


def scales_list(s: str) -> list:
    """argparse type: comma list of positive factors."""
    import argparse
    try:
        v = [float(x) for x in s.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{s}': expected comma-separated positive numbers") from None
    if not v or not all(np.isfinite(x) and x > 0 for x in v):
        raise argparse.ArgumentTypeError(f"'{s}': expected comma-separated positive numbers")
    return v


def add_arguments(p):
    g = p.add_argument_group("robust tuning (--robust; controller B)")
    g.add_argument("--robust", action="store_true",
                   help="choose B's LQR weights over the plant imperfections: each --scales factor of Q_q "
                        "designed, verified and walked in --trials seeded trials; the lowest fall rate, then "
                        "mean tracking error, wins (--output: its gains file)")
    g.add_argument("--scales", type=scales_list, default=[0.25, 0.5, 1.0],
                   help="--robust: factors of every phase's Q_q (default 0.25,0.5,1: the shipped weights already reach the 24 V verification limit, so larger factors are refused)")
    g.add_argument("--trials", type=positive_int, default=10, help="--robust: seeded trials per candidate (default 10)")
    g.add_argument("--base-seed", type=nonnegative_int, default=1, help="--robust: the first trial's seed (default 1)")
    g.add_argument("--robust-plant", choices=campaign.PLANTS, default="contact",
                   help="--robust: the plant walked (default contact)")
    g.add_argument("--robust-trajectory", choices=campaign.TRAJECTORIES, default="short",
                   help="--robust: the walk (trajectory preset, default short)")
    g.add_argument("--robust-imperfections", choices=campaign.PRESETS, default="paper-like",
                   help="--robust: the imperfection preset drawn per seed (default paper-like)")
    g.add_argument("--duration", type=positive_float, default=None,
                   help="--robust: seconds of each walk (default the whole walk)")
    g.add_argument("--workers", type=positive_int, default=1,
                   help="--robust: trials in this process (1, default) or on a LocalCluster of N workers")


def scaled_weights(doc: dict, s: float) -> dict:
    """The weights document with every phase's Q_q times s (LSS: mirror stays)."""
    out = copy.deepcopy(doc)
    for phase, w in out.items():
        if isinstance(w, dict) and "Q_q" in w:
            q = w["Q_q"]
            w["Q_q"] = [float(x) * s for x in q] if isinstance(q, list) else float(q) * s
    return out


def design(args, s: float, folder: Path) -> tuple:
    """(gains file or None, why refused): `coman tune --controller B` on the scaled weights."""
    from . import tune
    src = args.weights or gains_io.default_weights_path()
    try:
        doc = yaml.safe_load(Path(src).read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as e:
        raise InputError(f"{src}: cannot read the LQR weights ({e})") from None
    if not isinstance(doc, dict):
        raise InputError(f"{src}: expected a mapping of phases")
    wf = folder / f"weights_x{s:g}.yaml"
    wf.write_text(yaml.safe_dump(scaled_weights(doc, s), sort_keys=False))
    gf = folder / f"gains_x{s:g}.yaml"
    sub = copy.copy(args)
    sub.weights, sub.output, sub.json, sub.fit_table7, sub.controller = str(wf), str(gf), False, False, "B"
    sub.robust = False
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
        rc = tune.run(sub)
    if rc != 0 or not gf.exists():
        lines = [l for l in out.getvalue().splitlines() if l.startswith("coman tune:")]
        return None, (lines[-1] if lines else f"coman tune exit {rc}")
    return gf, ""


def trial_cells(args, gains_text: str) -> list:
    """The candidate's trials: controller B, its gains, one seed each (the same seeds for all)."""
    spec = {"feedforward": "exact", "duration": args.duration, "daemon_options": []}
    out = []
    for seed in range(args.base_seed, args.base_seed + args.trials):
        c = campaign._cell(spec, args.robust_plant, "B", (args.robust_imperfections, None), seed,
                           args.robust_trajectory, ("none", None), gains_text=gains_text)
        out.append(c)
    return out


def evaluate(cells: list, workers: int) -> list:
    """The rows of the cells: in this process (workers 1) or on a LocalCluster."""
    trajs = {p: campaign_trial.trajectory_text(p) for p in sorted({c["trajectory"] for c in cells})}
    if workers <= 1:
        return [campaign_trial.run_cell(c, trajs) for c in cells]
    client, cluster = campaign.start_client(workers=workers)
    try:
        [tf] = client.scatter([trajs], broadcast=True, hash=False)
        futs = client.map(campaign_trial.run_cell, cells, trajectories=tf, pure=False, retries=1)
        return client.gather(futs)
    finally:
        client.close()
        cluster.close()


def tracking_error(row) -> float:
    """The mean over ankle, knee and hip of the trial's mean absolute joint error (rad)."""
    return float(np.mean([row["ankle_rad"], row["knee_rad"], row["hip_rad"]]))


def summarise(scale: float, rows: list) -> dict:
    failed = [r for r in rows if r["status"] == "failed"]
    if failed:
        return {"scale": scale, "status": "failed", "why": failed[0]["error"], "trials": len(rows)}
    e = [tracking_error(r) for r in rows]
    return {"scale": scale, "status": "evaluated", "trials": len(rows), "mean_error_rad": float(np.mean(e)),
            "worst_error_rad": float(np.max(e)), "fall_rate": sum(r["status"] == "fell" for r in rows) / len(rows),
            "errors_rad": e}


def choose(results: list):
    """The evaluated candidate with the lowest fall rate, then the lowest mean error."""
    ok = [r for r in results if r["status"] == "evaluated"]
    return min(ok, key=lambda r: (r["fall_rate"], r["mean_error_rad"])) if ok else None


def run(args) -> int:
    if args.controller != "B":
        print("coman tune: --robust tunes controller B's LQR weights (--controller B)", file=sys.stderr)
        return 2
    results = []
    with tempfile.TemporaryDirectory(prefix="coman-robust-") as d:
        folder = Path(d)
        files = {}
        for s in args.scales:
            gf, why = design(args, s, folder)
            if gf is None:
                results.append({"scale": s, "status": "refused", "why": why})
            else:
                files[s] = gf
        todo = {s: trial_cells(args, gf.read_text(encoding="utf-8")) for s, gf in files.items()}
        rows = evaluate([c for cs in todo.values() for c in cs], args.workers)
        by_key = {r["key"]: r for r in rows}
        for s in files:
            r = summarise(s, [by_key[c["key"]] for c in todo[s]])
            r["gains_sha1"] = hashlib.sha1(files[s].read_bytes()).hexdigest()   # the file walked
            results.append(r)
        results.sort(key=lambda r: args.scales.index(r["scale"]))
        best = choose(results)
        report = {"plant": args.robust_plant, "trajectory": args.robust_trajectory,
                  "imperfections": args.robust_imperfections, "trials": args.trials, "base_seed": args.base_seed,
                  "duration": args.duration, "candidates": results, "chosen_scale": best["scale"] if best else None}
        if best and args.output:
            text = files[best["scale"]].read_text(encoding="utf-8")
            head = (f"# coman tune --robust: Q_q x {best['scale']:g} of {Path(args.weights or 'config/lqr.yaml').name}"
                    f" chosen over {len(results)} candidates: mean tracking error {best['mean_error_rad']:.5f} rad, "
                    f"fall rate {best['fall_rate']:.2f} in {args.trials} {args.robust_imperfections} trials "
                    f"({args.robust_plant} plant, {args.robust_trajectory} walk, seeds {args.base_seed}.."
                    f"{args.base_seed + args.trials - 1})\n")
            Path(args.output).write_text(head + text, encoding="utf-8")
            report["written"] = str(args.output)
    if args.json:
        print(strict_json.dumps(report, indent=2))
    else:
        print_table(report)
    if best is None:
        print("coman tune: --robust: no candidate could be evaluated; nothing written", file=sys.stderr)
        return 1
    return 0


def print_table(r: dict) -> None:
    print(f"robust tuning of B: {r['trials']} trials per candidate, {r['imperfections']} imperfections, "
          f"{r['plant']} plant, {r['trajectory']} walk" + (f" cut to {r['duration']:g} s" if r["duration"] else ""))
    print("  Q_q scale   mean error rad   worst error rad   fall rate")
    for c in r["candidates"]:
        mark = "  <- chosen" if c["scale"] == r["chosen_scale"] else ""
        if c["status"] == "evaluated":
            print(f"  {c['scale']:9g}   {c['mean_error_rad']:14.5f}   {c['worst_error_rad']:15.5f}   "
                  f"{c['fall_rate']:9.2f}{mark}")
        else:
            print(f"  {c['scale']:9g}   {c['status']}: {c['why']}")
    if r.get("written"):
        print(f"wrote {r['written']}")

