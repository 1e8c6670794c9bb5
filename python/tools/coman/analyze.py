"""Metrics of daemon runs from their LCM logs: per-joint average tracking error (Table 9),
X-CoM mean, final and gradient errors (Table 10), CoM height, voltage peaks and saturation
(Fig. 12), phase switches and their voltage jumps, CoP against the support polygon, loop
statistics, a fall with its time, step and cause (falls.py; null when the robot did
not fall) with the time and distance walked, and how complete the log is: ticks missing
from it (sequence gaps) and what the daemon reported losing or not writing.  An
incomplete log is analysed (over the ticks it has) with a warning."""
from __future__ import annotations

import sys

import numpy as np

from . import falls, lcm_io, logs, strict_json
from .cli_types import existing_file
from .msgs import controller_status_t, operator_command_t

HELP = "metrics of coman_daemon runs from their LCM logs (Tables 9 and 10 quantities)"
JOINTS = {"ankle": (0, 5), "knee": (1, 4), "hip": (2, 3)}   # drive indices LA LK LH RH RK RA
WALK = operator_command_t.MODE_WALK


def metrics(run: logs.RunLog) -> dict:
    walking = run.mode == WALK
    sel = walking if walking.any() else np.ones_like(walking, bool)
    err = np.abs(run.q - run.q_d)[sel]
    out = {"log": run.path, "ticks": int(len(run.t)), "duration_s": float(run.t[-1] - run.t[0]),
           "walk_ticks": int(walking.sum())}
    out["joint_error_rad"] = {j: float(err[:, list(ix)].mean()) for j, ix in JOINTS.items()}
    out["joint_error_per_drive_rad"] = err.mean(axis=0).tolist()
    ex = np.abs(run.com_x - run.com_x_d)[sel]
    dur = float(run.t[sel][-1] - run.t[sel][0]) if sel.sum() > 1 else 0.0
    travel = float(run.com_x_d[sel][-1] - run.com_x_d[sel][0])
    out["xcom_error_mm"] = {"mean": 1e3 * float(ex.mean()), "final": 1e3 * float(ex[-1]),
                            "gradient_mm_per_s": 1e3 * float(ex[-1]) / dur if dur else float("nan"),
                            "desired_travel_m": travel,
                            "final_over_travel_pct": 100 * float(ex[-1]) / travel if travel else float("nan")}
    out["com_height_m"] = {"mean": float(run.com_z[sel].mean()), "min": float(run.com_z[sel].min()),
                           "max": float(run.com_z[sel].max())}
    out["voltage"] = {"peak_per_drive_V": np.abs(run.volts).max(axis=0).tolist(),
                      "peak_V": float(np.abs(run.volts).max()),
                      "saturated_fraction": float(run.saturated.any(axis=1).mean())}
    switches = np.nonzero(np.diff(run.phase) != 0)[0] + 1
    t_walk0 = float(run.t[sel][0])
    # what reached the motors at the switch tick (after the bumpless transfer)
    applied = [float(np.abs(run.volts[i] - run.volts[i - 1]).max()) for i in switches]
    out["switches"] = {"count": int(len(switches)), "times_s": run.t[switches].tolist(),
                       "sequence": [int(run.phase[0])] + [int(run.phase[i]) for i in switches],
                       "max_voltage_jump_V": float(run.jump.max()) if len(run.jump) else 0.0,
                       "jumps_V": run.jump[switches].tolist(),
                       "applied_jumps_V": applied,
                       "max_applied_jump_V": max(applied, default=0.0),
                       # eq. (27)'s margin at each switch with its actual t_s (the daemon records it
                       # on the switch tick), and the switches that violated it
                       "margins": run.margin[switches].tolist(),
                       "walk_t0_s": t_walk0,
                       "violations": [{"time_s": float(run.t[i] - t_walk0), "margin": float(run.margin[i]),
                                       "to_phase": int(run.phase[i])}
                                      for i in switches if run.margin[i] < 0]}
    # CoP against the polygon of the support sole(s): heel -0.05, toe +0.09 about the ankle.
    valid = run.cop_valid & sel
    rel = run.cop_x[valid] - run.support_sole_x[valid]
    out["cop"] = {"valid_fraction": float(valid.sum() / max(sel.sum(), 1)),
                  "min_x_rel_support_m": float(rel.min()) if rel.size else float("nan"),
                  "max_x_rel_support_m": float(rel.max()) if rel.size else float("nan"),
                  "min_switching_margin": float(run.margin[sel].min())}
    if run.status:
        last = run.status[-1]
        out["loop"] = {"ticks": int(last.ticks), "deadline_misses": int(last.deadline_misses),
                       "compute_p99_us": float(np.median([s.compute_p99_us for s in run.status])),
                       "rejected_messages": int(last.rejected_messages),
                       "fault_flags": int(last.fault_flags)}
        # What the daemon said about its own record, as of its last logged status.
        out["record"] = {"dropped_records": int(last.dropped_records),
                         "log_state": lcm_io.name_of(controller_status_t, "LOG_", last.log_state),
                         "log_events_dropped": int(last.log_events_dropped),
                         "log_events_unwritten": int(last.log_events_unwritten)}
    out["log_gaps"] = run.gaps
    out["truncated_tail_bytes"] = run.truncated_tail_bytes
    out["fall"] = falls.analyse(run)
    out["fell"] = out["fall"] is not None
    out.update(falls.walked(run, out["fall"]))
    return out


