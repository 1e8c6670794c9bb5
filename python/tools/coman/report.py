"""One Markdown (and HTML) report of an experiment folder: our Tables 4 and 6-10 beside the
paper's, plots of the figures the experiments reproduce, the improvement of controller B
over A and over C per joint, and where and why the numbers differ."""
from __future__ import annotations

import html
import json
import sys
import time
from pathlib import Path

import numpy as np

from . import DRIVES, analyze, check, gains_io, load_models, logs, paper, report_animations
from .bandwidth import bandwidths
from .cli_types import existing_dir
from .errors import InputError

HELP = "write the Markdown/HTML report of an experiment folder (coman experiment ... --out DIR)"


def add_arguments(p):
    p.add_argument("folder", type=existing_dir, help="an experiment folder holding runs.json and logs/")


# The keys of each run the report reads (coman experiment writes them).
RUN_KEYS = {"step": ("log", "plant", "controller", "metrics"),
            "push": ("log", "plant", "controller", "force_N", "push_duration_s"),
            "walk": ("log", "plant", "controller", "metrics")}


def read_runs(folder: Path) -> list:
    """The runs of an experiment folder's runs.json; InputError naming the file and the run
    when it is not what `coman experiment` writes."""
    path = Path(folder) / "runs.json"
    try:
        runs = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise InputError(f"{path}: not valid JSON ({e})") from None
    if not isinstance(runs, list):
        raise InputError(f"{path}: expected a list of runs (as coman experiment writes), "
                         f"got {type(runs).__name__}")
    for i, r in enumerate(runs):
        kind = r.get("experiment") if isinstance(r, dict) else None
        if not isinstance(kind, str) or kind not in RUN_KEYS:
            raise InputError(f"{path}: run {i}: expected an object with experiment step, push "
                             "or walk")
        missing = [k for k in RUN_KEYS[kind] if k not in r]
        if missing:
            raise InputError(f"{path}: run {i} ({kind}): missing {', '.join(missing)}")
    return runs


def run(args) -> int:
    folder = Path(args.folder)
    try:
        runs = read_runs(folder)
    except FileNotFoundError:
        print(f"coman report: {folder / 'runs.json'}: not found (run coman experiment first)", file=sys.stderr)
        return 2
    write_report(folder, runs)
    print(f"report: {folder / 'report.md'}")
    return 0


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _table(header, rows):
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def _pct(better, worse):
    return 100.0 * (worse - better) / worse if worse else float("nan")


def _num(x):
    """A metric from runs.json: null (an undefined number, strict JSON) reads as NaN."""
    return float("nan") if x is None else x


def _completeness(runs: list) -> list:
    """The report's section on how complete the logs behind it are (analyze's warnings)."""
    rows, missing = [], 0
    for r in runs:
        m = r.get("metrics", {})
        g = m.get("log_gaps") or {}
        missing += g.get("missing_ticks", 0)
        for w in analyze.completeness_warnings(m):
            rows.append([Path(r["log"]).name, w])
    md = ["## Log completeness", ""]
    if not rows:
        md += [f"Every log is complete: {len(runs)} runs, no tick missing, nothing dropped or left "
               "unwritten by the daemon (`coman analyze` checks the sequence numbers of every tick's "
               "records and the daemon's own counts).", ""]
    else:
        md += [f"{len(rows)} warnings, {missing} ticks missing in all; the numbers above use the ticks "
               "present.", "", _table(["log", "warning"], rows), ""]
    return md


def write_report(folder: Path, runs: list) -> None:
    folder = Path(folder)
    if any(r.get("log") is None for r in runs):
        raise InputError(f"{folder / 'runs.json'}: the logs were not kept (coman experiment --logs none) "
                         "and the report's figures need them; run the experiment with --logs full or "
                         "compressed")
    figs = folder / "figures"
    figs.mkdir(exist_ok=True)
    plt = _plt()
    md = [f"# COMAN controllers on the simulated robot: report",
          "", f"Generated {time.strftime('%Y-%m-%d %H:%M')} by `coman report` from `{folder}` "
          f"({len(runs)} daemon runs, every number below computed from their LCM logs).", ""]
    models = load_models()
    gains = gains_io.load()
    md += _table4_section(models, gains)
    md += _bandwidth_sections(figs, models, gains)
    md += _step_sections(figs, plt, runs)
    md += _push_section(figs, plt, runs)
    md += _walk_sections(folder, figs, plt, runs)
    md += _completeness(runs)
    md += _differences_section()
    text = "\n".join(md)
    (folder / "report.md").write_text(text)
    (folder / "report.html").write_text(_html(text))


