"""LQR tuning of controller B (PPDD): linearise each model (eq. 18, Coriolis dropped,
inertia inverted) about the stance or points of a trajectory, check controllability, solve
the LQR of eq. (20) with Q/R from a weights file, decentralise to per-drive gains by
truncation (a, the paper's way) and by structured optimisation of the same cost (b),
verify the closed loop of what is written and refuse to write an unstable set."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from . import DRIVES, _core, data_path, gains_io, load_models, paper, posture_range, strict_json, trajectory
from .linear_analysis import link_bandwidths_hz, max_real_eig, step_peak_voltage, to_drive_order
from .lqr_tuning import (POSTURE_MARGIN, TuningError, design_phase, fit_weights_over_postures,
                          fit_weights_to_bandwidths, load_weights)

from .cli_args import add_model_arguments
from .cli_types import existing_file, nonnegative_float, output_file, positive_int
from .errors import InputError

HELP = ("gain tuning, verified before writing: B (PPDD) by LQR with two decentralisations, "
        "A (PDD) and C (PD) per joint by the Routh-Hurwitz criterion")


def add_arguments(p):
    add_model_arguments(p)
    p.add_argument("--controller", choices=["A", "B", "C"], default="B",
                   help="B: LQR (default); A, C: per-joint Routh-Hurwitz design for the bandwidth "
                        "and damping targets of --targets")
    p.add_argument("--targets", type=existing_file,
                   help="A, C: bandwidth and damping targets (default config/routh.yaml)")
    p.add_argument("--no-cap", action="store_true",
                   help="exit 1 when a bandwidth target needs more than the voltage limit on the "
                        "verification step, instead of lowering that joint's target until it fits")
    p.add_argument("--weights", type=existing_file, help="LQR weights file (default config/lqr.yaml)")
    p.add_argument("--gains", type=existing_file,
                   help="gains file whose other controllers' blocks are kept (default config/gains.yaml)")
    p.add_argument("--output", type=output_file,
                   help="write the gain set here (nothing is written without it)")
    p.add_argument("--method", choices=["structured", "truncate"], default="truncate",
                   help="which decentralisation is written: truncate (the paper's, default; the weights of "
                        "config/lqr.yaml are fitted for it) or structured (both are computed and reported)")
    p.add_argument("--trajectory", type=existing_file, help="a `coman trajectory` file (its rows of each phase) or rows "
                   "of 6 drive-order angles (CSV, .npy): linearise at each (every --stride-th row) "
                   "instead of the stance")
    p.add_argument("--stride", type=positive_int, default=1,
                   help="use every STRIDE-th row of --trajectory (default 1)")
    p.add_argument("--posture-range", choices=["walk", "stance"], default="walk",
                   help="walk (default): also verify the closed loop at the paper walk's postures and "
                        "150 seeded postures within 0.3 rad of the stance, refusing a set unstable at any "
                        "(posture_range.py); stance: only at the linearisation points")
    p.add_argument("--eig-tol", type=nonnegative_float, default=1e-6,
                   help="closed-loop eigenvalues must have real part < -EIG_TOL (1/s)")
    p.add_argument("--fit-table7", action="store_true",
                   help="fit per-joint Q_q weights towards Table 7 within the voltage limit (prints them and "
                        "the joints the limit caps)")
    p.add_argument("--posture-margin", type=nonnegative_float, default=POSTURE_MARGIN,
                   help="--fit-table7 with --posture-range walk: the smallest link-velocity weight Q_qdot "
                        "(lqr_tuning.QQDOT_GRID) whose fitted set keeps max Re(eig) <= -MARGIN 1/s over the "
                        "posture range is chosen (default lqr_tuning.POSTURE_MARGIN, 1.5)")
    p.add_argument("--json", action="store_true")
    from . import tune_robust
    tune_robust.add_arguments(p)


def _points(args, model):
    """Linearisation points in the model's link coordinates: the stance, or rows of a
    trajectory: a `coman trajectory` file (its q_LA..q_RA columns; rows of the phase this
    model is used in, every --stride-th) or plain rows of six drive-order angles (CSV, .npy)."""
    if not args.trajectory:
        return [np.zeros(model.dof)]
    path = args.trajectory
    try:
        if path.endswith(".npy"):
            rows = np.atleast_2d(np.load(path))
        else:
            cols, phase, num = trajectory.read_csv(path)
            if "q_LA" in cols:          # a coman trajectory file
                num_cols = [c for c in cols if c != "phase"]   # read_csv drops the phase column
                ix = [num_cols.index(f"q_{d}") for d in DRIVES]
                rows = num[phase == model.name][:, ix] if len(phase) else np.empty((0, 6))
                if rows.size == 0:
                    raise InputError(f"no rows in phase {model.name}")
            else:
                rows = np.loadtxt(path, delimiter=",", ndmin=2)
    except (OSError, ValueError, IndexError) as e:
        raise InputError(f"{path}: cannot read configurations ({e})") from None
    rows = np.atleast_2d(rows)[:: args.stride]
    if rows.shape[1] != 6 or not np.all(np.isfinite(rows)):
        raise InputError(f"{path}: expected rows of 6 finite drive-order angles (LA..RA)")
    St = model.S.T
    counts = St.sum(axis=1)
    return [(St @ r) / counts for r in rows]


def run(args) -> int:
    if getattr(args, "robust", False):
        from . import tune_robust
        return tune_robust.run(args)
    if args.controller in ("A", "C"):
        from . import routh_tune
        return routh_tune.run(args)
    models = load_models(args.config, args.damping_variant)
    weights = args.weights or gains_io.default_weights_path()
    base = gains_io.load(args.gains)
    report = {"weights": str(weights), "method": args.method, "phases": {}}
    new = {p: dict(base[p]) for p in ("DS", "LSS", "RSS")}
    ok = True
    point_cache = {}
    walk_cache = []

    def walk():              # the paper walk's postures, planned once
        if not walk_cache:
            walk_cache.append(posture_range.walk_postures(models))
        return walk_cache[0]

    def points(phase):       # each phase's linearisation points, computed on first use
        if phase not in point_cache:
            point_cache[phase] = _points(args, models.model(phase))
        return point_cache[phase]

    for phase in ("DS", "RSS"):
        m = models.model(phase)
        pts = points(phase)
        try:
            if args.fit_table7:
                target = np.array(paper.TABLE7_PPDD[phase])
                target = np.array([target[np.argmax(m.S[:, i])] for i in range(m.dof)])
                rp = report["phases"].setdefault(phase, {})
                if getattr(args, "posture_range", "walk") == "walk":
                    qq, qqd, d, bw_fit, _, capped, worst, tried = fit_weights_over_postures(
                        m, phase, target, pts, _worst_over_postures(models, phase, walk()),
                        args.posture_margin, method=args.method)
                    rp["fitted_Q_qdot"] = qqd
                    rp["posture_fit"] = {"margin": args.posture_margin, "worst_max_real_eig": worst,
                                         "tried": [{"Q_qdot": a, "worst_max_real_eig": b} for a, b in tried]}
                else:
                    qq, d, bw_fit, _, capped = fit_weights_to_bandwidths(m, phase, target, pts,
                                                                         method=args.method)
                rp["fitted_Q_q"] = qq.tolist()
                # Joints more than 15 % below Table 7 where the voltage limit stopped the fit.
                rp["voltage_capped"] = [
                    {"joint": m.joint_labels[j], "drive": DRIVES[h], "volts": v,
                     "target_hz": float(target[j]), "reached_hz": float(bw_fit[j])}
                    for j, (h, v) in sorted(capped.items()) if bw_fit[j] < 0.85 * target[j]]
            else:
                Q, R = load_weights(weights, phase, m)
                d = design_phase(m, phase, Q, R, pts)
        except TuningError as e:
            print(f"coman tune: {e}", file=sys.stderr)
            return 1
        g = d.structured if args.method == "structured" else d.truncated
        new[phase]["B"] = g
        if not args.fit_table7:
            report["phases"].setdefault(phase, {})["voltage_capped"] = _capped_joints(
                m, phase, g, weights, pts, args.method)
        report["phases"].setdefault(phase, {}).update({
            "controllability_defect": d.controllability,
            "cost_centralised": d.centralised_cost, "cost_truncated": d.truncated_cost,
            "cost_structured": d.structured_cost,
            "gains": {k: np.asarray(v).tolist() for k, v in g.items()}})
    new["LSS"]["B"] = _core.mirror_gains(new["RSS"]["B"])
    # Verify what would be written: every phase (LSS mirrored), every point.
    for phase in ("DS", "RSS", "LSS"):
        m = models.model(phase)
        g = new[phase]["B"]
        worst = max(max_real_eig(_core.closed_loop(m, "B", g, q)[0]) for q in points(phase))
        gl = float(_core.gamma_lqr(m, g).min())
        bw = to_drive_order(m, link_bandwidths_hz(m, "B", g))
        vpk = float(step_peak_voltage(m, "B", g).max())
        stable = worst < -args.eig_tol
        r = report["phases"].setdefault(phase, {})
        r.update({"max_real_eig": worst, "stable": stable, "lambda_min_gamma_lqr": gl,
                  "bandwidth_hz": bw.tolist(), "paper_bandwidth_hz": paper.TABLE7_PPDD[phase],
                  "step_peak_voltage": vpk})
        vmax = float(m.voltage_limit)
        r["voltage_limit"] = vmax
        if not stable or not gl > 0 or vpk > vmax:
            ok = False
    posture_failures = posture_range_failures(args, models, "B", new, report,
                                              walk() if args.posture_range == "walk" else None)
    if posture_failures:
        ok = False
    # What `coman check` and the daemon will read: the file through the C++ loader, its rules
    # (K_m1, K_m2 > 0, finite, no gain a controller does not use) applied to every block.
    refusal = _loader_refusal(new)
    report["loader_refusal"] = refusal
    if refusal:
        ok = False
    report["verified"] = ok
    if args.json:
        print(strict_json.dumps(report, indent=2))
    else:
        _print(report)
    if not ok:
        why = []
        for phase, r in report["phases"].items():
            if "stable" in r and not r["stable"]:
                why.append(f"{phase}: unstable closed loop (max Re(eig) {r['max_real_eig']:.3g} 1/s)")
            if "lambda_min_gamma_lqr" in r and not r["lambda_min_gamma_lqr"] > 0:
                why.append(f"{phase}: lambda_min(gamma_LQR) = {r['lambda_min_gamma_lqr']:.3g} <= 0")
            if "step_peak_voltage" in r and r["step_peak_voltage"] > r["voltage_limit"]:
                why.append(f"{phase}: the verification step needs {r['step_peak_voltage']:.1f} V, "
                           f"beyond the {r['voltage_limit']:g} V limit")
        why += [posture_range.failure_text(f) for f in posture_failures]
        if refusal:
            why.append(f"the gains file would be refused: {refusal}")
        print("coman tune: the gain set fails verification; nothing written: " + "; ".join(why),
              file=sys.stderr)
        return 1
    if args.output:
        gains_io.save(new, args.output, provenance_header(
            args.gains or gains_io.default_gains_path(), "B",
            f"`coman tune --controller B --method {args.method}` (LQR, weights {_portable(weights)})"))
        if not args.json:
            print(f"wrote {args.output}")
    return 0


def _worst_over_postures(models, phase: str, walk: dict):
    """g -> the worst max Re(eig) of B's set g over the walk's posture range of the phase (RSS:
    also its mirror on LSS's postures), for the --fit-table7 choice of Q_qdot."""
    phases = ("DS",) if phase == "DS" else ("RSS", "LSS")

    def worst(g):
        gs = {"DS": g, "RSS": g, "LSS": _core.mirror_gains(g) if phase == "RSS" else g}
        return max(posture_range.worst_posture(models, "B", p, gs[p], walk)[0] for p in phases)
    return worst


def posture_range_failures(args, models, ctrl: str, new: dict, report: dict, walk=None) -> list:
    """--posture-range walk: the set's closed loop over the walk's posture range
    (posture_range.py); the check goes into report['posture_range'], the failures are returned."""
    if getattr(args, "posture_range", "walk") != "walk":
        return []
    walk = posture_range.walk_postures(models) if walk is None else walk
    pr = posture_range.check(models, ctrl, {p: new[p][ctrl] for p in ("DS", "LSS", "RSS")}, walk, args.eig_tol)
    report["posture_range"] = pr
    return pr["failures"]


def _capped_joints(m, phase, g, weights, pts, method) -> list:
    """Joints more than 15 % below Table 7: the verification step's peak voltage with that
    joint's position weight raised by (target / reached)^2 (what reaching the table would
    take), named when it exceeds the voltage limit."""
    target = np.array(paper.TABLE7_PPDD[phase])
    target = np.array([target[np.argmax(m.S[:, i])] for i in range(m.dof)])
    bw = link_bandwidths_hz(m, "B", g)
    out = []
    Q, R = load_weights(weights, phase, m)
    for j in np.nonzero(bw < 0.85 * target)[0]:
        Qj = Q.copy()
        Qj[j, j] *= (target[j] / bw[j]) ** 2
        try:
            dj = design_phase(m, phase, Qj, R, pts, structured=method == "structured")
        except TuningError:
            continue
        gj = dj.structured if method == "structured" else dj.truncated
        v = step_peak_voltage(m, "B", gj)
        h = int(np.argmax(v))
        out.append({"joint": m.joint_labels[j], "drive": DRIVES[h], "volts": float(v[h]),
                    "target_hz": float(target[j]), "reached_hz": float(bw[j])})
    return [c for c in out if c["volts"] > m.voltage_limit]


def _loader_refusal(gains: dict) -> str:
    """'' when the gains file built from `gains` loads (the rules every reader applies),
    else the loader's reason."""
    import tempfile
    from pathlib import Path
    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "gains.yaml"
        gains_io.save(gains, f, "coman tune: verification copy")
        try:
            _core.load_gains(str(f))
        except _core.ConfigError as e:
            return str(e).replace(str(f) + ": ", "")
    return ""


def provenance_header(base_path, ctrl: str, text: str) -> str:
    """A gains-file header saying which command wrote each controller's blocks: the base
    file's `controller X:` lines for the other controllers kept, this controller's replaced."""
    keep = []
    try:
        for line in open(base_path, encoding="utf-8"):
            if not line.startswith("#"):
                break
            body = line[1:].strip()
            if body.startswith("controller ") and not body.startswith(f"controller {ctrl}:"):
                keep.append(body)
    except OSError:
        pass
    lines = sorted(keep + [f"controller {ctrl}: {text}"])
    return "Written by `coman tune`; per controller, the command that wrote its blocks:\n" + "\n".join(lines)


def _portable(path) -> str:
    """A path for a file header: relative to the package's data inside it (config/lqr.yaml,
    as in the source checkout), else the file name (a header must not name one machine's
    folders)."""
    p = Path(path).resolve()
    try:
        return str(p.relative_to(data_path().resolve()))
    except ValueError:
        return p.name


def _print(r):
    print(f"weights: {r['weights']}   written decentralisation: {r['method']}")
    for phase, p in r["phases"].items():
        print(f"\n{phase}:")
        if "cost_centralised" in p:
            print(f"  controllability (PBH defect) {p['controllability_defect']:.3g}")
            print(f"  LQR cost  centralised {p['cost_centralised']:.4g}  truncated {p['cost_truncated']:.4g}"
                  f"  structured {p['cost_structured']:.4g}")
        if "fitted_Q_q" in p:
            print("  fitted Q_q " + " ".join(f"{x:.4g}" for x in p["fitted_Q_q"]))
        if "posture_fit" in p:
            pf = p["posture_fit"]
            print("  posture range (worst max Re(eig), 1/s) per Q_qdot fitted: "
                  + ", ".join(f"{t['Q_qdot']:g}: {t['worst_max_real_eig']:.3g}" for t in pf["tried"]))
            print(f"  fitted Q_qdot {p['fitted_Q_qdot']:g} (the first keeping max Re(eig) <= -{pf['margin']:g})")
        if "voltage_capped" in p:
            for c in p["voltage_capped"]:
                print(f"  voltage-capped: {c['joint']} (drive {c['drive']}) reached {c['reached_hz']:.2f} Hz "
                      f"of Table 7's {c['target_hz']:.2f}: a higher weight needs {c['volts']:.1f} V on the "
                      "0.3 rad verification step")
        print(f"  max Re(eig) {p['max_real_eig']:.4g} 1/s ({'stable' if p['stable'] else 'UNSTABLE'})"
              f"   lambda_min(gamma_LQR) {p['lambda_min_gamma_lqr']:.4g}"
              f"   0.3 rad step peak |V| {p['step_peak_voltage']:.1f} V")
        print("  bandwidth Hz  " + " ".join(f"{d:>5}" for d in DRIVES))
        print("    ours        " + " ".join(f"{x:5.2f}" for x in p["bandwidth_hz"]))
        print("    Table 7     " + " ".join(f"{x:5.2f}" for x in p["paper_bandwidth_hz"]))
    from . import posture_range
    posture_range.print_summary(r)
