"""One campaign trial (a cell of campaign.py) as it runs on a Dask worker or in this process:
the daemon's walk on the simulated robot (`--lcm-url memq://`, simulated time), its log
analysed and deleted, one row.

What a trial needs beyond its cell, and how it is kept between trials of a worker process:
the walking trajectory.  A preset is deterministic, so the campaign's driver plans each
preset once (trajectory_text, in process) and ships the CSV text with the tasks; a worker
writes it once to a file named by the text's SHA-1 (trajectory_file) and every later trial
of that worker reads the same file.  A trial without shipped text (run in this process, e.g.
by a test) plans the preset itself, with the same code: the same text, the same row.

Each trial also returns where its time went (row["timing"], seconds): trajectory (lookup or
planning), the daemon's own phases as it reports them with --timing (config, models,
trajectory parsing, setup of plant/HAL/loop, run, log flush) and the rest of its process
(exec, exit), the log analysis, and the whole trial."""
from __future__ import annotations

import argparse
import contextlib
import functools
import hashlib
import io
import os
import re
import socket
import subprocess
import tempfile
import time
from pathlib import Path

import yaml

# The columns that are the trial's result: equal for the same cell on any worker.
RESULT_COLUMNS = ("status", "fall_time_s", "fall_reason", "fall_step", "time_walked_s", "distance_walked_m",
                  "ankle_rad", "knee_rad", "hip_rad", "xcom_mean_mm", "xcom_final_mm", "xcom_gradient_mm_s",
                  "peak_V", "max_switch_jump_V", "switches")
CELL_COLUMNS = ("key", "condition", "plant", "controller", "imperfections", "seed", "trajectory", "push",
                "feedforward")
TIMING_LINE = re.compile(r"coman_daemon: timing: (.*)")
TIMING_PART = re.compile(r"(\w+) ([0-9.eE+-]+) ms")


@functools.lru_cache(maxsize=None)
def trajectory_text(preset: str) -> str:
    """The CSV of `coman trajectory --preset PRESET`, planned in this process (once per
    process and preset: the planner is deterministic)."""
    from . import trajectory
    p = argparse.ArgumentParser()
    trajectory.add_arguments(p)
    with tempfile.TemporaryDirectory(prefix="coman-traj-") as d:
        path = Path(d) / f"{preset}.csv"
        args = p.parse_args(["--preset", preset, "--output", str(path)])
        out = io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
            rc = trajectory.run(args)
        if rc != 0:
            raise RuntimeError(f"coman trajectory --preset {preset}: {out.getvalue().strip()}")
        return path.read_text(encoding="utf-8")


_FILES: dict = {}


def trajectory_file(text: str) -> str:
    """This process's file holding `text`, named by its SHA-1 (written once per process)."""
    sha = hashlib.sha1(text.encode()).hexdigest()
    path = _FILES.get(sha)
    if path is None or not Path(path).exists():
        d = Path(tempfile.mkdtemp(prefix="coman-campaign-traj-"))
        path = str(d / f"{sha[:16]}.csv")
        Path(path).write_text(text, encoding="utf-8")
        _FILES[sha] = path
    return path


def daemon_args(cell: dict, traj: str, imperfections_file: str | None, gains_file: str | None = None) -> list:
    args = ["--plant", cell["plant"], "--controller", cell["controller"], "--mode", "walk", "--trajectory", traj,
            "--sensor-noise", cell["seed"], "--imperfections", imperfections_file or cell["imperfections"],
            "--imperfections-seed", cell["seed"], "--feedforward", cell["feedforward"]]
    if cell["push_arg"]:
        args += ["--push", cell["push_arg"]]
    if cell["duration"]:
        args += ["--duration", cell["duration"]]
    if gains_file:
        args += ["--gains", gains_file]
    return args + list(cell["daemon_options"])


def _run_daemon(args, log):
    """coman_daemon --timing with its log at `log` (as experiment._daemon): (the simulated
    robot's fall or None, wall s, its stderr)."""
    from .daemon_proc import daemon_binary
    from .experiment import FALL_LINE
    t0 = time.perf_counter()
    r = subprocess.run([str(daemon_binary()), "--lcm-url", "memq://", "--log", str(log), *map(str, args),
                        "--timing"], capture_output=True, text=True, timeout=3600)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(f"coman_daemon {' '.join(map(str, args))}: exit {r.returncode}: {r.stderr.strip()}")
    fall = next((FALL_LINE.search(l) for l in r.stderr.splitlines() if FALL_LINE.search(l)), None)
    return ({"time_s": float(fall.group(1)), "reason": fall.group(2)} if fall else None), wall, r.stderr