def _table4_section(models, gains) -> list:
    md = []
    # Table 4.
    crit = check.criteria(models, gains)
    md += ["## Table 4: stability criteria", "",
           _table(["model", "alpha (ours)", "alpha (paper)", "lambda_min(T) (ours)", "(paper)",
                   "lambda_min(gamma) (ours)", "(paper)", "lambda_min(gamma_LQR) (ours)", "(paper)"],
                  [[ph, f"{c['alpha']:.4f}", f"{c['paper']['alpha']:.4f}", f"{c['lambda_min_T']:.4f}",
                    f"{c['paper']['lambda_min_T']:.4f}", f"{c['lambda_min_gamma']:.4f}",
                    f"{c['paper']['lambda_min_gamma']:.4f}", f"{c['lambda_min_gamma_lqr']:.4g}",
                    f"{c['paper']['lambda_min_gamma_lqr']:.4g}"] for ph, c in crit.items()]),
           "", "alpha_SS differs by 2.4x: see docs/model.md; gamma depends on the motor damping "
           "D (25.52 Nm s/rad here vs the paper's printed 0.1387), docs/controllers.md.", ""]
    return md


def _bandwidth_sections(figs, models, gains) -> list:
    md = []
    # Tables 6-8.
    bw = bandwidths(models, gains)
    for ctrl, r in bw.items():
        cells = [(o, p) for v in r["phases"].values() for o, p in zip(v["ours"], v["paper"])]
        within = sum(abs(o / p - 1) <= 0.15 for o, p in cells)
        md += [f"## {r['paper_table']}: controller {ctrl} link-side bandwidths (Hz), ours / paper", "",
               _table(["phase", *DRIVES],
                      [[ph] + [f"{o:.2f} / {p:.2f}" + ("" if abs(o / p - 1) <= 0.15 else " (*)")
                               for o, p in zip(v["ours"], v["paper"])]
                       for ph, v in r["phases"].items()]), "",
               f"{within} of {len(cells)} entries within 15 % of the paper; (*) marks the others "
               "(`coman tune` names the joints the 24 V limit caps; docs/controllers.md).", ""]
    from .bandwidth import bode_plot
    bode_plot(models, gains, figs / "bode.png")
    md += ["![bode](figures/bode.png)", "",
           "*Bode plot.* The paper shows no Bode plot, only the bandwidths of Tables 6-8. Ours: every "
           "joint's closed loop q_d,i -> q_i of the linearised model at the stance, for A (solid), B "
           "(dashed) and C (dotted), one colour per joint; the -3 dB line gives the tables above.", ""]
    return md


def _step_sections(figs, plt, runs) -> list:
    md = []
    # Step (Fig. 2), on each plant it ran on.
    steps = sorted([r for r in runs if r["experiment"] == "step"], key=lambda r: r["plant"] != "reduced")
    for r in steps:
        lg = logs.read(r["log"])
        plant = r["plant"]
        fall = _fall(r)
        fig, ax = plt.subplots(figsize=(7, 3.5))
        for i, name in ((0, "ankle"), (1, "knee"), (2, "hip")):
            ax.plot(lg.t - lg.t[0], lg.q[:, i], label=f"{name} q")
            ax.plot(lg.t - lg.t[0], lg.q_d[:, i], "k:", lw=0.8)
        if fall:
            _mark_fall(ax, fall["time_s"] - lg.t[0], "fell")
        ax.set_xlabel("t (s)"); ax.set_ylabel("rad"); ax.legend()
        ax.set_title(f"0.3 rad steps, DS, controller A, {plant} plant")
        fig.tight_layout(); fig.savefig(figs / f"fig2_step_{plant}.png", dpi=100); plt.close(fig)
        m = r["metrics"]
        md += [f"## Fig. 2: 0.3 rad set-point steps in double support (controller A, {plant} plant)", "",
               f"![step](figures/fig2_step_{plant}.png)", "",
               f"Peak |V| {m['voltage']['peak_V']:.2f} V (saturation {100 * m['voltage']['saturated_fraction']:.1f} % "
               f"of ticks). "
               + (f"**The robot fell** at {fall['time_s']:.3f} s: {fall['cause_text']} (the step leans the "
                  "upper body 0.3 rad forward, and nothing steers the CoP on the free feet)."
                  if fall else
                  "The simulated response oscillates less than the paper's Fig. 2: our motor "
                  "damping D includes the back-EMF (25.5 Nm s/rad)."), ""]
    return md


