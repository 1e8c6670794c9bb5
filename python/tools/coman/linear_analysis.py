"""Linear analysis of the closed loops: eigenvalues, link-side bandwidths, step responses.

The matrices come from the C++ core (``coman._core.linearize`` / ``closed_loop``, eq. 18);
this module only does numerical linear algebra on them (frequency sweeps, Lyapunov and
Riccati solves)."""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from . import DRIVES, _core  # noqa: F401  (DRIVES re-exported)

PHASES = ("DS", "LSS", "RSS")


def stance(model) -> np.ndarray:
    return np.zeros(model.dof)


def closed_loop(model, controller: str, gains: dict, q=None):
    q = stance(model) if q is None else np.asarray(q, float)
    return _core.closed_loop(model, controller, gains, q)


def max_real_eig(A) -> float:
    return float(np.linalg.eigvals(A).real.max())


def link_bandwidths_hz(model, controller: str, gains: dict, q=None,
                       f_min=0.01, f_max=200.0, points=3000) -> np.ndarray:
    """-3 dB bandwidth (Hz) of each joint's closed loop q_d,i -> q_i (link side), in the
    model's link coordinates.  The first frequency where |H_ii| falls below |H_ii(0)|/sqrt 2."""
    A, B, C = closed_loop(model, controller, gains, q)
    n = model.dof
    dc = -C @ np.linalg.solve(A, B)            # H(0)
    w = 2 * np.pi * np.logspace(np.log10(f_min), np.log10(f_max), points)
    out = np.full(n, np.nan)
    # Eigen-decomposition makes the sweep cheap: H(jw) = C V diag(1/(jw - l)) V^-1 B.
    lam, V = np.linalg.eig(A)
    CV = C @ V
    VB = np.linalg.solve(V, B)
    for i in range(n):
        h = np.abs((CV[i][None, :] / (1j * w[:, None] - lam[None, :])) @ VB[:, i])
        ref = abs(dc[i, i]) / np.sqrt(2.0)
        below = np.nonzero(h < ref)[0]
        if below.size:
            k = below[0]
            if k == 0:
                out[i] = w[0] / (2 * np.pi)
            else:   # interpolate in log-frequency between the bracketing points
                f0, f1 = np.log(w[k - 1]), np.log(w[k])
                h0, h1 = h[k - 1], h[k]
                out[i] = np.exp(f0 + (ref - h0) * (f1 - f0) / (h1 - h0)) / (2 * np.pi)
    return out


def to_drive_order(model, per_joint: np.ndarray) -> np.ndarray:
    """Map per-joint values (model coordinates) to the six drives (LA..RA) via S."""
    S = model.S
    return np.array([per_joint[np.argmax(S[h])] for h in range(6)])


def frequency_response(model, controller, gains, freqs_hz, q=None):
    A, B, C = closed_loop(model, controller, gains, q)
    w = 2 * np.pi * np.asarray(freqs_hz)
    lam, V = np.linalg.eig(A)
    CV, VB = C @ V, np.linalg.solve(V, B)
    return np.array([[(CV[i] / (1j * wk - lam)) @ VB[:, i] for wk in w] for i in range(model.dof)])


def step_peak_voltage(model, controller: str, gains: dict, step=0.3, duration=3.0, dt=1e-3,
                      q=None):
    """Peak |V| per drive of the linearised closed loop for a step of `step` rad on every
    joint from the configuration q (default the stance), including the voltage that holds
    the robot there, V_mff = -K_VT^-1 (S^T)^+ tau_g(q) (the nonlinear check is in the
    simulator tests)."""
    q = stance(model) if q is None else np.asarray(q, float)
    _, Bu = _core.linearize(model, q, True)
    Acl, Bcl, _ = _core.closed_loop(model, controller, gains, q)
    K = _core.structured_feedback(model, _effective(controller, gains))
    L = np.linalg.lstsq(Bu, Bcl, rcond=None)[0]          # B_cl = B L  (u = -K x + L dq_d)
    r = np.full(model.dof, step)
    Ad = sla.expm(Acl * dt)
    Bd = np.linalg.solve(Acl, (Ad - np.eye(len(Ad))) @ (Bcl @ r))
    v_hold = _core.motor_reference(model, model.S @ q, tracking=False)["v_ff"]
    x = np.zeros(len(Ad))
    peak = np.abs(v_hold + L @ r)
    for _ in range(int(duration / dt)):
        x = Ad @ x + Bd
        peak = np.maximum(peak, np.abs(v_hold - K @ x + L @ r))
    return peak


def _effective(controller, g):
    g = {k: np.asarray(v, float) for k, v in g.items()}
    out = {"K_m1": g["K_m1"], "K_m2": g["K_m2"], "K_j1": g.get("K_j1", np.zeros(6)),
           "K_j2": g.get("K_j2", np.zeros(6))}
    if controller == "A":
        out["K_j1"] = np.zeros(6)
    if controller == "C":
        out["K_j1"] = np.zeros(6)
        out["K_j2"] = np.zeros(6)
    return out


def controllability_defect(A, B, tol=1e-9) -> float:
    """Smallest relative singular value of [A - l I, B] over the eigenvalues l of A
    (Popov-Belevitch-Hautus): ~0 means uncontrollable."""
    n = A.shape[0]
    worst = np.inf
    scale = max(np.linalg.norm(A, 2), np.linalg.norm(B, 2), 1.0)
    for l in np.linalg.eigvals(A):
        s = np.linalg.svd(np.hstack([A - l * np.eye(n), B]), compute_uv=False)
        worst = min(worst, s[-1] / scale)
    return float(worst)


def lqr(A, B, Q, R):
    X = sla.solve_continuous_are(A, B, Q, R)
    return np.linalg.solve(R, B.T @ X), X


def lqr_cost(A, B, Q, R, K, X0=None):
    """J = trace(X X0) for u = -K x, X solving the closed-loop Lyapunov equation; inf when
    A - B K is not Hurwitz."""
    Acl = A - B @ K
    if np.linalg.eigvals(Acl).real.max() >= 0:
        return np.inf, None
    X = sla.solve_continuous_lyapunov(Acl.T, -(Q + K.T @ R @ K))
    X0 = np.eye(A.shape[0]) if X0 is None else X0
    return float(np.trace(X @ X0)), X
