"""Robustness campaigns: many walking trials of the daemon on the simulated robot, each with
its own seeded imperfections (docs/sim.md "Imperfections"), run on Dask and collected into
one table (docs/experiments.md "Campaigns").

    coman campaign SPEC.yaml --out DIR                 # a LocalCluster on this machine's cores
    coman campaign SPEC.yaml --out DIR --scheduler tcp://HOST:8786   # an existing cluster

The spec (YAML) names the cells: a grid over plants x controllers x imperfections x seeds x
trajectories x pushes, or a random draw of conditions (imperfections, trajectory, push,
seed) each run by every controller, so that controllers are compared on the same robots.
Each cell is one daemon run (`--lcm-url memq://`, simulated time: the same cell gives the
same row on any worker); its log is analysed on the worker and deleted, its row appended to
DIR/results.parquet with the spec, the git revision and the cell's seed.  A run that falls
is a row (status "fell"), one that fails is a row (status "failed", the error kept); a
worker that dies has its trial re-run elsewhere (Dask reschedules it).  Running the same
command again skips the cells already in the table (ok or fell; failed cells run again).
DIR/campaign.md holds the analysis (campaign_analysis.py)."""
from __future__ import annotations

import hashlib
import itertools
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import yaml

from .campaign_trial import RESULT_COLUMNS, daemon_args, failure_row, run_cell, run_cells  # noqa: F401
from .cli_types import output_dir, positive_int
from .errors import InputError
from .typed import registered_controllers

HELP = "run a robustness campaign (controllers x imperfections x seeds x trajectories x pushes) on Dask"

CONTROLLERS = registered_controllers()   # the C++ registry's (controller_registry.hpp)
PLANTS = ("reduced", "contact")
PRESETS = ("none", "paper-like")
TRAJECTORIES = ("paper", "short", "long")
SPEC_KEYS = {"campaign", "design", "plants", "controllers", "imperfections", "seeds", "base_seed", "draws",
             "trajectories", "pushes", "feedforward", "duration", "daemon_options"}
RESULTS = "results.parquet"


def add_arguments(p):
    p.add_argument("spec", type=Path, help="campaign spec (YAML; docs/experiments.md \"Campaigns\")")
    p.add_argument("--out", type=output_dir, required=True, help="output folder (results.parquet, campaign.md)")
    p.add_argument("--scheduler", default=None,
                   help="address of a running Dask scheduler (tcp://HOST:PORT); default: a LocalCluster")
    p.add_argument("--workers", type=positive_int, default=None,
                   help="LocalCluster workers (default: the number of cores)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--analysis-only", action="store_true", help="only (re)write campaign.md from the table")


# --- the spec ----------------------------------------------------------------------------
class SpecError(InputError):
    pass


def _list(spec, key, default, path):
    v = spec.get(key, default)
    if isinstance(v, (str, int, float, dict)) or v is None:
        v = [v]
    if not isinstance(v, list) or not v:
        raise SpecError(f"{path}: {key}: expected a non-empty list")
    return v


def _choices(values, key, allowed, path):
    for v in values:
        if v not in allowed:
            raise SpecError(f"{path}: {key}: '{v}' is not one of {', '.join(allowed)}")
    return values


def _imperfection(v, i, path):
    """A preset name, or a block {name, preset?, field: value...} (fields of the daemon's
    imperfections file): returns (name, block or None)."""
    where = f"{path}: imperfections[{i}]"
    if isinstance(v, str):
        if v not in PRESETS:
            raise SpecError(f"{where}: '{v}' is not a preset ({', '.join(PRESETS)}); give a block with a name "
                            "for anything else")
        return v, None
    if not isinstance(v, dict) or not isinstance(v.get("name"), str) or not v["name"]:
        raise SpecError(f"{where}: expected a preset name or a mapping with a non-empty 'name'")
    block = {k: x for k, x in v.items() if k != "name"}
    if "seed" in block:
        raise SpecError(f"{where}: seed: the campaign sets each cell's seed (use seeds / base_seed)")
    for k, x in block.items():
        if k == "preset":
            if x not in PRESETS:
                raise SpecError(f"{where}: preset: '{x}' is not one of {', '.join(PRESETS)}")
        elif isinstance(x, bool) or not isinstance(x, (int, float)):
            if not (k == "encoder_quantisation" and isinstance(x, bool)):
                raise SpecError(f"{where}: {k}: expected a number")
    return v["name"], block