def _push_section(figs, plt, runs) -> list:
    md = []
    # Push (Fig. 5).
    pushes = [r for r in runs if r["experiment"] == "push"]
    if pushes:
        fig, ax = plt.subplots(figsize=(7, 3.5))
        figm, axm = plt.subplots(figsize=(7, 3.5))
        tables = {}
        for r in sorted(pushes, key=lambda r: (r.get("series", "forces"), r["plant"], r["force_N"])):
            lg = logs.read(r["log"])
            start = r.get("push_start_s", 1.0)
            pm = analyze.push_metrics(lg, start, r["push_duration_s"])
            v0 = r.get("v0_target_m_s")
            tables.setdefault((r.get("series", "forces"), r["plant"]), []).append(
                [f"{r['force_N']:g}", f"{r['push_duration_s']:.2f}", "" if v0 is None else f"{v0:.2f}",
                 f"{pm['peak_com_speed_m_s']:.2f}", f"{1e3 * pm['cop_excursion_m']:.1f}",
                 (f"fell at {_fall(r)['time_s']:.2f} s" if _fall(r) else "fell") if pm["fell"]
                 else ("no valid CoP to settle on" if pm["recovery_s"] is None else f"{pm['recovery_s']:.2f}")
                 + (" after a step" if pm["stepped"] else "")])
            if r.get("series", "forces") in ("forces", "multiple"):
                t = lg.t - lg.t[0]
                cop = np.where(lg.cop_valid, lg.cop_x, np.nan)
                if r.get("series", "forces") == "forces":
                    ax.plot(t, 1e3 * (cop - pm["rest_cop_x"]), label=f"{r['force_N']:g} N")
                else:
                    axm.plot(t, 1e3 * (cop - pm["rest_cop_x"]), label=f"{r['plant']} plant")
                    if _fall(r):
                        _mark_fall(axm, _fall(r)["time_s"] - lg.t[0], f"{r['plant']} fell")
        ax.set_xlabel("t (s)"); ax.set_ylabel("CoP - rest (mm)"); ax.legend()
        ax.set_title("rear pushes, controller A, contact plant")
        fig.tight_layout(); fig.savefig(figs / "fig5_push_cop.png", dpi=100); plt.close(fig)
        multi = [r for r in pushes if r.get("series") == "multiple"]
        if multi:
            for t0 in multi[0].get("push_starts_s", []):
                axm.axvspan(t0, t0 + multi[0].get("single_push_duration_s", 0.2), color="0.85")
            axm.set_xlabel("t (s)"); axm.set_ylabel("CoP - rest (mm)"); axm.legend()
            axm.set_title(f"{len(multi[0].get('push_starts_s', []))} rear pushes of {multi[0]['force_N']:g} N in a row, "
                          "controller A")
            figm.tight_layout(); figm.savefig(figs / "fig5_multiple_push_cop.png", dpi=100)
        plt.close(figm)
        head = ["force N", "duration s", "target CoM speed m/s", "peak CoM speed m/s", "CoP excursion mm",
                "recovery s"]
        md += ["## Fig. 5: rear pushes on the standing robot (controller A)", "",
               "The paper: pushes of 5-25 N giving initial CoM speeds of about 0.2-0.6 m/s, withstood. "
               "Its forces (hand pushes of 0.2 s) give smaller speeds here; shoves sized for its speeds "
               "need larger forces, and on the contact plant (feet free to tip, 0.09 m of sole ahead of "
               "the ankle) the faster ones tip the robot over its toes: an ankle strategy cannot stop a "
               "CoM beyond the capture-point bound, so the robot steps (cop_feedback.recovery_step; "
               "\"after a step\": the CoP settled in the new stance; docs/experiments.md).", ""]
        for (series, plant), rows in sorted(tables.items()):
            what = {"forces": "the paper's forces", "speeds": "shoves sized for the paper's CoM speeds",
                    "multiple": "several pushes in a row (Fig. 5 below; duration: first push to the end "
                                "of the last, recovery after the last)"}.get(series, series)
            md += [f"{what}, {plant} plant:", "", _table(head, rows), ""]
        md += ["![push](figures/fig5_push_cop.png)", "",
               "*Fig. 5 (above).* The paper: the CoP of the robot under one rear push. Ours: the CoP "
               "(from the FT sensors) about its rest position under the paper's forces, contact plant.", ""]
        if multi:
            md += ["![multiple pushes](figures/fig5_multiple_push_cop.png)", "",
                   "*Fig. 5 (below).* The paper: the CoP under several disturbances in a row. Ours: "
                   f"{len(multi[0].get('push_starts_s', []))} rear pushes of {multi[0]['force_N']:g} N, "
                   f"{multi[0].get('single_push_duration_s', 0.2):g} s each, at "
                   + ", ".join(f"{t:g}" for t in multi[0].get("push_starts_s", [])) + " s (grey), both plants.", ""]
    return md


def _walk_sections(folder, figs, plt, runs) -> list:
    md = []
    # Walk (Tables 9, 10): one section per plant and feed-forward variant.
    from . import report_jump_free as jf
    jump_free = [r for r in runs if r["experiment"] == "walk" and jf.is_jump_free(r)]
    walks = [r for r in runs if r["experiment"] == "walk" and not _layer_off(r) and not jf.is_jump_free(r)]
    groups = sorted({(r["plant"], r.get("feedforward", "exact")) for r in walks})
    for plant, ff in groups:
        ws = [r for r in walks if r["plant"] == plant and r.get("feedforward", "exact") == ff]
        md += _walk_section(figs, plt, plant, ff, ws, several=len({g[1] for g in groups}) > 1)
    md += _layer_off_sections(figs, plt, [r for r in runs if r["experiment"] == "walk" and _layer_off(r)])
    md += _feedforward_comparison(walks)
    for plant, ff in sorted({(r["plant"], r.get("feedforward", "exact")) for r in jump_free}):
        # every switch of the jump-free set in switches_<plant>_jump_free.md
        sel = [r for r in jump_free if r["plant"] == plant and r.get("feedforward", "exact") == ff]
        _switching_section(folder, plant, ff, f"_{jf.JUMP_FREE_SET}", sel, sorted({r["controller"] for r in sel}))
    md += jf.section(walks, jump_free)
    from . import campaign_analysis   # a campaign run into <folder>/campaign (scripts/run --full)
    md += campaign_analysis.report_section(folder, figs)
    md += report_animations.section(folder, walks)
    return md


