"""What the raw controller jump at a phase switch is made of (issue 13; docs/controllers.md,
"Switching jumps"): a walk through the daemon's own loop (coman.loop) on a simulated plant,
recording at every switch the jump per drive split into the motor references' feed-forward
difference, the DS averaging of the two legs and the gain difference times the errors, and
beside them the per-leg DS term and the whole-body DS feed-forward term that walk.ds_law and
walk.ds_feedforward add (cpp/daemon/switch_jump.hpp).

    python -m coman.switch_jumps --plant reduced --controller A --preset paper [--switch-instant least_jump]
        [--ds-law paper|per_leg] [--ds-feedforward paper|whole_body] [--gain-blend S]
        [--leg-difference]

--leg-difference adds what the reduced plant's DS -> SS jumps are made of (docs/controllers.md,
"Switching jumps"): how much each double support of the trajectory changes the references'
leg difference (left minus right, per joint), and the link errors q - q_d per drive at every
DS -> SS switch of the walk.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from . import DRIVES, loop, sim

# The parts that add up to the jump, each on the sides' inputs as their DS options leave them
# (switch_jump.hpp), and beside them the options' own terms (already inside the parts).
PARTS = ("feedforward", "ds_averaging", "gains")
OPTION_TERMS = ("ds_legs", "ds_feedforward")
PHASES = {"DS": "DS", "LSS": "LSS", "RSS": "RSS"}
# Drive order LA LK LH RH RK RA: the legs' pairs (ankle, knee, hip) as (left, right) columns.
LEG_PAIRS = {"ankle": (0, 5), "knee": (1, 4), "hip": (2, 3)}


def read_trajectory(path) -> tuple:
    """(t, phase, q_d) of a `coman trajectory` file: times (s), phase names, references (n x 6,
    drive order)."""
    lines = [ln for ln in Path(path).read_text().splitlines() if ln and not ln.startswith("#")]
    head = lines[0].split(",")
    iq = [head.index(f"q_{d}") for d in DRIVES]
    rows = [ln.split(",") for ln in lines[1:]]
    t = np.array([float(r[0]) for r in rows])
    q = np.array([[float(r[i]) for i in iq] for r in rows])
    return t, [r[head.index("phase")] for r in rows], q


def leg_difference_changes(path) -> list:
    """Per double support of the trajectory: {t0, t1, ankle, knee, hip}, the change over it of
    the references' leg difference q_left - q_right per joint (rad).  The reduced plant's DS
    model keeps this difference frozen (docs/sim.md), so each leg ends such a DS about half of
    it from its own reference."""
    t, phase, q = read_trajectory(path)
    out, i = [], 0
    while i < len(phase):
        j = i
        while j < len(phase) and phase[j] == phase[i]:
            j += 1
        if phase[i] == "DS":
            d = {k: float((q[j - 1, a] - q[j - 1, b]) - (q[i, a] - q[i, b])) for k, (a, b) in LEG_PAIRS.items()}
            out.append({"t0": float(t[i]), "t1": float(t[j - 1]), **d})
        i = j
    return out


def make_trajectory(preset: str, folder) -> Path:
    path = Path(folder) / f"{preset}.csv"
    r = subprocess.run([sys.executable, "-m", "coman.cli", "trajectory", "--preset", preset, "--output", str(path)],
                       capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        raise RuntimeError(f"coman trajectory --preset {preset}: {r.stderr.strip()}")
    return path


def walk_switches(plant_kind: str, controller: str, trajectory, duration=None, **options) -> dict:
    """Walks `trajectory` (bumpless transfer off unless options say otherwise) and returns
    {"switches": [{time_s, from, to, jump_V, applied_V, terms: {part: 6 volts}, link_error: q - q_d
    (6 rad, the frame the switching tick ran on against the reference it used), spring_torque: the
    frame's joint torques (6 N m)}], "fell": bool,
    "deferred_ticks": int, "ticks": int, "ds_law", "ds_feedforward": the DS law in force}."""
    options.setdefault("bumpless_transfer", False)
    plant = sim.make_plant(plant_kind)
    ctl = loop.ControlLoop(plant=plant_kind, controller=controller, mode="walk", trajectory=str(trajectory),
                           on_phase=plant.set_phase, **options)
    plant.reset(q=ctl.trajectory_start())
    n_max = int(((duration or ctl.trajectory_duration) + 0.5) * ctl.rate_hz)
    out, count, prev_phase, prev_v = [], 0, "DS", np.zeros(6)
    fell = False
    for k in range(n_max):
        frame = plant.sensors()
        v = ctl.tick(frame)
        plant.step(v)
        st = ctl.status()
        if st.switch_count != count:
            count = st.switch_count
            out.append({"time_s": st.time, "from": prev_phase, "to": st.phase, "jump_V": st.last_switch_jump,
                        "applied_V": float(np.abs(v - prev_v).max()),
                        "link_error": np.asarray(frame["q"], float) - np.asarray(st.q_d, float),
                        "spring_torque": np.asarray(frame["tau"], float),
                        "terms": {p: np.asarray(st.last_switch_terms[p]) for p in (*PARTS, "total", *OPTION_TERMS)}})
        prev_phase, prev_v = st.phase, v
        if (k % 20 == 0 and plant.truth()["fallen"]) or st.mode in ("safe", "estop"):
            fell = True
            break
        if st.walk_finished and st.mode == "hold":
            break
    return {"switches": out, "fell": fell, "deferred_ticks": st.switch_deferred_ticks, "ticks": k + 1,
            "ds_law": "per_leg" if st.ds_per_leg else "paper",
            "ds_feedforward": "whole_body" if st.ds_whole_body else "paper"}


def jump_stats(jumps, band=(0.8, 1.2)) -> dict:
    """min / median / max of the raw jumps and how many lie inside, below and above the band."""
    j = np.asarray(jumps, float)
    lo, hi = band
    if j.size == 0:
        return {"n": 0}
    return {"n": int(j.size), "min": float(j.min()), "median": float(np.median(j)), "max": float(j.max()),
            "inside": int(((j >= lo) & (j <= hi)).sum()), "below": int((j < lo).sum()), "above": int((j > hi).sum())}


def summary_rows(switches: list) -> list:
    """Per kind of switch (DS->SS, SS->DS): median |part| per drive over the switches."""
    rows = []
    for kind, sel in (("DS->SS", lambda s: s["from"] == "DS"), ("SS->DS", lambda s: s["to"] == "DS")):
        ss = [s for s in switches if sel(s)]
        if not ss:
            continue
        for part in (*PARTS, "total", *OPTION_TERMS):
            m = np.median([np.abs(s["terms"][part]) for s in ss], axis=0)
            rows.append([kind, part, len(ss), *[f"{x:.2f}" for x in m]])
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m coman.switch_jumps", description=__doc__.split("\n\n")[0])
    ap.add_argument("--plant", default="reduced", choices=sim.plant_names())
    ap.add_argument("--controller", default="A")
    ap.add_argument("--preset", default="paper", choices=("paper", "short", "long"))
    ap.add_argument("--feedforward", default=None)
    ap.add_argument("--switch-instant", default="first", choices=("first", "least_jump"))
    ap.add_argument("--no-cop-feedback", action="store_true")
    ap.add_argument("--ds-law", default=None, choices=("auto", "paper", "per_leg"))
    ap.add_argument("--ds-feedforward", default=None, choices=("paper", "whole_body"))
    ap.add_argument("--gain-blend", type=float, default=None, metavar="S",
                    help="walk.gain_blend: the DS gains blended with the SS ones over S s (0: off)")
    ap.add_argument("--bumpless", choices=("on", "off"), default="off")
    ap.add_argument("--leg-difference", action="store_true",
                    help="also the references' leg-difference change over each DS and the link errors at DS -> SS")
    a = ap.parse_args(argv)
    opts = {"switch_instant": a.switch_instant, "bumpless_transfer": a.bumpless == "on"}
    if a.feedforward:
        opts["feedforward"] = a.feedforward
    if a.no_cop_feedback:
        opts["cop_feedback"] = "off"
    if a.ds_law:
        opts["ds_law"] = a.ds_law
    if a.ds_feedforward:
        opts["ds_feedforward"] = a.ds_feedforward
    if a.gain_blend is not None:
        opts["gain_blend"] = a.gain_blend
    with tempfile.TemporaryDirectory() as d:
        path = make_trajectory(a.preset, d)
        res = walk_switches(a.plant, a.controller, path, **opts)
        legs = leg_difference_changes(path) if a.leg_difference else None
    sw = res["switches"]
    jumps = np.array([s["jump_V"] for s in sw])
    print(f"{a.plant} plant, controller {a.controller}, {a.preset} walk, switch_instant {a.switch_instant}, "
          f"ds_law {res['ds_law']}, ds_feedforward {res['ds_feedforward']}: "
          f"{len(sw)} switches, {'FELL' if res['fell'] else 'walked to the end'} ({res['ticks']} ticks), "
          f"deferred ticks {res['deferred_ticks']}")
    if len(jumps):
        st = jump_stats(jumps)
        print(f"raw jump V min / median / max {st['min']:.2f} / {st['median']:.2f} / {st['max']:.2f}; "
              f"inside / below / above 0.8-1.2 V: {st['inside']} / {st['below']} / {st['above']} of {st['n']}; "
              f"within 1.2 V: {int((jumps <= 1.2).sum())} of {len(jumps)}")
    print("\nmedian |part| per drive (V) over the switches of each kind:")
    print("| switch | part | n | " + " | ".join(DRIVES) + " |")
    print("|---|---|---|" + "---|" * len(DRIVES))
    for r in summary_rows(sw):
        print("| " + " | ".join(map(str, r)) + " |")
    print("\nevery switch: time s, from -> to, raw jump V, applied V, largest part")
    for s in sw:
        big = max(PARTS, key=lambda p: np.abs(s["terms"][p]).max())
        print(f"  {s['time_s']:7.3f}  {s['from']:>3} -> {s['to']:<3}  {s['jump_V']:6.2f}  {s['applied_V']:5.2f}  {big}")
    if legs is not None:
        print("\nthe references' leg difference (left - right, rad): its change over each DS of the trajectory")
        print("| DS from s | to s | ankle | knee | hip |\n|---|---|---|---|---|")
        for d in legs:
            print(f"| {d['t0']:.3f} | {d['t1']:.3f} | {d['ankle']:+.3f} | {d['knee']:+.3f} | {d['hip']:+.3f} |")
        print("\nlink errors q - q_d (rad) and the knees' joint (spring) torques (N m) at every DS -> SS switch")
        print("| time s | to | " + " | ".join(DRIVES) + " | tau LK | tau RK |\n|---|---|" + "---|" * (len(DRIVES) + 2))
        for s in sw:
            if s["from"] == "DS":
                tau = s["spring_torque"]
                print(f"| {s['time_s']:.3f} | {s['to']} | " + " | ".join(f"{x:+.3f}" for x in s["link_error"])
                      + f" | {tau[1]:+.1f} | {tau[4]:+.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