def _push(v, i, path):
    where = f"{path}: pushes[{i}]"
    if v in (None, "none"):
        return "none", None
    if not isinstance(v, dict):
        raise SpecError(f"{where}: expected none or a mapping with magnitude, start, duration")
    unknown = set(v) - {"magnitude", "start", "duration", "direction"}
    if unknown:
        raise SpecError(f"{where}: unknown key {sorted(unknown)[0]} (magnitude, start, duration, direction)")
    try:
        m, s, d = float(v["magnitude"]), float(v["start"]), float(v["duration"])
    except (KeyError, TypeError, ValueError):
        raise SpecError(f"{where}: magnitude, start and duration must be numbers (N, s, s)") from None
    if m < 0 or d < 0 or s < 0:
        raise SpecError(f"{where}: magnitude, start and duration must be >= 0")
    direction = v.get("direction", [1.0, 0.0])
    if not (isinstance(direction, list) and len(direction) == 2):
        raise SpecError(f"{where}: direction: expected [x, z]")
    arg = f"{m:g},{s:g},{d:g},{float(direction[0]):g},{float(direction[1]):g}"
    return f"{m:g}N@{s:g}s/{d:g}s", arg


def load_spec(path: Path) -> dict:
    path = Path(path)
    try:
        spec = yaml.safe_load(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SpecError(f"{path}: not found") from None
    except yaml.YAMLError as e:
        raise SpecError(f"{path}: malformed YAML ({e})") from None
    if not isinstance(spec, dict):
        raise SpecError(f"{path}: expected a mapping of campaign fields")
    unknown = set(spec) - SPEC_KEYS
    if unknown:
        raise SpecError(f"{path}: unknown field '{sorted(unknown)[0]}' (expected {', '.join(sorted(SPEC_KEYS))})")
    if not isinstance(spec.get("campaign"), str) or not spec["campaign"]:
        raise SpecError(f"{path}: campaign: expected the campaign's name")
    design = spec.get("design", "grid")
    if design not in ("grid", "random"):
        raise SpecError(f"{path}: design: expected grid or random, got '{design}'")
    seeds = spec.get("seeds", 1)
    base = spec.get("base_seed", 1)
    if isinstance(base, bool) or not isinstance(base, int) or base < 0:
        raise SpecError(f"{path}: base_seed: expected a whole number >= 0")
    if isinstance(seeds, int) and not isinstance(seeds, bool):
        if seeds < 1:
            raise SpecError(f"{path}: seeds: expected a count >= 1 or a list of seeds")
        seeds = list(range(base, base + seeds))
    elif not (isinstance(seeds, list) and seeds and all(isinstance(s, int) and s >= 0 for s in seeds)):
        raise SpecError(f"{path}: seeds: expected a count >= 1 or a list of whole numbers >= 0")
    draws = spec.get("draws")
    if design == "random" and (not isinstance(draws, int) or isinstance(draws, bool) or draws < 1):
        raise SpecError(f"{path}: draws: the random design needs the number of conditions to draw (>= 1)")
    duration = spec.get("duration")
    if duration is not None and not (isinstance(duration, (int, float)) and duration > 0):
        raise SpecError(f"{path}: duration: expected seconds > 0 (or leave it out: the whole walk)")
    opts = spec.get("daemon_options", [])
    if not isinstance(opts, list) or not all(isinstance(o, (str, int, float)) for o in opts):
        raise SpecError(f"{path}: daemon_options: expected a list of coman_daemon arguments")
    ff = spec.get("feedforward", "exact")
    if not isinstance(ff, str):
        raise SpecError(f"{path}: feedforward: expected exact, gravity, none or terms joined by '+'")
    return {"path": str(path), "text": path.read_text(encoding="utf-8"), "name": spec["campaign"],
            "design": design,
            "plants": _choices(_list(spec, "plants", "contact", path), "plants", PLANTS, path),
            "controllers": _choices(_list(spec, "controllers", list(CONTROLLERS), path), "controllers",
                                    CONTROLLERS, path),
            "imperfections": [_imperfection(v, i, path)
                              for i, v in enumerate(_list(spec, "imperfections", "paper-like", path))],
            "seeds": seeds, "base_seed": base, "draws": draws,
            "trajectories": _choices(_list(spec, "trajectories", "paper", path), "trajectories", TRAJECTORIES,
                                     path),
            "pushes": [_push(v, i, path) for i, v in enumerate(_list(spec, "pushes", None, path))],
            "feedforward": ff, "duration": duration, "daemon_options": [str(o) for o in opts]}


def _cell(spec, plant, controller, imp, seed, trajectory, push, gains_text=None) -> dict:
    """gains_text: a gains file's text for the daemon's --gains (coman tune --robust's
    candidates; part of the key when given)."""
    params = {"plant": plant, "controller": controller, "imperfections": imp[0], "imperfections_block": imp[1],
              "seed": int(seed), "trajectory": trajectory, "push": push[0], "push_arg": push[1],
              "feedforward": spec["feedforward"], "duration": spec["duration"],
              "daemon_options": spec["daemon_options"]}
    if gains_text is not None:
        params["gains_text"] = gains_text
    key = hashlib.sha1(json.dumps(params, sort_keys=True).encode()).hexdigest()[:16]
    # The condition: everything but the controller (the pairs of a paired comparison).
    cond = {k: v for k, v in params.items() if k != "controller"}
    return {"key": key, "condition": hashlib.sha1(json.dumps(cond, sort_keys=True).encode()).hexdigest()[:16],
            **params}


def cells(spec: dict) -> list:
    """The campaign's cells, in a fixed order.  grid: every combination; random: `draws`
    conditions, condition i with seed base_seed + i and its
    imperfections, trajectory and push drawn from the lists by a generator seeded with
    base_seed, each run by every plant and controller."""
    out = []
    if spec["design"] == "grid":
        for plant, imp, traj, push, seed, c in itertools.product(
                spec["plants"], spec["imperfections"], spec["trajectories"], spec["pushes"], spec["seeds"],
                spec["controllers"]):
            out.append(_cell(spec, plant, c, imp, seed, traj, push))
        return out
    import numpy as np
    rng = np.random.default_rng(spec["base_seed"])
    for i in range(spec["draws"]):
        imp = spec["imperfections"][rng.integers(len(spec["imperfections"]))]
        traj = spec["trajectories"][rng.integers(len(spec["trajectories"]))]
        push = spec["pushes"][rng.integers(len(spec["pushes"]))]
        seed = spec["base_seed"] + i
        for plant in spec["plants"]:
            for c in spec["controllers"]:
                out.append(_cell(spec, plant, c, imp, seed, traj, push))
    return out


# --- the table ----------------------------------------------------------------------------
def _schema():
    import pyarrow as pa
    s, f, i = pa.string(), pa.float64(), pa.int64()
    cols = [("key", s), ("condition", s), ("plant", s), ("controller", s), ("imperfections", s), ("seed", i),
            ("trajectory", s), ("push", s), ("feedforward", s), ("status", s), ("fall_time_s", f),
            ("fall_reason", s), ("fall_step", s), ("time_walked_s", f), ("distance_walked_m", f),
            ("ankle_rad", f), ("knee_rad", f), ("hip_rad", f), ("xcom_mean_mm", f), ("xcom_final_mm", f),
            ("xcom_gradient_mm_s", f), ("peak_V", f), ("max_switch_jump_V", f), ("switches", i), ("error", s),
            ("worker", s), ("wall_s", f), ("campaign", s), ("spec_sha", s), ("git_revision", s),
            ("finished_utc", s)]
    return pa.schema(cols)


class ResultsTable:
    """DIR/results.parquet plus the parts written since it was last merged
    (DIR/results.parts/*.parquet, each written whole then renamed into place, so a crash
    loses at most the rows not yet flushed, which the next run re-runs).  merge() folds the
    parts into the one table."""

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self.main = self.folder / RESULTS
        self.parts = self.folder / "results.parts"
        self._n = 0

    def files(self):
        out = [self.main] if self.main.exists() else []
        return out + (sorted(self.parts.glob("*.parquet")) if self.parts.exists() else [])

    def read(self):
        import pyarrow as pa
        import pyarrow.parquet as pq
        tables = []
        for f in self.files():
            try:
                tables.append(pq.read_table(f, schema=_schema()))
            except Exception as e:
                raise InputError(f"{f}: not a campaign results table ({e})") from None
        return pa.concat_tables(tables) if tables else _schema().empty_table()

    def rows(self) -> list:
        return self.read().to_pylist()

    def append(self, rows: list, metadata: dict) -> None:
        if not rows:
            return
        import pyarrow as pa
        import pyarrow.parquet as pq
        self.parts.mkdir(parents=True, exist_ok=True)
        t = pa.Table.from_pylist(rows, schema=_schema().with_metadata(metadata))
        self._n += 1
        name = self.parts / f"{time.strftime('%Y%m%d-%H%M%S')}-{os.getpid()}-{self._n:05d}.parquet"
        tmp = name.with_suffix(".tmp")
        pq.write_table(t, tmp)
        os.replace(tmp, name)

    def merge(self, metadata: dict) -> None:
        import pyarrow.parquet as pq
        parts = sorted(self.parts.glob("*.parquet")) if self.parts.exists() else []
        if not parts:
            return
        t = self.read().replace_schema_metadata(metadata)
        tmp = self.main.with_suffix(".tmp")
        pq.write_table(t, tmp)
        os.replace(tmp, self.main)
        for p in parts:
            p.unlink()


def latest_rows(rows: list) -> dict:
    """key -> the row that counts: the last ok/fell row of a cell, else its last failure."""
    out = {}
    for r in rows:
        old = out.get(r["key"])
        if old is None or r["status"] != "failed" or old["status"] == "failed":
            out[r["key"]] = r
    return out


def git_revision() -> str:
    """The revision of the checkout the campaign is run from (the working directory: the
    installed package knows no source folder), "-dirty" with local changes; "unknown"
    outside a checkout."""
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True,
                             timeout=30).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=30).stdout.strip()
    except (OSError, subprocess.TimeoutExpired):
        return "unknown"
    return (rev + ("-dirty" if dirty else "")) if rev else "unknown"