def _differences_section() -> list:
    md = []
    md += ["## Where and why the numbers differ", "",
           "- The paper's numbers come from COMAN itself (walking, Tables 9-10) and from its own "
           "simulations (Tables 4, 6-8); ours come from the simulated robot of `cpp/sim` with the "
           "actuator values of the public COMAN simulators, which the paper does not print.",
           "- Motor damping: we use D = 25.52 Nm s/rad (it carries the back-EMF); the paper's Table 3 "
           "prints 0.1387, which is the motor inertia J. This changes gamma, the bandwidths and how "
           "much bandwidth 24 V buys (docs/controllers.md).",
           "- Gains: the paper prints none. A and C are set so the stability theorems hold against our "
           "alpha; B comes from `coman tune` (docs/controllers.md).",
           "- The walking trajectory follows `coman trajectory` (docs/trajectory.md); the paper's gait "
           "numbers do not close (docs/parameters.md).",
           "- Unless a section says otherwise every controller here gets the exact tracking "
           "feed-forward of eqs. (C1)-(C2) (`feedforward: exact`; `gravity` is the paper's Fig. 7 G_ff "
           "loop, `none` no feed-forward) computed on "
           "the same model the simulator integrates, so the feedback laws differ less than on the "
           "robot, where model error leaves more for the feedback to do; B's bandwidths are "
           "voltage-limited (docs/controllers.md), and A's K_m1 is set by the stability condition "
           "against our alpha, so B's margin over A is not built into the gains as in the paper.",
           "- X-CoM is computed from the link positions relative to the planned footholds, as the "
           "paper's Fig. 10 is; foot slip on the contact plant is therefore not in it.",
           "- Walking runs on both plants (`--plants`, default reduced and contact; a section each "
           "above). The reduced plant's DS model keeps the feet together: between steps it carries "
           "the swing leg's angles as offsets frozen through DS, with the dynamics of equal legs "
           "(docs/sim.md); the contact plant has two feet on compliant contacts "
           "(docs/experiments.md).", ""]
    return md


def _fall(r: dict):
    """The fall analyze found in a run (None when it walked to the end)."""
    return (r.get("metrics") or {}).get("fall")


def _mark_fall(ax, t_rel: float, label: str) -> None:
    """A fall on a time plot: a dashed line and its label."""
    ax.axvline(t_rel, color="r", ls="--", lw=0.8)
    ax.annotate(label, (t_rel, 1.0), xycoords=("data", "axes fraction"), color="r", fontsize=7,
                rotation=90, va="top", ha="right")


def _outcome(r: dict) -> list:
    """Runs-table cells: outcome, time walked, distance walked."""
    m, f = r["metrics"], _fall(r)
    tw = m.get("time_walked_s")
    dw = m.get("distance_walked_m")
    cells = [f"{tw:.2f}" if tw is not None else "-", f"{dw:.3f}" if dw is not None else "-"]
    if not f:
        return ["walked to the end"] + cells
    truth = r.get("plant_fall")
    t = f" (plant: {truth['time_s']:.3f} s)" if truth else ""
    return [f"**fell** at {f['time_s']:.3f} s{t}, {f['step']}; {f['cause']}: {f['cause_text']}"] + cells


def _layer_off(r: dict) -> bool:
    """A walk with the CoP / ZMP feedback layer off (`--no-cop-feedback`): the paper's
    joint tracking alone."""
    return "--no-cop-feedback" in r.get("daemon_options", [])


def _layer_off_sections(figs, plt, ws) -> list:
    """Issue 11: with the layer off the report still shows the joint-tracking-only runs and
    where they fall (a section per plant, the same tables and figures, falls marked)."""
    md = []
    for plant in sorted({r["plant"] for r in ws}):
        for ff in sorted({r.get("feedforward", "exact") for r in ws if r["plant"] == plant}):
            sel = [r for r in ws if r["plant"] == plant and r.get("feedforward", "exact") == ff]
            md += _walk_section(figs, plt, plant, ff, sel, several=False, variant="no_cop")
    return md