def completeness_warnings(m: dict) -> list:
    """Sentences on what is missing from the log of metrics m (empty: complete)."""
    out = []
    g = m.get("log_gaps") or {}
    if g.get("missing_ticks"):
        where = ", ".join(f"seq {a}" if a == b else f"seq {a}-{b}" for a, b in g["ranges"][:5])
        more = f" and {len(g['ranges']) - 5} more gaps" if len(g["ranges"]) > 5 else ""
        chans = ", ".join(f"{c} {n}" for c, n in g["per_channel"].items() if n)
        out.append(f"log incomplete: {g['missing_ticks']} of {g['expected_ticks']} ticks missing "
                   f"({chans}) at {where}{more}; the metrics use the ticks present")
    if m.get("truncated_tail_bytes"):
        out.append(f"the log ends in an incomplete event ({m['truncated_tail_bytes']} bytes): its writer "
                   "was stopped mid-write (SIGKILL?); the events before it are used")
    r = m.get("record") or {}
    if r.get("log_state") == "CAPPED":
        out.append(f"the daemon stopped logging at log.max_bytes: the run went on after the log's "
                   f"end ({r['log_events_unwritten']} events not written by then)")
    elif r.get("log_state") == "FAILED":
        out.append("the daemon's log writes failed: the run went on after the log's end")
    if r.get("dropped_records") or r.get("log_events_dropped"):
        out.append(f"the daemon reported {r['dropped_records']} loop records dropped and "
                   f"{r['log_events_dropped']} log events dropped")
    return out


SAFE = operator_command_t.MODE_SAFE