# --- running ------------------------------------------------------------------------------
class Progress:
    """A one-line progress bar on stderr (a line per 10 % when stderr is not a terminal)."""

    def __init__(self, total: int, skipped: int, enabled: bool = True):
        self.total, self.skipped, self.enabled = total, skipped, enabled
        self.done = self.fell = self.failed = 0
        self.t0 = time.time()
        self.tty = sys.stderr.isatty()
        self._last_decile = -1

    def update(self, row: dict) -> None:
        self.done += 1
        self.fell += row["status"] == "fell"
        self.failed += row["status"] == "failed"
        if not self.enabled:
            return
        frac = self.done / max(self.total, 1)
        el = time.time() - self.t0
        rate = self.done / el if el > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else float("nan")
        bar = "#" * int(30 * frac) + "." * (30 - int(30 * frac))
        line = (f"[{bar}] {self.done}/{self.total} trials ({self.skipped} already done), {self.fell} fell, "
                f"{self.failed} failed, {rate:.2f} trials/s, ETA {eta:.0f} s")
        if self.tty:
            print("\r" + line, end="" if self.done < self.total else "\n", file=sys.stderr, flush=True)
        elif int(10 * frac) != self._last_decile or self.done == self.total:
            self._last_decile = int(10 * frac)
            print(line, file=sys.stderr, flush=True)


