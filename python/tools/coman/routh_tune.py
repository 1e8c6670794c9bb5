"""`coman tune --controller A|C`: per-joint Routh-Hurwitz tuning of controller A (PDD) or C
(PD) for the bandwidth and damping targets of config/routh.yaml (routh_tuning.py), the
Theorem 1/2 stiffness condition respected, each joint's target lowered where the 0.3 rad
verification step would need more than the voltage limit (or, with --no-cap, exit 1 naming
the joint and the voltage), and the whole gain set verified as `coman check` and the loader
would before anything is written."""
from __future__ import annotations

import sys

import numpy as np
import yaml

from . import ConfigError, DRIVES, _core, gains_io, load_models, paper, data_path, strict_json
from .linear_analysis import link_bandwidths_hz, max_real_eig, step_peak_voltage, to_drive_order
from .routh_tuning import joint_plants, routh_first_column, stiffness_bound_km1, tune_phase

CAP_FACTOR = 0.95      # a capped joint's target is lowered by 5 % per step
CAP_STEPS = 40


def default_targets_path():
    return data_path("config", "routh.yaml")


def load_targets(path, phase: str, ctrl: str, model) -> tuple[np.ndarray, np.ndarray]:
    """(bandwidth targets, damping ratios) per joint in model order; ConfigError naming the
    file and the field otherwise."""
    try:
        with open(path, encoding="utf-8") as f:
            doc = yaml.safe_load(f)
    except OSError as e:
        raise ConfigError(f"{path}: cannot open the tuning targets ({e.strerror})") from None
    except yaml.YAMLError as e:
        raise ConfigError(f"{path}: malformed YAML: {e}") from None
    try:
        t = doc[phase][ctrl]
    except (TypeError, KeyError):
        raise ConfigError(f"{path}: {phase}.{ctrl}: missing (required)") from None
    if not isinstance(t, dict) or set(t) != {"bandwidth_hz", "zeta"}:
        raise ConfigError(f"{path}: {phase}.{ctrl}: expected a mapping with bandwidth_hz and zeta")
    n = model.dof
    bw = t["bandwidth_hz"]
    if bw == "paper":
        table = paper.BANDWIDTH_TABLES[ctrl][1][phase]
        bw = [table[int(np.argmax(model.S[:, j]))] for j in range(n)]
    try:
        bw = np.asarray(bw, float)
        z = np.broadcast_to(np.asarray(t["zeta"], float), (n,)).copy()
    except (TypeError, ValueError):
        raise ConfigError(f"{path}: {phase}.{ctrl}: expected `paper` or {n} numbers for "
                          f"bandwidth_hz and a number or {n} numbers for zeta") from None
    if bw.shape != (n,) or not np.all(np.isfinite(bw)) or np.any(bw <= 0):
        raise ConfigError(f"{path}: {phase}.{ctrl}.bandwidth_hz: expected `paper` or {n} numbers > 0 (Hz)")
    if not np.all((z > 0) & (z < 1)):
        raise ConfigError(f"{path}: {phase}.{ctrl}.zeta: expected damping ratios in (0, 1)")
    return bw, z


def _criteria(m, ctrl, g, alpha):
    """Theorem 1 (SS) / 2 (DS) for these gains: lambda_min(T) > alpha and the dissipation
    condition (eq. 15, or the full symmetric form in DS as `coman check`)."""
    gg = {k: np.asarray(v, float) for k, v in g.items()}
    gg.setdefault("K_j2", np.zeros(6))
    lam_T = float(np.linalg.eigvalsh(m.stiffness_matrix(gg["K_m1"])).min())
    if m.name == "DS":
        Dm = _core.dissipation_matrix(m, gg)
        diss = float(np.linalg.eigvalsh(0.5 * (Dm + Dm.T)).min())
    else:
        diss = float(_core.gamma_pdd(m, gg).min())
    return {"alpha": alpha, "lambda_min_T": lam_T, "dissipation": diss,
            "theorem": "2" if m.name == "DS" else "1",
            "holds": lam_T > alpha and diss > 0}