def _walk_section(figs, plt, plant, ff, ws, several, variant="") -> list:
    """Tables 9 and 10 over the runs that walked to the end (fallen runs listed, not
    averaged, with the count each average covers) and the walking figures, falls marked.
    variant "no_cop": the runs with the CoP feedback layer off (own figure names)."""
    ctrls = sorted({r["controller"] for r in ws})
    tag = (f"_{ff.replace('+', '-')}" if several else "") + (f"_{variant}" if variant else "")
    agg = {}
    for c in ctrls:
        all_c = [r for r in ws if r["controller"] == c]
        ms = [r["metrics"] for r in all_c if not _fall(r)]
        mean = lambda f: float(np.mean([f(m) for m in ms])) if ms else float("nan")
        agg[c] = {"n": len(ms), "of": len(all_c),
                  "joint": {j: mean(lambda m: m["joint_error_rad"][j]) for j in ("ankle", "knee", "hip")},
                  "xcom": {k: mean(lambda m: m["xcom_error_mm"][k])
                           for k in ("mean", "final", "gradient_mm_per_s", "final_over_travel_pct")},
                  "vpeak": float(np.max([r["metrics"]["voltage"]["peak_V"] for r in all_c])),
                  "jump": float(np.max([r["metrics"]["switches"]["max_voltage_jump_V"] for r in all_c])),
                  "applied": float(np.max([r["metrics"]["switches"]["max_applied_jump_V"] for r in all_c])),
                  "switches": int(np.median([r["metrics"]["switches"]["count"] for r in all_c])),
                  # what each average covers: the walking time and distance of the runs in it
                  "time_s": float(sum(_num(m.get("time_walked_s")) for m in ms)),
                  "distance_m": float(sum(_num(m.get("distance_walked_m")) for m in ms))}
    cell = lambda c, v, fmt, ref: (f"{v:{fmt}} / {ref}" if agg[c]["n"] else f"- / {ref}")
    head = [f"{c} ({agg[c]['n']} of {agg[c]['of']} runs)" for c in ctrls]
    fallen = [r for r in ws if _fall(r)]
    layer = (", CoP feedback layer off (`--no-cop-feedback`: the paper's joint tracking alone)"
             if variant == "no_cop" else "")
    md = [f"## Walking on the {plant} plant{layer} ({ws[0].get('preset', '?')} trajectory, feed-forward {ff}, "
          f"{max(a['of'] for a in agg.values())} trials per controller, seeded sensor noise)", "",
          "### Runs", "",
          f"{len(ws) - len(fallen)} of {len(ws)} runs walked to the end"
          + (f"; {len(fallen)} fell (time and distance walked up to the fall; the fall's time, step "
             "and cause from `coman analyze`, the plant's own fall time beside it)" if fallen else "") + ".", "",
          _table(["controller", "trial", "outcome", "time walked (s)", "distance walked (m)"],
                 [[r["controller"], r.get("trial", "-"), *_outcome(r)]
                  for r in sorted(ws, key=lambda r: (r["controller"], r.get("trial", 0)))]), "",
          "### Table 9: average joint tracking error (rad), ours / paper", "",
          "Averages over the runs that walked to the end (the count in each column head); fallen runs "
          "are left out.", "",
          _table(["joint"] + head, [[j] + [cell(c, agg[c]["joint"][j], ".4f", f"{paper.TABLE9[c][j]:.4f}")
                                         for c in ctrls] for j in ("ankle", "knee", "hip")]), "",
          "Coverage of each average (the runs in it, their walking time and distance summed): "
          + "; ".join(f"{c}: {agg[c]['n']} runs, {agg[c]['time_s']:.1f} s, {agg[c]['distance_m']:.2f} m"
                      for c in ctrls) + ". Table 10 covers the same runs.", "",
          "### Table 10: X-CoM tracking error (mm), ours / paper", "",
          _table(["", *head], [
              ["mean"] + [cell(c, agg[c]["xcom"]["mean"], ".1f", paper.TABLE10[c]["mean"]) for c in ctrls],
              ["final"] + [cell(c, agg[c]["xcom"]["final"], ".1f", paper.TABLE10[c]["final"]) for c in ctrls],
              ["gradient (mm/s)"] + [cell(c, agg[c]["xcom"]["gradient_mm_per_s"], ".2f", paper.TABLE10[c]["gradient"])
                                     for c in ctrls],
              ["final / travel (%)"] + [f"{agg[c]['xcom']['final_over_travel_pct']:.2f}" if agg[c]["n"] else "-"
                                        for c in ctrls]]), ""]
    if "B" in agg and agg["B"]["n"]:
        rows = []
        others = [o for o in paper.B_IMPROVEMENT_PCT if o in agg and agg[o]["n"]]
        for j in ("ankle", "knee", "hip"):
            rows.append([j] + [f"{_pct(agg['B']['joint'][j], agg[o]['joint'][j]):.1f} % / "
                               f"{paper.B_IMPROVEMENT_PCT[o][j]} %" for o in others])
        if others:
            md += ["### Improvement of B's joint error, ours / paper", "",
                   _table(["joint"] + [f"B over {o}" for o in others], rows), ""]
        if "A" in others:
            better = [j for j in ("ankle", "knee", "hip") if agg["B"]["joint"][j] < agg["A"]["joint"][j]]
            worse = [j for j in ("ankle", "knee", "hip") if j not in better]
            if not better:
                sentence = "In these runs B's error is above A's at every joint"
            elif not worse:
                sentence = "In these runs B's error is below A's at every joint"
            else:
                sentence = (f"In these runs B's error is below A's at the {' and '.join(better)} "
                            f"and above it at the {' and '.join(worse)}")
            md += [sentence + f" (the paper: below at every joint; B over {agg['B']['n']} runs, "
                   f"A over {agg['A']['n']}).", ""]
    md += [f"Peak |V| over all runs: " + ", ".join(f"{c} {agg[c]['vpeak']:.2f} V" for c in ctrls) + ".", ""]
    md += _switching_section(figs.parent, plant, ff, tag, ws, ctrls)
    # Figures: the first trial per controller; a fall is a dashed red line.
    fig, axs = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    fig2, ax2 = plt.subplots(figsize=(8, 3.5))
    fig3, ax3 = plt.subplots(figsize=(8, 3.5))
    fig4, ax4 = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    fig5, ax5 = plt.subplots(figsize=(8, 3.5))
    first = {c: next(r for r in ws if r["controller"] == c) for c in ctrls}
    trial_logs = {c: logs.read(first[c]["log"]) for c in ctrls}
    for c in ctrls:
        lg = trial_logs[c]
        sel = lg.mode == analyze.WALK
        t = lg.t[sel] - lg.t[sel][0]
        for k, j in enumerate((5, 4, 3)):   # right leg: ankle, knee, hip
            axs[k].plot(t, lg.q[sel, j], label=f"{c}")
        ax3.plot(t, lg.volts[sel, 5], label=f"{c} RA")
        ax4[1].plot(t, lg.com_z[sel], label=c)
        if c == ctrls[0]:
            ax4[0].plot(t, lg.com_x_d[sel], "k:", label="desired")
        ax4[0].plot(t, lg.com_x[sel], label=c)
        f = _fall(first[c])
        if f and f["walk_time_s"] is not None:
            for ax in (*axs, ax2, ax3, *ax4):
                _mark_fall(ax, f["walk_time_s"], f"{c} fell")
    for c in ctrls:       # Fig. 14: |X-CoM error| averaged over the runs that walked to the end
        okr = [r for r in ws if r["controller"] == c and not _fall(r)]
        curves = []
        for r in okr:
            lg = trial_logs[c] if r is first[c] else logs.read(r["log"])
            sel = lg.mode == analyze.WALK
            curves.append((lg.t[sel] - lg.t[sel][0], 1e3 * np.abs(lg.com_x[sel] - lg.com_x_d[sel])))
        if curves:
            tt = min(curves, key=lambda x: x[0][-1])[0]
            mean = np.mean([np.interp(tt, t, e) for t, e in curves], axis=0)
            ax2.plot(tt, mean, label=f"{c} (mean of {len(curves)})")
    c0 = ws[0]["controller"]
    lg0 = trial_logs[c0]; sel0 = lg0.mode == analyze.WALK; t0 = lg0.t[sel0] - lg0.t[sel0][0]
    ax5.plot(t0, lg0.ft_right[sel0, 2], label="fz")
    ax5.plot(t0, lg0.ft_right[sel0, 0], label="fx")
    if _fall(first[c0]) and _fall(first[c0])["walk_time_s"] is not None:
        _mark_fall(ax5, _fall(first[c0])["walk_time_s"], f"{c0} fell")
    ax5.set_xlabel("t (s)"); ax5.set_ylabel("N"); ax5.legend()
    ax5.set_title(f"Fig. 11: right-foot force/torque sensor, controller {c0}, {plant} plant")
    fig5.tight_layout(); fig5.savefig(figs / f"fig11_grf_{plant}{tag}.png", dpi=100)
    ax4[0].set_ylabel("X-CoM (m)"); ax4[1].set_ylabel("CoM height (m)"); ax4[1].set_xlabel("t (s)")
    ax4[0].legend(ncol=4); ax4[0].set_title(f"Fig. 10: X-CoM and CoM height during walking, {plant} plant")
    fig4.tight_layout(); fig4.savefig(figs / f"fig10_com_{plant}{tag}.png", dpi=100)
    for k, (j, name) in enumerate(((5, "ankle"), (4, "knee"), (3, "hip"))):
        axs[k].plot(t0, lg0.q_d[sel0, j], "k:", label="desired"); axs[k].set_ylabel(f"{name} (rad)")
    axs[0].legend(ncol=4); axs[-1].set_xlabel("t (s)")
    fig.suptitle(f"Figs. 9/15: right-leg joint tracking, {plant} plant"); fig.tight_layout()
    fig.savefig(figs / f"fig9_joints_{plant}{tag}.png", dpi=100)
    ax2.set_xlabel("t (s)"); ax2.set_ylabel("mean |X-CoM error| (mm)"); ax2.legend()
    ax2.set_title(f"Fig. 14: X-CoM error, {plant} plant"); fig2.tight_layout()
    fig2.savefig(figs / f"fig14_xcom_{plant}{tag}.png", dpi=100)
    ax3.set_xlabel("t (s)"); ax3.set_ylabel("V"); ax3.legend(); ax3.set_title(f"Fig. 12: right-ankle voltage, {plant} plant")
    fig3.tight_layout(); fig3.savefig(figs / f"fig12_volts_{plant}{tag}.png", dpi=100)
    for f in (fig, fig2, fig3, fig4, fig5):
        plt.close(f)
    note = ["The figures show the first trial of each controller; a dashed red line marks where it fell.", ""] \
        if any(_fall(first[c]) for c in ctrls) else []
    first_trials = ", ".join(f"{c} trial {first[c].get('trial', 0)}" for c in ctrls)
    spikes = (" On the reduced plant the error spikes at every double support, the same for A, B "
              "and C: its DS model carries both legs as one, and the CoM taken from both legs' "
              "measured angles jumps where the frozen swing-leg offsets enter (docs/sim.md); these "
              "spikes are not the paper's growing cumulative error." if plant == "reduced" else "")
    return md + note + [
        f"![joints](figures/fig9_joints_{plant}{tag}.png)", "",
        "*Figs. 9/15.* The paper: ankle, knee and hip tracking on the robot, Fig. 9 with controller A, "
        f"Fig. 15 with A, B and C. Ours: the right leg's joints, {first_trials}, desired dotted.", "",
        f"![xcom](figures/fig14_xcom_{plant}{tag}.png)", "",
        "*Fig. 14.* The paper: the absolute X-CoM error averaged over its ten trials per controller, "
        "growing along the walk (Table 10's gradient). Ours: |X-CoM error| averaged over the runs "
        "that walked to the end (the count in the legend; a fallen run's curve is not in the "
        "average)." + spikes, "",
        f"![volts](figures/fig12_volts_{plant}{tag}.png)", "",
        "*Fig. 12.* The paper: the joints' control voltages with controller A, within 24 V. Ours: the "
        f"right ankle's drive voltage, {first_trials}.", "",
        f"![com](figures/fig10_com_{plant}{tag}.png)", "",
        "*Fig. 10.* The paper: the Cartesian X and Y CoM positions on the robot. Ours: X-CoM (desired "
        "dotted) and the CoM height, from the measured link positions. *Fig. 13* (the paper's lateral "
        "Y-CoM of A, B and C) is dropped: the models and plants here are sagittal (planar), so there "
        "is no lateral CoM to show.", "",
        f"![grf](figures/fig11_grf_{plant}{tag}.png)", "",
        f"*Fig. 11.* The paper: the right foot's GRFs on the robot, rectangular segments per phase. "
        f"Ours: the right foot's FT sensor (fz, fx), controller {c0}.", ""]