def start_client(scheduler=None, workers=None):
    """(client, cluster or None): a client of the scheduler at that address, or of a new
    LocalCluster of `workers` single-threaded worker processes (default: one per core).  Each
    worker imports what a trial needs now (campaign_trial.warm), so that its first trial
    costs what the others do.  Close both when done, or pass the client to several
    run_campaign calls to keep the workers warm between campaigns."""
    from distributed import Client, LocalCluster
    from . import campaign_trial
    if scheduler:
        client, cluster = Client(scheduler, timeout="30s"), None
    else:
        import dask
        # The worker's statistical profiler and GIL monitor sample the task's thread every
        # 10 ms / 1 ms: a trial is Python (log analysis) between daemon runs, so they cost it.
        # The nanny's MALLOC_TRIM_THRESHOLD_=65536 (inherited by the daemon too) made the log
        # analysis 20-50 % slower than in a plain process (bench/bench_campaign.py): left out;
        # one BLAS thread per worker kept.
        env = {k: v for k, v in dask.config.get("distributed.nanny.pre-spawn-environ", {}).items()
               if k != "MALLOC_TRIM_THRESHOLD_"}
        with dask.config.set({"distributed.worker.profile.enabled": False,
                              "distributed.admin.system-monitor.gil.enabled": False,
                              "distributed.nanny.pre-spawn-environ": env}):
            cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                                   processes=True, host="127.0.0.1", dashboard_address=None, silence_logs=40)
        client = Client(cluster)
    client.run(campaign_trial.warm)
    return client, cluster