def run(args) -> int:
    from . import check
    from .tune import _loader_refusal, _portable, provenance_header
    ctrl = args.controller
    models = load_models(args.config, args.damping_variant)
    targets_path = args.targets or default_targets_path()
    base_path = args.gains or gains_io.default_gains_path()
    base = gains_io.load(base_path)
    new = {p: dict(base[p]) for p in ("DS", "LSS", "RSS")}
    report = {"controller": ctrl, "targets": str(targets_path), "phases": {}}
    for phase in ("DS", "RSS"):
        m = models.model(phase)
        target, zeta = load_targets(targets_path, phase, ctrl, m)
        alpha = float(m.gravity_bound()["alpha"])
        km1_min = stiffness_bound_km1(m, alpha)
        vmax = float(m.voltage_limit)
        goal = target.copy()
        capped = {}
        for _ in range(CAP_STEPS):
            g, designs, bw = tune_phase(m, ctrl, goal, zeta, km1_min)
            vpk = step_peak_voltage(m, ctrl, g)
            if vpk.max() <= vmax:
                break
            h = int(np.argmax(vpk))
            j = int(np.argmax(m.S[h]))
            capped.setdefault(j, {"joint": m.joint_labels[j], "drive": DRIVES[h],
                                  "target_hz": float(target[j]), "volts_at_target": float(vpk[h])})
            if args.no_cap:
                print(f"coman tune: {phase} {m.joint_labels[j]} (drive {DRIVES[h]}): the {target[j]:.2f} Hz "
                      f"target needs {vpk[h]:.1f} V on the 0.3 rad verification step, beyond the "
                      f"{vmax:g} V limit; nothing written", file=sys.stderr)
                return 1
            goal[j] *= CAP_FACTOR
        for j, c in capped.items():
            c["reached_hz"] = float(bw[j])
        plants = joint_plants(m)
        report["phases"][phase] = {
            "alpha": alpha, "km1_stiffness_bound": km1_min, "voltage_limit": vmax,
            "step_peak_voltage": float(vpk.max()),
            "joints": [{"joint": m.joint_labels[j], "target_hz": float(target[j]), "zeta": float(zeta[j]),
                        "bandwidth_hz": float(bw[j]), "decoupled_bandwidth_hz": d.bandwidth_hz,
                        "K_m1": d.km1, "K_m2": d.km2, "K_j2": d.kj2, "min_damping_ratio": d.min_damping,
                        "routh_first_column": routh_first_column(plants[j].poly(d.km1, d.km2, d.kj2)).tolist(),
                        "km1_held_at_bound": d.held_at_bound, "km2_at_floor": d.km2_at_floor}
                       for j, d in enumerate(designs)],
            "capped": list(capped.values()),
            "gains": {k: np.asarray(v).tolist() for k, v in g.items()}}
        new[phase][ctrl] = g
    new["LSS"][ctrl] = _core.mirror_gains(new["RSS"][ctrl])
    # Verify what would be written: every phase (LSS mirrored), as the daemon and coman check read it.
    why = []
    for phase in ("DS", "RSS", "LSS"):
        m = models.model(phase)
        g = new[phase][ctrl]
        r = report["phases"].setdefault(phase, {})
        worst = max_real_eig(_core.closed_loop(m, ctrl, g, np.zeros(m.dof))[0])
        crit = _criteria(m, ctrl, g, float(m.gravity_bound()["alpha"]))
        vpk = float(step_peak_voltage(m, ctrl, g).max())
        routh_ok = all(np.all(routh_first_column(jp.poly(a, b, c)) > 0) for jp, a, b, c in zip(
            joint_plants(m), *_per_joint(m, g)))
        r.update({"max_real_eig": worst, "theorem": crit, "routh_hurwitz_every_joint": routh_ok,
                  "verified_step_peak_voltage": vpk,
                  "bandwidth_hz_drive_order": to_drive_order(m, link_bandwidths_hz(m, ctrl, g)).tolist(),
                  "paper_bandwidth_hz": paper.BANDWIDTH_TABLES[ctrl][1][phase]})
        if not worst < -args.eig_tol:
            why.append(f"{phase}: unstable closed loop (max Re(eig) {worst:.3g} 1/s)")
        if not crit["holds"]:
            why.append(f"{phase}: Theorem {crit['theorem']} fails (lambda_min(T) {crit['lambda_min_T']:.4g} "
                       f"vs alpha {crit['alpha']:.4g}, dissipation {crit['dissipation']:.3g})")
        if not routh_ok:
            why.append(f"{phase}: a joint's characteristic polynomial is not Hurwitz")
        if vpk > m.voltage_limit:
            why.append(f"{phase}: the verification step needs {vpk:.1f} V, beyond {m.voltage_limit:g} V")
    from .tune import posture_range_failures
    from . import posture_range
    why += [posture_range.failure_text(f) for f in posture_range_failures(args, models, ctrl, new, report)]
    refusal = _loader_refusal(new)
    if refusal:
        why.append(f"the gains file would be refused: {refusal}")
    crit_all = check.criteria(models, new)
    if not all(c["stiffness_condition"] and c["dissipation_condition"] and c["lqr_condition"]
               for c in crit_all.values()):
        why.append("coman check would fail on the resulting file (its B block or Theorems 1/2)")
    report["verified"] = not why
    if args.json:
        print(strict_json.dumps(report, indent=2))
    else:
        _print(report)
    if why:
        print("coman tune: the gain set fails verification; nothing written: " + "; ".join(why), file=sys.stderr)
        return 1
    if args.output:
        caps = [f"{ph} {c['joint']} {c['target_hz']:.2f} Hz capped to {c['reached_hz']:.2f} Hz "
                f"({c['volts_at_target']:.1f} V at target)"
                for ph, r in report["phases"].items() for c in r.get("capped", [])]
        gains_io.save(new, args.output, provenance_header(
            base_path, ctrl, f"`coman tune --controller {ctrl}` (per-joint Routh-Hurwitz, targets "
            f"{_portable(targets_path)})" + ("; voltage-capped: " + ", ".join(caps) if caps else "")))
        if not args.json:
            print(f"wrote {args.output}")
    return 0