STICTION_BAND_V = (0.8, 1.2)    # the paper's switching band (section 5.2)


def _switching_section(folder, plant, ff, tag, ws, ctrls) -> list:
    """Every switch's raw controller jump beside the paper's 0.8-1.2 V stiction band, the step
    applied to the motors, and each eq. (27) violation with its time and margin: a summary
    here, every switch of every run in switches_<plant><tag>.md."""
    lo, hi = STICTION_BAND_V
    rows, detail, viol = [], [], []
    for c in ctrls:
        rs = [r for r in ws if r["controller"] == c]
        raw = np.concatenate([np.asarray(r["metrics"]["switches"]["jumps_V"], float) for r in rs] or [np.zeros(0)])
        app = np.concatenate([np.asarray(r["metrics"]["switches"]["applied_jumps_V"], float) for r in rs]
                             or [np.zeros(0)])
        v = [(r, x) for r in rs for x in r["metrics"]["switches"].get("violations", [])]
        viol += v
        bump = sorted({r.get("bumpless", "on") for r in rs})
        if raw.size:
            rows.append([c, "/".join(bump), raw.size, f"{raw.min():.2f} / {np.median(raw):.2f} / {raw.max():.2f}",
                         f"{int(((raw >= lo) & (raw <= hi)).sum())} / {int((raw < lo).sum())} / {int((raw > hi).sum())}",
                         f"{app.max():.2f}", len(v), f"{min(x['margin'] for _, x in v):.3g}" if v else "-"])
        for r in sorted(rs, key=lambda r: r.get("trial", 0)):
            sw = r["metrics"]["switches"]
            t0 = sw.get("walk_t0_s", 0.0)
            for k, (t, j, a) in enumerate(zip(sw["times_s"], sw["jumps_V"], sw["applied_jumps_V"])):
                mg = sw.get("margins", [float("nan")] * len(sw["jumps_V"]))[k]
                band = "inside" if lo <= j <= hi else ("below" if j < lo else "above")
                detail.append([c, r.get("trial", "-"), k + 1, f"{t - t0:.3f}",
                               f"{j:.3f}", band, f"{a:.3f}", f"{mg:.3g}", "**violated**" if mg < 0 else ""])
    name = f"switches_{plant}{tag}.md"
    (Path(folder) / name).write_text("\n".join([
        f"# Every phase switch, {plant} plant, feed-forward {ff}", "",
        "Time: of the switch tick from the walk's start (s). Raw jump: the largest |dV| over the drives "
        "between the two controllers on the same state (the daemon's record). Applied: the largest "
        "|dV| that reached the motors at that tick. Margin: eq. (27) with the switch's actual t_s.", "",
        _table(["controller", "trial", "switch", "time s", "raw jump V", f"vs {lo}-{hi} V", "applied V",
                "eq. (27) margin", ""], detail), ""]))
    md = ["### Switching (eqs. 24-27, section 5.2)", "",
          f"The paper kept the raw controller jump at every switch inside the {lo}-{hi} V stiction band by "
          "its choice of gains, with no bumpless transfer. Ours, over every switch of every run "
          f"(every switch listed in [{name}]({name})); bumpless: the daemon's decaying offset "
          "(`walk.bumpless_transfer`, off in these comparison runs unless said):", "",
          _table(["controller", "bumpless", "switches", "raw jump V min / median / max",
                  f"inside / below / above {lo}-{hi} V", "largest applied step V", "eq. (27) violations",
                  "worst margin"], rows), ""]
    if viol:
        md += [f"{len(viol)} switches violated the switching condition of eq. (27) (margin < 0):", "",
               _table(["controller", "trial", "walk time s", "margin", "into phase"],
                      [[r["controller"], r.get("trial", "-"), f"{x['time_s']:.3f}", f"{x['margin']:.3g}",
                        {0: "DS", 1: "LSS", 2: "RSS"}.get(x["to_phase"], x["to_phase"])] for r, x in viol]), ""]
    else:
        md += ["No switch violated the switching condition of eq. (27).", ""]
    return md