MAX_BATCH = 8


def batches(todo: list, n_workers: int, batch=None) -> list:
    """The cells split into tasks of `batch` trials.  Default: about four tasks per worker,
    at most MAX_BATCH trials each (a task costs the scheduler milliseconds, against a trial's
    few tenths of a second; a task lost with its worker re-runs all its trials, and the
    progress bar moves per task)."""
    k = batch or min(MAX_BATCH, max(1, len(todo) // (4 * max(1, n_workers))))
    return [todo[i:i + k] for i in range(0, len(todo), k)]


def run_campaign(spec: dict, out: Path, scheduler=None, workers=None, progress=True, flush_rows=10,
                 flush_seconds=15.0, client=None, batch=None, profile=None) -> dict:
    """Runs the cells not yet in out's table; returns counts.  Rows are flushed every
    flush_rows rows or flush_seconds, and merged into results.parquet at the end.  client:
    an open Dask client to use (kept open; see start_client), else one is started and closed
    here.  The trajectories the cells need are planned here, once, and shipped with the
    tasks.  profile: a dict that receives where the time went: "trials" (each trial's
    row["timing"]), "setup_s" (the table read, the git revision), "trajectory_s" (planning),
    "spans" (each trial's wall-clock start and end), "submitted" (the wall-clock time the tasks
    were submitted), "trials_s" (from the first task submitted to the last row received), "flush_s" (the parts
    written meanwhile), "finish_s" (the last flush, closing the cluster, the merge)."""
    from distributed import as_completed
    from . import campaign_trial
    prof = profile if profile is not None else {}
    prof.setdefault("trials", [])
    t_setup = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    table = ResultsTable(out)
    all_cells = cells(spec)
    done = {k for k, r in latest_rows(table.rows()).items() if r["status"] in ("ok", "fell")}
    todo = [c for c in all_cells if c["key"] not in done]
    meta = {"campaign": spec["name"], "spec": spec["text"], "spec_path": spec["path"], "git_revision": git_revision()}
    spec_sha = hashlib.sha1(spec["text"].encode()).hexdigest()[:16]
    (out / "campaign_spec.yaml").write_text(spec["text"])
    bar = Progress(len(todo), len(all_cells) - len(todo), progress)
    counts = {"cells": len(all_cells), "skipped": len(all_cells) - len(todo), "ran": 0, "fell": 0, "failed": 0}
    if not todo:
        table.merge({k: str(v) for k, v in meta.items()})
        return counts
    prof["setup_s"] = time.perf_counter() - t_setup
    t0 = time.perf_counter()
    own = client is None
    if own:   # the workers start while this process plans the trajectories
        import concurrent.futures as cf
        with cf.ThreadPoolExecutor(1) as ex:
            starting = ex.submit(start_client, scheduler, workers)
            try:
                trajectories = _plan(todo, prof, t0)
            finally:
                client, cluster = starting.result()
                if "trajectory_s" not in prof:
                    client.close()
                    if cluster is not None:
                        cluster.close()
        prof["start_s"] = time.perf_counter() - t0   # planning and cluster start, overlapped
    else:
        trajectories = _plan(todo, prof, t0)
    pending, last = [], time.time()
    t0 = time.perf_counter()
    try:
        stamp = f"{time.time():.6f}"
        prof["submitted"] = time.time()
        tasks = batches(todo, len(client.scheduler_info().get("workers", {})), batch)
        [traj_future] = client.scatter([trajectories], broadcast=True, hash=False)
        futs = [client.submit(campaign_trial.run_cells, t, traj_future, key=f"coman-trial-{t[0]['key']}-{stamp}",
                              pure=False, retries=1) for t in tasks]
        by_future = dict(zip(futs, tasks))
        for fut in as_completed(futs):
            try:
                rows = fut.result()
            except Exception as e:   # the task itself could not run (e.g. killed its workers): rows
                rows = [failure_row(c, e) for c in by_future[fut]]
            for row in rows:
                prof["trials"].append(row.pop("timing", {}))
                prof.setdefault("spans", []).append(row.pop("span", None))
                row.update({"campaign": spec["name"], "spec_sha": spec_sha, "git_revision": meta["git_revision"],
                            "finished_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())})
                pending.append(row)
                bar.update(row)
                counts["ran"] += 1
                counts["fell"] += row["status"] == "fell"
                counts["failed"] += row["status"] == "failed"
            if len(pending) >= flush_rows or time.time() - last > flush_seconds:
                tf = time.perf_counter()
                table.append(pending, {k: str(v) for k, v in meta.items()})
                prof["flush_s"] = prof.get("flush_s", 0.0) + time.perf_counter() - tf
                pending, last = [], time.time()
    finally:
        prof["trials_s"] = time.perf_counter() - t0   # from the first task submitted to the last row
        t0 = time.perf_counter()
        table.append(pending, {k: str(v) for k, v in meta.items()})
        if own:
            client.close()
            if cluster is not None:
                cluster.close()
    table.merge({k: str(v) for k, v in meta.items()})
    prof["finish_s"] = time.perf_counter() - t0
    return counts


def _plan(todo, prof, t0) -> dict:
    """{preset: CSV text} of the trajectories the cells need, planned here once."""
    from . import campaign_trial
    out = {p: campaign_trial.trajectory_text(p) for p in sorted({c["trajectory"] for c in todo})}
    prof["trajectory_s"] = time.perf_counter() - t0
    return out


def run(args) -> int:
    from . import campaign_analysis
    spec = load_spec(args.spec)
    out = Path(args.out).resolve()
    if not args.analysis_only:
        n = len(cells(spec))
        print(f"campaign {spec['name']}: {n} cells ({spec['design']}: plants {spec['plants']}, controllers "
              f"{spec['controllers']}, imperfections {[i[0] for i in spec['imperfections']]}, "
              f"{len(spec['seeds']) if spec['design'] == 'grid' else spec['draws']} "
              f"{'seeds' if spec['design'] == 'grid' else 'draws'}, trajectories {spec['trajectories']}, "
              f"pushes {[p[0] for p in spec['pushes']]}) on "
              f"{args.scheduler or f'a LocalCluster of {args.workers or os.cpu_count()} workers'}", flush=True)
        t0 = time.time()
        c = run_campaign(spec, out, args.scheduler, args.workers, not args.no_progress)
        print(f"{c['ran']} trials run in {time.time() - t0:.1f} s ({c['skipped']} already in the table), "
              f"{c['fell']} fell, {c['failed']} failed; table: {out / RESULTS}", flush=True)
    rows = ResultsTable(out).rows()
    if not rows:
        print(f"coman campaign: {out / RESULTS}: no results yet", file=sys.stderr)
        return 1
    campaign_analysis.write(out, rows)
    print(f"analysis: {out / 'campaign.md'}")
    failed = sum(r["status"] == "failed" for r in latest_rows(rows).values())
    return 1 if failed and not args.analysis_only else 0
