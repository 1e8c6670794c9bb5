"""LQR tuning of controller B (PPDD): linearise each model (eq. 18, Coriolis dropped,
inertia inverted) about the stance or points of a trajectory, check controllability, solve
the LQR of eq. (20) with Q/R from a weights file, decentralise to per-drive gains by
truncation (a, the paper's way) and by structured optimisation of the same cost (b),
verify the closed loop of what is written and refuse to write an unstable set."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from . import DRIVES, _core, data_path, gains_io, load_models, paper, strict_json, trajectory
from .linear_analysis import link_bandwidths_hz, max_real_eig, step_peak_voltage, to_drive_order
from .lqr_tuning import TuningError, design_phase, fit_weights_to_bandwidths, load_weights

from .cli_args import add_model_arguments
from .cli_types import existing_file, nonnegative_float, output_file, positive_int
from .errors import InputError

HELP = "LQR tuning of controller B (PPDD) with two decentralisations; verified before writing"


def add_arguments(p):
    add_model_arguments(p)
    p.add_argument("--weights", type=existing_file, help="LQR weights file (default config/lqr.yaml)")
    p.add_argument("--gains", type=existing_file, help="gains file whose A and C blocks are kept (default config/gains.yaml)")
    p.add_argument("--output", type=output_file,
                   help="write the gain set here (nothing is written without it)")
    p.add_argument("--method", choices=["structured", "truncate"], default="structured",
                   help="which decentralisation is written (both are computed and reported)")
    p.add_argument("--trajectory", type=existing_file, help="a `coman trajectory` file (its rows of each phase) or rows "
                   "of 6 drive-order angles (CSV, .npy): linearise at each (every --stride-th row) "
                   "instead of the stance")
    p.add_argument("--stride", type=positive_int, default=1,
                   help="use every STRIDE-th row of --trajectory (default 1)")
    p.add_argument("--eig-tol", type=nonnegative_float, default=1e-6,
                   help="closed-loop eigenvalues must have real part < -EIG_TOL (1/s)")
    p.add_argument("--fit-table7", action="store_true",
                   help="fit per-joint Q_q weights towards Table 7 within 23 V (prints them)")
    p.add_argument("--json", action="store_true")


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
    models = load_models(args.config, args.damping_variant)
    weights = args.weights or gains_io.default_weights_path()
    base = gains_io.load(args.gains)
    report = {"weights": str(weights), "method": args.method, "phases": {}}
    new = {p: dict(base[p]) for p in ("DS", "LSS", "RSS")}
    ok = True
    point_cache = {}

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
                qq, d, _, _ = fit_weights_to_bandwidths(m, phase, target, pts)
                report["phases"].setdefault(phase, {})["fitted_Q_q"] = qq.tolist()
            else:
                Q, R = load_weights(weights, phase, m)
                d = design_phase(m, phase, Q, R, pts)
        except TuningError as e:
            print(f"coman tune: {e}", file=sys.stderr)
            return 1
        g = d.structured if args.method == "structured" else d.truncated
        new[phase]["B"] = g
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
        if refusal:
            why.append(f"the gains file would be refused: {refusal}")
        print("coman tune: the gain set fails verification; nothing written: " + "; ".join(why),
              file=sys.stderr)
        return 1
    if args.output:
        gains_io.save(new, args.output,
                      "Written by `coman tune` (controller B); A and C kept from "
                      f"{_portable(args.gains or gains_io.default_gains_path())}.")
        if not args.json:
            print(f"wrote {args.output}")
    return 0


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
        print(f"  max Re(eig) {p['max_real_eig']:.4g} 1/s ({'stable' if p['stable'] else 'UNSTABLE'})"
              f"   lambda_min(gamma_LQR) {p['lambda_min_gamma_lqr']:.4g}"
              f"   0.3 rad step peak |V| {p['step_peak_voltage']:.1f} V")
        print("  bandwidth Hz  " + " ".join(f"{d:>5}" for d in DRIVES))
        print("    ours        " + " ".join(f"{x:5.2f}" for x in p["bandwidth_hz"]))
        print("    Table 7     " + " ".join(f"{x:5.2f}" for x in p["paper_bandwidth_hz"]))