def daemon_phases(stderr: str) -> dict:
    """{phase: s} from the daemon's --timing line (empty without one)."""
    m = next((TIMING_LINE.search(l) for l in stderr.splitlines() if TIMING_LINE.search(l)), None)
    return {k: float(v) / 1e3 for k, v in TIMING_PART.findall(m.group(1))} if m else {}


def warm() -> str:
    """Imports what a trial needs (run on each worker when the cluster starts: its first
    trial is then no slower than the others)."""
    from . import analyze, experiment, logs  # noqa: F401
    return f"{socket.gethostname()}:{os.getpid()}"


def run_cell(cell: dict, trajectories: dict | None = None) -> dict:
    """One trial: the daemon's walk, its log analysed and deleted; a row.  trajectories:
    {preset: CSV text} shipped by the driver (else planned here).  Never raises: a failure
    is a row with status "failed" and the error."""
    from . import analyze, logs
    t0 = time.perf_counter()
    timing = {}
    started = time.time()
    row = {k: cell[k] for k in CELL_COLUMNS}
    row.update({c: None for c in RESULT_COLUMNS})
    row["error"] = None
    try:
        text = (trajectories or {}).get(cell["trajectory"])
        traj = trajectory_file(text if text is not None else trajectory_text(cell["trajectory"]))
        timing["trajectory"] = time.perf_counter() - t0
        with tempfile.TemporaryDirectory(prefix="coman-trial-") as d:
            imp_file = None
            if cell["imperfections_block"] is not None:
                imp_file = str(Path(d) / "imperfections.yaml")
                Path(imp_file).write_text(yaml.safe_dump({"imperfections": cell["imperfections_block"]}))
            gains_file = None
            if cell.get("gains_text") is not None:
                gains_file = str(Path(d) / "gains.yaml")
                Path(gains_file).write_text(cell["gains_text"], encoding="utf-8")
            log = Path(d) / "trial.lcmlog"
            plant_fall, wall, stderr = _run_daemon(daemon_args(cell, traj, imp_file, gains_file), log)
            phases = daemon_phases(stderr)
            timing.update({f"daemon_{k}": v for k, v in phases.items()})
            timing["daemon_process"] = wall - sum(phases.values())   # exec, dynamic loading, exit
            t1 = time.perf_counter()
            m = analyze.metrics(logs.read(log))
        timing["analysis"] = time.perf_counter() - t1
        f = m.get("fall")
        row.update({"status": "fell" if f else "ok",
                    "fall_time_s": f["walk_time_s"] if f else None,
                    "fall_reason": (f"{f['cause']}: {f['cause_text']}" if f else None),
                    "fall_step": (str(f["step"]) if f else None),
                    "time_walked_s": m.get("time_walked_s"), "distance_walked_m": m.get("distance_walked_m"),
                    "ankle_rad": m["joint_error_rad"]["ankle"], "knee_rad": m["joint_error_rad"]["knee"],
                    "hip_rad": m["joint_error_rad"]["hip"], "xcom_mean_mm": m["xcom_error_mm"]["mean"],
                    "xcom_final_mm": m["xcom_error_mm"]["final"],
                    "xcom_gradient_mm_s": m["xcom_error_mm"]["gradient_mm_per_s"],
                    "peak_V": m["voltage"]["peak_V"], "max_switch_jump_V": m["switches"]["max_voltage_jump_V"],
                    "switches": m["switches"]["count"]})
        if plant_fall and not f:   # the plant fell but the log did not show it: keep the plant's word
            row.update({"status": "fell", "fall_reason": plant_fall["reason"]})
    except Exception as e:   # a row, never a lost trial
        row.update({"status": "failed", "error": f"{type(e).__name__}: {str(e).strip()[:2000]}"})
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    row["wall_s"] = time.perf_counter() - t0
    timing["trial"] = row["wall_s"]
    row["timing"] = timing
    row["span"] = (started, time.time())   # wall clock: when it ran (the bench's gaps between trials)
    return row


def run_cells(cells: list, trajectories: dict | None = None) -> list:
    """A batch of trials in one task, in order."""
    return [run_cell(c, trajectories) for c in cells]


def failure_row(cell: dict, e: BaseException) -> dict:
    row = {k: cell[k] for k in CELL_COLUMNS}
    row.update({c: None for c in RESULT_COLUMNS})
    row.update({"status": "failed", "error": f"{type(e).__name__}: {str(e).strip()[:2000]}", "worker": None,
                "wall_s": None, "timing": {}, "span": None})
    return row