def _per_joint(m, g):
    """Per-joint (K_m1, K_m2, K_j2) lists from drive-order gains (the first drive of each joint)."""
    S = np.asarray(m.S)
    first = [int(np.nonzero(S[:, j] > 0.5)[0][0]) for j in range(m.dof)]
    kj2 = np.asarray(g.get("K_j2", np.zeros(6)), float)
    return ([float(g["K_m1"][h]) for h in first], [float(g["K_m2"][h]) for h in first],
            [float(kj2[h]) for h in first])


def _print(r):
    print(f"controller {r['controller']}: per-joint Routh-Hurwitz tuning, targets {r['targets']}")
    for phase, p in r["phases"].items():
        print(f"\n{phase}:")
        if "joints" in p:
            print(f"  alpha {p['alpha']:.4g}; Theorem {p['theorem']['theorem']} stiffness bound K_m1 > "
                  f"{p['km1_stiffness_bound']:.2f} V/rad")
            print(f"  {'joint':<14}{'target':>7}{'zeta':>6}{'reached':>8}{'alone':>7}{'K_m1':>8}{'K_m2':>8}"
                  f"{'K_j2':>8}{'min zeta':>9}  Routh 1st column")
            for j in p["joints"]:
                flag = (" (K_m1 at the bound)" if j["km1_held_at_bound"] else "") + \
                       (" (K_m2 at its floor: D alone damps more than zeta)" if j["km2_at_floor"] else "")
                print(f"  {j['joint']:<14}{j['target_hz']:7.2f}{j['zeta']:6.2f}{j['bandwidth_hz']:8.2f}"
                      f"{j['decoupled_bandwidth_hz']:7.2f}{j['K_m1']:8.2f}{j['K_m2']:8.3f}{j['K_j2']:8.3f}"
                      f"{j['min_damping_ratio']:9.3f}  min {min(j['routh_first_column']):.3g}{flag}")
            for c in p["capped"]:
                print(f"  voltage-capped: {c['joint']} (drive {c['drive']}): {c['target_hz']:.2f} Hz needs "
                      f"{c['volts_at_target']:.1f} V > {p['voltage_limit']:g} V; reached {c['reached_hz']:.2f} Hz")
        t = p["theorem"]
        print(f"  verified: max Re(eig) {p['max_real_eig']:.4g} 1/s, Theorem {t['theorem']} "
              f"lambda_min(T) {t['lambda_min_T']:.4g} > alpha {t['alpha']:.4g}, dissipation "
              f"{t['dissipation']:.4g} > 0: {'holds' if t['holds'] else 'FAILS'}; every joint Hurwitz: "
              f"{p['routh_hurwitz_every_joint']}; 0.3 rad step peak {p['verified_step_peak_voltage']:.1f} V")
        print("  bandwidth Hz  " + " ".join(f"{d:>5}" for d in DRIVES))
        print("    ours        " + " ".join(f"{x:5.2f}" for x in p["bandwidth_hz_drive_order"]))
        print("    paper       " + " ".join(f"{x:5.2f}" for x in p["paper_bandwidth_hz"]))
    from . import posture_range
    posture_range.print_summary(r)