def _feedforward_comparison(walks) -> list:
    """Where more than one feed-forward variant walked a plant: per variant and controller,
    the runs that reached the end, the mean fall time of the others and the joint error."""
    out = []
    for plant in sorted({r["plant"] for r in walks}):
        ws = [r for r in walks if r["plant"] == plant]
        ffs = sorted({r.get("feedforward", "exact") for r in ws})
        if len(ffs) < 2:
            continue
        ctrls = sorted({r["controller"] for r in ws})
        rows = []
        for ff in ffs:
            row = [ff]
            for c in ctrls:
                rs = [r for r in ws if r.get("feedforward", "exact") == ff and r["controller"] == c]
                ok = [r for r in rs if not _fall(r)]
                fell = [_fall(r)["time_s"] for r in rs if _fall(r)]
                err = (np.mean([np.mean(list(r["metrics"]["joint_error_rad"].values())) for r in ok])
                       if ok else None)
                row.append(f"{len(ok)}/{len(rs)}" + (f", fell at {np.mean(fell):.2f} s" if fell else "")
                           + (f", error {err:.4f} rad" if err is not None else ""))
            rows.append(row)
        out += [f"## Feed-forward variants on the {plant} plant", "",
                "Runs that walked to the end of each variant (coman experiment walk --feedforward), the "
                "mean time of the falls and the mean joint error (ankle, knee, hip) of the runs that "
                "walked; docs/experiments.md says why the exact feed-forward falls.", "",
                _table(["feed-forward", *ctrls], rows), ""]
    return out