def push_metrics(run: logs.RunLog, start: float, duration: float) -> dict:
    """A push on the standing robot: the peak CoM speed it gave (the robot's own CoM
    estimate, differentiated; within 0.3 s of the push's end), the CoP excursion from rest,
    whether the robot fell (the daemon lost the plant and went safe), whether it took a
    recovery step (a phase other than double support after the push's start: "stepped") and,
    if it did not fall, when the CoP settled (last time it was more than 5 mm from where it
    settles, from the push's end): from rest, or after a step from where it stands in the new
    stance (the mean valid CoP of the log's last 0.5 s, "settled_cop_x"; none valid there:
    NaN, and recovery_s None as for a fall).  The rest CoP (mean
    valid CoP until 0.1 s before the push) is returned as rest_cop_x.  Raises logs.LogError
    when the log has no valid CoP before the push or no tick in its window."""
    t = run.t - run.t[0]
    cop = np.where(run.cop_valid, run.cop_x, np.nan)
    before = cop[t < start - 0.1]
    if not np.isfinite(before).any():
        raise logs.LogError(f"{run.path}: no valid CoP before the push at {start:g} s "
                            "(the rest CoP is its mean until 0.1 s before)")
    rest = float(np.nanmean(before))
    during = (t >= start) & (t < start + duration + 0.3)
    if not during.any():
        raise logs.LogError(f"{run.path}: no ticks in the push window {start:g}-"
                            f"{start + duration + 0.3:g} s (the log spans {t[-1]:.3f} s)")
    v_com = np.gradient(run.com_x, t)
    end = start + duration
    fell = falls.fall_tick(run) is not None or int(run.mode[-1]) == SAFE
    stepped = bool((np.asarray(run.phase)[t >= start] != 0).any())
    settled = rest
    if stepped:
        last = (t > t[-1] - 0.5) & np.isfinite(cop)
        settled = float(np.mean(cop[last])) if last.any() else float("nan")
    after = (t > end) & (np.abs(cop - settled) > 0.005)
    return {"rest_cop_x": rest, "stepped": stepped, "settled_cop_x": settled,
            "peak_com_speed_m_s": float(np.abs(v_com[during]).max()),
            "cop_excursion_m": float(np.nanmax(np.abs(cop[t >= start] - rest))),
            "fell": fell,
            "recovery_s": None if fell or not np.isfinite(settled)
            else (float(t[after].max() - end) if after.any() else 0.0)}


def fall_line(r: dict) -> str:
    """One line on the fall of a run's metrics (or that there was none)."""
    f = r.get("fall")
    walked = (f"; walked {r['time_walked_s']:.2f} s, {r['distance_walked_m']:.3f} m"
              if r.get("time_walked_s") is not None else "")
    if not f:
        return "no fall" + walked
    return (f"FELL at {f['time_s']:.3f} s in the {f['step']} ({f['detected_by']}): "
            f"{f['cause']}: {f['cause_text']}" + walked)


def add_arguments(p):
    p.add_argument("logs", nargs="+", type=existing_file, help="LCM event logs written by coman_daemon --log")
    p.add_argument("--json", action="store_true")


def run(args) -> int:
    results = []
    for path in args.logs:
        try:
            results.append(metrics(logs.read(path)))
        except logs.LogError as e:
            print(f"coman analyze: {e}", file=sys.stderr)
            return 2
        for w in completeness_warnings(results[-1]):
            print(f"coman analyze: warning: {path}: {w}", file=sys.stderr)
    if args.json:
        print(strict_json.dumps(results if len(results) > 1 else results[0], indent=2))
        return 0
    for r in results:
        je, xe = r["joint_error_rad"], r["xcom_error_mm"]
        print(f"{r['log']}: {r['duration_s']:.2f} s, {r['switches']['count']} switches, "
              f"peak |V| {r['voltage']['peak_V']:.2f} V")
        print(f"  joint error (rad)  ankle {je['ankle']:.4f}  knee {je['knee']:.4f}  hip {je['hip']:.4f}")
        print(f"  X-CoM error (mm)   mean {xe['mean']:.1f}  final {xe['final']:.1f}  "
              f"gradient {xe['gradient_mm_per_s']:.2f} mm/s")
        print(f"  phase switches: controller-output jump up to {r['switches']['max_voltage_jump_V']:.3f} V, "
              f"applied to the motors up to {r['switches']['max_applied_jump_V']:.3f} V; "
              f"{len(r['switches']['violations'])} switching-condition (eq. 27) violations")
        for v in r["switches"]["violations"]:
            print(f"    violation at {v['time_s']:.3f} s of the walk: margin {v['margin']:.3g}")
        for w in completeness_warnings(r):
            print(f"  WARNING: {w}")
        print("  " + fall_line(r))
    return 0
