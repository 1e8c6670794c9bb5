"""Why the exact feed-forward falls where gravity compensation walks (issue 11; the finding is
in docs/experiments.md "Why the exact feed-forward falls").

The paper walk on the contact plant, schedule switching, joint controllers alone, one run
(seed 1000) per case and controller:
- the feed-forward split into its terms (coman/core/feedforward.hpp): exact, gravity, none,
  exact without one term, gravity with one term;
- the position gain K_m1 scaled in double support, in single support or in both (A and C;
  B's gains come from its LQR design and are left as they are);
and per run: where it fell (coman analyze), the mean joint error over the first three
swings, and two double-support measurements of the first three double supports with the
feet apart (1.6-3.4 s): the largest pitch of one foot relative to the other (forward
kinematics of the measured joints; both feet flat on the ground is 0) and the share of
the time the two loaded feet have their CoPs on opposite edges of their soles.
Besides, from the trajectory alone: what the double-support law asks of the two legs when
the feet are apart (it controls their mean), and the size of each feed-forward term."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from . import analyze, falls, gains_io, load_models, logs

EXACT_WITHOUT = "gravity+coriolis+inertia+friction+motor-inertia+motor-damping+rates"
# (label, feed-forward, K_m1 factor per phase or None, controllers)
CASES = [
    ("exact (eqs. C1-C2)", "exact", None, "ABC"),
    ("gravity (Fig. 7 G_ff)", "gravity", None, "ABC"),
    ("none", "none", None, "ABC"),
    ("exact without motor-damping (D thd_d)", EXACT_WITHOUT.replace("+motor-damping", ""), None, "ABC"),
    ("exact without motor-inertia (J thdd_d)", EXACT_WITHOUT.replace("+motor-inertia", ""), None, "ABC"),
    ("exact without inertia (M qdd_d)", EXACT_WITHOUT.replace("+inertia", "", 1), None, "ABC"),
    ("exact without coriolis and friction", EXACT_WITHOUT.replace("+coriolis", "").replace("+friction", ""),
     None, "ABC"),
    ("gravity + rates", "gravity+rates", None, "ABC"),
    ("gravity + inertia", "gravity+inertia", None, "ABC"),
    ("gravity + rates + motor-damping", "gravity+rates+motor-damping", None, "ABC"),
    ("exact, K_m1 x 0.5", "exact", {"DS": 0.5, "SS": 0.5}, "AC"),
    ("exact, DS K_m1 x 0.5", "exact", {"DS": 0.5}, "AC"),
    ("exact, SS K_m1 x 0.5", "exact", {"SS": 0.5}, "AC"),
    ("gravity, K_m1 x 2", "gravity", {"DS": 2.0, "SS": 2.0}, "AC"),
    ("gravity, DS K_m1 x 2", "gravity", {"DS": 2.0}, "AC"),
    ("gravity, SS K_m1 x 2", "gravity", {"SS": 2.0}, "AC"),
]
SWINGS_3 = 3.2        # s: the end of swing 3 in the paper preset (docs/trajectory.md)
DS_WINDOW = (1.6, 3.4)  # s: the first three double supports with the feet apart


def study_gains_path() -> Path:
    """The gains the study was measured with (the hand-set A and C of before issue 13's
    Routh tuning): its findings are about those gains, so every case runs on them."""
    from . import data_path
    return data_path("config", "gains-feedforward-study.yaml")


def scaled_gains(path: Path, factors: dict) -> Path:
    """A gains file with K_m1 of A and C times factors['DS'] / factors['SS'] (SS: both
    single-support phases; the LSS gains mirror the RSS ones as in the study's gains)."""
    g = gains_io.load(study_gains_path())
    for ph, key in (("DS", "DS"), ("RSS", "SS"), ("LSS", "SS")):
        for c in ("A", "C"):
            g[ph][c]["K_m1"] = [k * factors.get(key, 1.0) for k in g[ph][c]["K_m1"]]
    gains_io.save(g, path, f"coman experiment feedforward: config/gains-feedforward-study.yaml with K_m1 of "
                  f"A and C x {factors}")
    return path


def ds_measures(run, models) -> dict:
    """The double-support measurements of a run (module docstring)."""
    lss = models.model("LSS")
    t = run.t
    ds = (run.phase == 0) & (t >= DS_WINDOW[0]) & (t < DS_WINDOW[1])
    idx = np.nonzero(ds)[0]
    pitch = np.array([lss.frame_pitch("r_sole", run.q[i]) for i in idx]) if idx.size else np.zeros(0)
    geo = falls.geometry()
    cl, _, _ = falls.foot_cop(run.ft_left, geo)
    cr, _, _ = falls.foot_cop(run.ft_right, geo)
    on = lambda c, lo: (c <= falls.HEEL + falls.EDGE_TOL) if lo else (c >= falls.TOE - falls.EDGE_TOL)
    opposite = ds & np.isfinite(cl) & np.isfinite(cr) & ((on(cl, True) & on(cr, False)) | (on(cl, False) & on(cr, True)))
    swings = (t < SWINGS_3) & (run.mode == analyze.WALK)
    return {"relative_foot_pitch_max_rad": float(np.abs(pitch).max()) if pitch.size else None,
            "ds_opposite_edges_fraction": float(opposite.sum() / max(ds.sum(), 1)),
            "joint_error_3_swings_rad": float(np.abs(run.q - run.q_d)[swings].mean())}


def trajectory_measures(traj: Path, models, gains) -> dict:
    """From the trajectory file: the legs' difference in double support with the feet apart
    and the torque pair the DS law's position term makes of it, and the feed-forward terms'
    sizes along the walk (each sample with its own phase model, as schedule switching)."""
    from . import _core
    from .trajectory import read_csv
    cols, phase, num = read_csv(traj)
    names = [c for j, c in enumerate(cols) if j != 1]
    col = lambda p: num[:, [names.index(f"{p}_{d}") for d in ("LA", "LK", "LH", "RH", "RK", "RA")]]
    t, q, qd, qdd, q3, q4 = num[:, 0], col("q"), col("qd"), col("qdd"), col("q3"), col("q4")
    apart = (phase == "DS") & (np.abs(num[:, names.index("left_sole_x")] - num[:, names.index("right_sole_x")]) > 1e-6)
    dq = np.abs(q[:, :3] - q[:, [5, 4, 3]])[apart]     # left - right, ankle knee hip
    dqd = np.abs(qd[:, :3] - qd[:, [5, 4, 3]])[apart]
    ds = models.model("DS")
    P, KVT, D = np.asarray(ds.P), np.asarray(ds.KVT), np.asarray(ds.D)
    km1 = np.asarray(gains["DS"]["A"]["K_m1"])
    # the position term's static stiffness per drive, spring in series with the motor loop
    k_s = P * KVT * km1 / (P + KVT * km1)
    out = {"ds_apart_leg_difference_max_rad": dq.max(axis=0).tolist(),
           "ds_apart_leg_rate_difference_max_rad_s": dqd.max(axis=0).tolist(),
           "ds_position_pair_max_Nm": (k_s[:3] * dq.max(axis=0) / 2).tolist(),
           "ds_motor_damping_pair_max_Nm": (D[:3] * dqd.max(axis=0) / 2).tolist(),
           "ds_position_stiffness_A_Nm_per_rad": float(k_s[0])}
    mdl = {p: models.model(p) for p in ("DS", "LSS", "RSS")}
    parts = {"exact": "exact", "gravity": "gravity", "without motor-damping": EXACT_WITHOUT.replace("+motor-damping", ""),
             "without motor-inertia": EXACT_WITHOUT.replace("+motor-inertia", ""),
             "without inertia": EXACT_WITHOUT.replace("+inertia", "", 1)}
    v = {k: np.zeros((len(t), 6)) for k in parts}
    for i in range(len(t)):
        for k, ff in parts.items():
            v[k][i] = _core.motor_reference(mdl[phase[i]], q[i], qd[i], qdd[i], q3[i], q4[i], feedforward=ff)["v_ff"]
    size = lambda a: {"max_V": float(np.abs(a).max()), "rms_V": float(np.sqrt(np.mean(a ** 2)))}
    out["v_ff_terms"] = {"motor-damping (D thd_d)": size(v["exact"] - v["without motor-damping"]),
                         "motor-inertia (J thdd_d)": size(v["exact"] - v["without motor-inertia"]),
                         "inertia (M qdd_d)": size(v["exact"] - v["without inertia"]),
                         "gravity": size(v["gravity"]),
                         "exact - gravity": size(v["exact"] - v["gravity"])}
    sw = np.nonzero(phase[1:] != phase[:-1])[0] + 1
    jump = lambda a: float(max(np.abs(a[i] - a[i - 1]).max() for i in sw))
    out["switch_jump_max_V"] = {"exact": jump(v["exact"]), "gravity": jump(v["gravity"])}
    return out


def run_study(out: Path, jobs: int, cases=None, controllers="ABC", trajectory_measures_too=True) -> dict:
    """Runs the CASES (or those indexed by `cases`) for `controllers`; writes
    <out>/feedforward.json and feedforward.md."""
    from . import experiment
    out = Path(out)
    (out / "logs").mkdir(parents=True, exist_ok=True)
    traj = experiment.make_trajectory(out, "paper")
    models = load_models()
    todo = []
    for k, (label, ff, factors, ctrls) in enumerate(CASES):
        if cases is not None and k not in cases:
            continue
        extra = ["--gains", scaled_gains(out / f"gains_case{k:02d}.yaml", factors) if factors
                 else study_gains_path()]
        todo += [(k, c, ff, extra) for c in ctrls if c in controllers]

    def one(k, c, ff, extra):
        log = out / "logs" / f"case{k:02d}_{c}.lcmlog"
        # The paper's scheme: joint controllers alone (the CoP layer and its per-leg DS law off)
        # and schedule switching, as the walks the issue reports.
        _, _, fall = experiment._daemon(["--plant", "contact", "--controller", c, "--mode", "walk", "--trajectory",
                                         traj, "--sensor-noise", 1000, "--feedforward", ff, "--no-cop-feedback",
                                         "--switch-on", "schedule", *extra], log)
        lg = logs.read(log)
        m = analyze.metrics(lg)
        return {"case": k, "controller": c, "feedforward": ff, "log": str(log), "plant_fall": fall,
                "fall": m["fall"], "time_walked_s": m["time_walked_s"], **ds_measures(lg, models)}
    runs = experiment._parallel([lambda a=a: one(*a) for a in todo], jobs, "feedforward")
    result = {"cases": [{"label": l, "feedforward": ff, "K_m1_factors": f, "controllers": c}
                        for l, ff, f, c in CASES],
              "runs": runs,
              "trajectory": trajectory_measures(traj, models, gains_io.load(study_gains_path()))
              if trajectory_measures_too else None}
    (out / "feedforward.json").write_text(json.dumps(result, indent=1))
    (out / "feedforward.md").write_text(markdown(result))
    return result


def markdown(res: dict) -> str:
    def cell(r):
        if r is None:
            return "-"
        f = r["fall"]
        head = f"fell {f['time_s']:.2f} s" if f else "walks 10 s"
        return (f"{head}; err {r['joint_error_3_swings_rad']:.3f}, pitch {r['relative_foot_pitch_max_rad']:.3f}, "
                f"opp. {r['ds_opposite_edges_fraction']:.2f}")
    rows = []
    for k, case in enumerate(res["cases"]):
        by = {r["controller"]: r for r in res["runs"] if r["case"] == k}
        if by:
            rows.append(f"| {case['label']} | `{case['feedforward']}` | " + " | ".join(cell(by.get(c)) for c in "ABC") + " |")
    tr = res["trajectory"]
    lines = ["# Feed-forward study: the paper walk on the contact plant (coman experiment feedforward)", "",
             "Per run: where it fell or that it walked the 10 s; err: mean |q - q_d| (rad) over the first "
             "three swings (to 3.2 s); pitch: the largest pitch of one foot relative to the other in the "
             "double supports of 1.6-3.4 s (rad, 0 with both feet flat); opp.: the share of that time the "
             "two loaded feet have their CoPs on opposite edges of their soles.", "",
             "| case | feedforward | A | B | C |", "|---|---|---|---|---|", *rows, ""]
    if tr is None:
        return "\n".join(lines)
    lines += [
             "From the trajectory (double support with the feet apart, where the DS law controls the mean "
             "of the two legs):", "",
             "- largest leg difference (ankle, knee, hip): " + ", ".join(f"{x:.3f}" for x in tr["ds_apart_leg_difference_max_rad"])
             + " rad; of their rates: " + ", ".join(f"{x:.2f}" for x in tr["ds_apart_leg_rate_difference_max_rad_s"]) + " rad/s",
             f"- torque pair of the position term (controller A, {tr['ds_position_stiffness_A_Nm_per_rad']:.1f} Nm/rad per "
             "drive): " + ", ".join(f"{x:.1f}" for x in tr["ds_position_pair_max_Nm"]) + " Nm; of the motor-damping "
             "feed-forward D (qd_mean - qd_own): " + ", ".join(f"{x:.1f}" for x in tr["ds_motor_damping_pair_max_Nm"]) + " Nm",
             "- feed-forward terms along the walk (largest |V|, RMS over drives and samples): "
             + "; ".join(f"{k} {v['max_V']:.2f} V, {v['rms_V']:.2f} V" for k, v in tr["v_ff_terms"].items()),
             f"- largest jump of V_mff at a phase switch: exact {tr['switch_jump_max_V']['exact']:.2f} V, "
             f"gravity {tr['switch_jump_max_V']['gravity']:.2f} V", ""]
    return "\n".join(lines)