def _inline(text: str) -> str:
    """Escaped text with the Markdown inline markup the report uses: `code` and **bold**."""
    import re
    t = html.escape(text)
    t = re.sub(r"`([^`]+)`", r"<code>\1</code>", t)
    return re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", t)


def _html(md: str) -> str:
    """A plain HTML rendering of the report (tables, headings, images, lists, inline code)."""
    out, in_table, in_list = ["<!doctype html><meta charset='utf-8'><title>COMAN report</title>",
                              "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}"
                              "table{border-collapse:collapse}td,th{border:1px solid #999;padding:2px 6px}</style>"], False, False
    for line in md.splitlines():
        if line.startswith("|"):
            cells = [_inline(c.strip()) for c in line.strip("|").split("|")]
            if set("".join(cells)) <= set("-"):
                continue
            if not in_table:
                out.append("<table>")
                in_table = True
                out.append("<tr>" + "".join(f"<th>{c}</th>" for c in cells) + "</tr>")
            else:
                out.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
            continue
        if in_table:
            out.append("</table>")
            in_table = False
        if line.startswith("- "):
            if not in_list:
                out.append("<ul>")
                in_list = True
            out.append(f"<li>{_inline(line[2:])}</li>")
            continue
        if in_list:
            out.append("</ul>")
            in_list = False
        if line.startswith("#"):
            level = len(line) - len(line.lstrip("#"))
            out.append(f"<h{level}>{_inline(line.lstrip('#').strip())}</h{level}>")
        elif line.startswith("!["):
            src = line[line.index("(") + 1:line.rindex(")")]
            out.append(f"<img src='{html.escape(src)}' style='max-width:100%'>")
        elif line.strip():
            out.append(f"<p>{_inline(line)}</p>")
    if in_table:
        out.append("</table>")
    if in_list:
        out.append("</ul>")
    return "\n".join(out)
