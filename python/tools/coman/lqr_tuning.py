"""LQR tuning of controller B (PPDD, eq. 17) on the linearised models (eq. 18-20), and its
decentralisation to per-drive gains two ways:

(a) ``truncate``: keep the entries of the centralised LQR gain that a diagonal PPDD law can
    realise (each drive: its own motor states and the link states of its joint), as the
    paper does;
(b) ``structured``: minimise the same LQR cost directly over those per-drive gains
    (gradient descent on trace(X) with X from the closed-loop Lyapunov equation), started
    from (a) and kept only where it improves the cost.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.optimize as so
import yaml

from . import ConfigError, _core
from .linear_analysis import controllability_defect, lqr, lqr_cost

GAIN_KEYS = ("K_j1", "K_m1", "K_j2", "K_m2")


class TuningError(RuntimeError):
    pass


def load_weights(path, phase: str, model) -> tuple[np.ndarray, np.ndarray]:
    """Q (2(n+6) square) and R (6x6) for a phase from config/lqr.yaml; ConfigError naming
    the file and the key otherwise."""
    try:
        with open(path, encoding="utf-8") as f:
            doc = yaml.safe_load(f)
    except OSError as e:
        raise ConfigError(f"{path}: cannot open LQR weights file ({e.strerror})") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: not a text (UTF-8 YAML) LQR weights file") from None
    except yaml.YAMLError as e:
        raise ConfigError(f"{path}: malformed YAML: {e}") from None
    if not isinstance(doc, dict) or phase not in doc:
        raise ConfigError(f"{path}: {phase}: missing (required)")
    w = doc[phase]
    if not isinstance(w, dict):
        raise ConfigError(f"{path}: {phase}: expected a mapping of weights")
    n = model.dof
    sizes = {"Q_q": n, "Q_theta": 6, "Q_qdot": n, "Q_thetadot": 6, "R": 6}
    for k in w:
        if k not in sizes:
            raise ConfigError(f"{path}: {phase}.{k}: unknown weight ({', '.join(sizes)})")
    vals = {}
    for k, size in sizes.items():
        if k not in w:
            raise ConfigError(f"{path}: {phase}.{k}: missing (required)")
        v = w[k]
        try:
            arr = np.full(size, float(v)) if np.isscalar(v) else np.asarray(v, float)
        except (TypeError, ValueError):
            raise ConfigError(f"{path}: {phase}.{k}: expected a number or {size} numbers, "
                              f"got {v!r}") from None
        if arr.shape != (size,):
            raise ConfigError(f"{path}: {phase}.{k}: expected a number or {size} numbers")
        if not np.all(np.isfinite(arr)) or np.any(arr < 0):
            raise ConfigError(f"{path}: {phase}.{k}: weights must be finite and >= 0")
        vals[k] = arr
    if np.any(vals["R"] <= 0):
        raise ConfigError(f"{path}: {phase}.R: must be > 0 (R positive definite)")
    Q = np.diag(np.concatenate([vals["Q_q"], vals["Q_theta"], vals["Q_qdot"], vals["Q_thetadot"]]))
    return Q, np.diag(vals["R"])


def _pack(g):
    return np.concatenate([np.asarray(g[k], float) for k in GAIN_KEYS])


def _unpack(p):
    return {k: p[6 * i:6 * i + 6].copy() for i, k in enumerate(GAIN_KEYS)}


def _mask(model):
    """Per-drive structure as a 6 x 2nx 0/1 mask (which K entries the gains occupy)."""
    ones = {k: np.ones(6) for k in GAIN_KEYS}
    return _core.structured_feedback(model, ones) != 0


def structured_optimum(model, systems, Q, R, g0, iters=400):
    """Minimise the summed LQR cost over `systems` [(A, B), ...] over per-drive gains."""
    mask = _mask(model)
    n_x = systems[0][0].shape[0]
    X0 = np.eye(n_x)
    zero = {k: np.zeros(6) for k in GAIN_KEYS}
    basis = []          # K is linear in the gains: dK/dp_j, computed once
    for k in GAIN_KEYS:
        for h in range(6):
            e = dict(zero)
            e[k] = np.eye(6)[h]
            basis.append(_core.structured_feedback(model, e))
    basis = np.array(basis)

    def cost_grad(p):
        g = _unpack(p)
        K = _core.structured_feedback(model, g)
        total, grad = 0.0, np.zeros_like(K)
        for A, B in systems:
            Acl = A - B @ K
            if np.linalg.eigvals(Acl).real.max() >= -1e-9:
                return 1e30, np.zeros_like(p)
            X = sla.solve_continuous_lyapunov(Acl.T, -(Q + K.T @ R @ K))
            Y = sla.solve_continuous_lyapunov(Acl, -X0)
            total += float(np.trace(X @ X0))
            grad += 2.0 * (R @ K - B.T @ X) @ Y
        grad = np.where(mask, grad, 0.0)
        return total, np.einsum("jab,ab->j", basis, grad)   # chain rule to the gains

    p0 = _pack(g0)
    res = so.minimize(cost_grad, p0, jac=True, method="L-BFGS-B",
                      options={"maxiter": iters, "ftol": 1e-14, "gtol": 1e-10})
    return _unpack(res.x), res


@dataclass
class PhaseDesign:
    phase: str
    points: list
    controllability: float
    centralised_cost: float
    truncated: dict
    truncated_cost: float
    structured: dict = field(default_factory=dict)
    structured_cost: float = float("nan")


# A stabilising start for the structured optimisation when truncation does not stabilise:
# a plain motor PD (controller C's structure), stable on these models.
MOTOR_PD_START = {"K_j1": np.zeros(6), "K_m1": np.full(6, 30.0), "K_j2": np.zeros(6),
                  "K_m2": np.full(6, 0.5)}


def design_phase(model, phase, Q, R, points, structured=True, controllability_tol=1e-9,
                 warm_start=None):
    systems = [_core.linearize(model, np.asarray(q, float), True) for q in points]
    defect = min(controllability_defect(A, B) for A, B in systems)
    if not defect > controllability_tol:
        raise TuningError(f"{phase}: linearised model is not controllable (PBH defect {defect:.2e} "
                          f"<= {controllability_tol:g}); no gains written")
    A0, B0 = systems[0]
    try:
        Kc, _ = lqr(A0, B0, Q, R)
    except (np.linalg.LinAlgError, ValueError) as e:
        raise TuningError(f"{phase}: the Riccati equation has no stabilising solution ({e})") from None
    jc = sum(lqr_cost(A, B, Q, R, Kc)[0] for A, B in systems)
    ga = _core.decentralise(model, Kc)
    Ka = _core.structured_feedback(model, ga)
    ja = sum(lqr_cost(A, B, Q, R, Ka)[0] for A, B in systems)
    d = PhaseDesign(phase, [list(map(float, q)) for q in points], defect, jc, ga, ja)
    if structured:
        start = ga if np.isfinite(ja) else None
        for cand in ([warm_start] if warm_start is not None else []) + [MOTOR_PD_START]:
            if start is None and np.isfinite(sum(
                    lqr_cost(A, B, Q, R, _core.structured_feedback(model, cand))[0] for A, B in systems)):
                start = cand
        if start is None:
            raise TuningError(f"{phase}: neither the truncated LQR gains nor a motor-PD start "
                              "stabilise the model; the structured optimisation needs a stabilising start")
        gb, _ = structured_optimum(model, systems, Q, R, start)
        jb = sum(lqr_cost(A, B, Q, R, _core.structured_feedback(model, gb))[0] for A, B in systems)
        if not jb <= ja:      # keep only an improvement
            gb, jb = ga, ja
        d.structured, d.structured_cost = gb, jb
    return d


def fit_weights_to_bandwidths(model, phase, target_hz, points, v_max=None, iters=16,
                              q_theta=1.0, q_qdot=1.0, q_thetadot=0.01, r=1.0, q_start=2000.0,
                              method="structured"):
    """Per-joint link-position weights Q_q that bring the PPDD link bandwidths (the `method`
    decentralisation: structured or truncate) towards `target_hz` (per joint, model
    coordinates) while the linearised 0.3 rad verification step stays within v_max volts
    (default the model's voltage limit).  Multiplicative updates Q_i <- Q_i (target_i / bw_i)^2;
    when the step needs more than v_max, only the weight of the joint whose drive peaks is
    lowered, and that joint is recorded as voltage-capped (its drive and the voltage).  An
    iterate is admissible when its closed loop is stable and K_m1, K_m2 > 0 on every drive (what
    the loader accepts).  Returns (Q_q, design, bandwidths, peak voltage, capped) for the
    admissible iterate closest to the targets; capped: {joint index: (drive index, volts)}."""
    from .linear_analysis import link_bandwidths_hz, max_real_eig, step_peak_voltage
    n = model.dof
    v_max = float(model.voltage_limit) if v_max is None else v_max
    target_hz = np.asarray(target_hz, float)
    qq = np.full(n, q_start)
    best = None
    warm = None
    capped = {}
    for _ in range(iters):
        Q = np.diag(np.concatenate([qq, np.full(6, q_theta), np.full(n, q_qdot), np.full(6, q_thetadot)]))
        R = np.eye(6) * r
        d = design_phase(model, phase, Q, R, points, structured=method == "structured", warm_start=warm)
        g = d.structured if method == "structured" else d.truncated
        stable = all(max_real_eig(_core.closed_loop(model, "B", g, np.asarray(q, float))[0]) < -1e-6
                     for q in points)
        positive = bool(np.all(np.asarray(g["K_m1"]) > 0) and np.all(np.asarray(g["K_m2"]) > 0))
        if not (stable and positive):
            qq *= 0.7          # back off every weight: a gentler design
            continue
        if method == "structured":
            warm = d.structured
        bw = link_bandwidths_hz(model, "B", g)
        vpk = step_peak_voltage(model, "B", g)
        err = float(np.max(np.abs(np.log(bw / target_hz))))
        if vpk.max() <= v_max and (best is None or err < best[0]):
            best = (err, qq.copy(), d, bw, float(vpk.max()), dict(capped))
        if vpk.max() > v_max:
            h = int(np.argmax(vpk))
            j = int(np.argmax(model.S[h]))
            capped[j] = (h, float(vpk[h]))
            qq[j] *= (v_max / vpk[h]) ** 2
        else:
            step = np.clip((target_hz / bw) ** 2, 0.25, 4.0)
            for j in capped:           # a capped joint's weight may only come down
                step[j] = min(step[j], 1.0)
            qq *= step
    if best is None:
        raise TuningError(f"{phase}: no admissible weights within {v_max:g} V found")
    return best[1], best[2], best[3], best[4], best[5]


QQDOT_GRID = (1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 6.0)
# The stability margin over the posture range (1/s) `coman tune --fit-table7` asks of the fitted
# set: with 1.04 1/s (Q_qdot 2.5) B fell on the reduced plant with the per-leg DS law
# (--ds-law per_leg, its switch jumps growing to 33 V), with 1.55 1/s (Q_qdot 3) it walks.
POSTURE_MARGIN = 1.5


def fit_weights_over_postures(model, phase, target_hz, points, worst_over_postures, margin,
                              grid=QQDOT_GRID, method="truncate"):
    """fit_weights_to_bandwidths for each link-velocity weight Q_qdot of `grid` (ascending,
    one value for every joint): the first whose fitted set keeps the closed loop's largest
    real eigenvalue part at or below -margin over the posture range (`worst_over_postures(g)`,
    the walk's postures and the seeded ones: posture_range.py) is returned, with that Q_qdot.
    A larger Q_qdot damps the link velocity more (the truncated single-support set with
    Q_qdot = 1 is unstable off the stance), for some bandwidth at the voltage-capped joints.
    Returns (Q_q, Q_qdot, design, bandwidths, peak voltage, capped, worst, tried) with tried
    [(Q_qdot, worst max Re(eig))] for every grid value fitted; TuningError when none passes."""
    tried = []
    for qqd in grid:
        try:
            qq, d, bw, vpk, capped = fit_weights_to_bandwidths(model, phase, target_hz, points,
                                                               q_qdot=qqd, method=method)
        except TuningError:
            tried.append((qqd, float("nan")))
            continue
        g = d.structured if method == "structured" else d.truncated
        worst = float(worst_over_postures(g))
        tried.append((qqd, worst))
        if worst <= -margin:
            return qq, qqd, d, bw, vpk, capped, worst, tried
    raise TuningError(f"{phase}: no Q_qdot of {', '.join(f'{q:g}' for q, _ in tried)} keeps the fitted set's "
                      f"closed loop below -{margin:g} 1/s over the posture range (worst: "
                      + ", ".join(f"{w:.3g}" for _, w in tried) + " 1/s)")
