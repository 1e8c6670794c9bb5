"""Walking pattern generator for the sagittal model (docs/trajectory.md).

The CoM comes from ZMP preview control on the linear inverted pendulum (Kajita et al. 2003:
cart-table model, discrete LQ preview servo with integral action) for a piecewise ZMP
reference that stays in the support foot in single support and moves between the feet in
double support.  The swing sole follows 9th/10th-order polynomials (C4 at lift-off and
touch-down) with a clearance height and stays parallel to the ground.  A planar inverse
kinematics per phase turns hip position and soles into the six joint angles (drive order LA
LK LH RH RK RA), the hip moved so that the whole-body CoM of the multibody model follows the
planned CoM.  q is splined (degree 9) and written with its first four derivatives.  Joint
limits, the knee singularity and the ZMP (cart-table and multibody) are checked before
anything is written: exit status 1 and nothing written when a check fails.
"""
from __future__ import annotations

import math
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import make_interp_spline
from scipy.linalg import solve_discrete_are

from . import DRIVES, _core, load_models, strict_json
from .cli_types import (existing_file, finite_float, nonnegative_float, nonnegative_int,
                        output_file, positive_float, positive_int)
from .errors import InputError

HELP = "walking pattern generator (ZMP preview control + planar IK): q..q4 at 1 kHz as CSV"

HEEL, TOE = -_core.SOLE_HEEL_X, _core.SOLE_TOE_X  # sole contact about the ankle axis (paper section 5.1, Fig. 4)
FORMAT_VERSION = 1

# Each preset fills every gait parameter; a user-set option overrides its preset value.
PRESETS = {
    # Paper section 6.2: 120 mm steps, 10 s, 0.98 m of desired CoM travel (Table 10's
    # final-error ratios; the printed 12 steps and 0.092 m/s do not close with 120 mm).
    # 10 swings: a 70 mm start step, 7 steps of 120 mm, a 70 mm stop step, a closing step;
    # 1.0 s standing + 10 x 0.6 s SS + 9 x 0.2 s DS + 1.2 s standing = 10.0 s.
    "paper": dict(step_length=0.12, steps=10, distance=0.98, step_period=0.8, ds_fraction=0.25,
                  initial_ds=1.0, final_ds=1.2, clearance=0.03, com_height_drop=0.03),
    # A few steps for tests and the quick main job: advances 50, 100, 50 mm and the closing
    # step (0.2 m of CoM travel); 0.8 s + 4 x 0.45 s SS + 3 x 0.15 s DS + 0.8 s = 3.85 s.
    "short": dict(step_length=0.10, steps=4, distance=None, step_period=0.6, ds_fraction=0.25,
                  initial_ds=0.8, final_ds=0.8, clearance=0.025, com_height_drop=0.03),
    # Ten seconds of walking that the contact plant completes under joint tracking (the
    # 10 s closed-loop walk of bench/run_plant): 14 swings of 80 mm at the short preset's
    # pace; 0.8 s + 14 x 0.45 s SS + 13 x 0.15 s DS + 0.8 s = 9.85 s.
    "long": dict(step_length=0.08, steps=14, distance=None, step_period=0.6, ds_fraction=0.25,
                 initial_ds=0.8, final_ds=0.8, clearance=0.025, com_height_drop=0.03),
}


class PlanningError(Exception):
    """The request cannot be realised by the robot (exit status 1, nothing written)."""


@dataclass
class GaitParams:
    step_length: float
    steps: int
    distance: float | None
    step_period: float
    ds_fraction: float
    initial_ds: float
    final_ds: float
    clearance: float
    com_height_drop: float
    zmp_offset: float = 0.02
    rate: float = 1000.0
    preview_horizon: float = 1.6
    preview_dt: float = 0.005
    preview_qe: float = 1.0
    preview_r: float = 1e-6
    ik_dt: float = 0.0025
    dynamics_filter: int = 4
    limit_margin: float = 0.05
    zmp_margin: float = 0.01
    min_knee: float = 0.1

    @property
    def t_ss(self):
        return self.step_period * (1.0 - self.ds_fraction)

    @property
    def t_ds(self):
        return self.step_period * self.ds_fraction


# ----------------------------------------------------------------------------------------
# smooth primitives


def smoothstep9(s):
    """0 -> 1 on [0, 1] with zero 1st..4th derivatives at both ends (degree 9)."""
    s = np.clip(s, 0.0, 1.0)
    return s ** 5 * (126 - 420 * s + 540 * s ** 2 - 315 * s ** 3 + 70 * s ** 4)


def bump10(s):
    """0 -> 1 (at s = 1/2) -> 0 on [0, 1], zero 1st..4th derivatives at both ends."""
    s = np.clip(s, 0.0, 1.0)
    return (4.0 * s * (1.0 - s)) ** 5


# ----------------------------------------------------------------------------------------
# footholds and phase schedule


def step_advances(p: GaitParams):
    """Foot-to-foot advance of each swing (the swing foot's landing point ahead of the
    support foot); the last swing closes the feet side by side (advance 0)."""
    n, s = p.steps, p.step_length
    if n < 2:
        raise InputError("--steps must be at least 2 (one step and the closing step)")
    if n == 2:
        a = p.distance if p.distance is not None else s / 2
        return [a, 0.0]
    if p.distance is None:
        a = s / 2
    else:
        a = round((p.distance - (n - 3) * s) / 2, 12)
        if a <= 0:
            raise PlanningError(
                f"--distance {p.distance} m is shorter than the {n - 3} full steps of "
                f"{s} m in {n} swings: the start and stop steps would be {a:.3f} m")
    return [a] + [s] * (n - 3) + [a, 0.0]


def build_schedule(p: GaitParams):
    """Phases with their times and foot positions.  The right foot swings first (the first
    single support is LSS), then the feet alternate."""
    adv = step_advances(p)
    xl = xr = 0.0
    phases = [dict(phase="DS", t0=0.0, t1=round(p.initial_ds, 9), left=(0.0, 0.0),
                   right=(0.0, 0.0), zmp=(p.zmp_offset, p.zmp_offset), swing=None)]
    t = phases[0]["t1"]
    for i, a in enumerate(adv):
        right_swings = i % 2 == 0
        if right_swings:
            new = round(xl + a, 12)
            phases.append(dict(phase="LSS", t0=t, t1=round(t + p.t_ss, 9), left=(xl, xl),
                               right=(xr, new),
                               zmp=(xl + p.zmp_offset,) * 2, swing="right"))
            old_support, xr = xl, new
        else:
            new = round(xr + a, 12)
            phases.append(dict(phase="RSS", t0=t, t1=round(t + p.t_ss, 9), left=(xl, new),
                               right=(xr, xr),
                               zmp=(xr + p.zmp_offset,) * 2, swing="left"))
            old_support, xl = xr, new
        t = phases[-1]["t1"]
        last = i == len(adv) - 1
        dur = p.final_ds if last else p.t_ds
        phases.append(dict(phase="DS", t0=t, t1=round(t + dur, 9), left=(xl, xl), right=(xr, xr),
                           zmp=(old_support + p.zmp_offset if not last else new + p.zmp_offset,
                                new + p.zmp_offset), swing=None))
        t = phases[-1]["t1"]
    return phases


def _phase_index(phases, t):
    t0s = np.array([ph["t0"] for ph in phases])
    return np.clip(np.searchsorted(t0s, t, side="right") - 1, 0, len(phases) - 1)


def zmp_reference(phases, t):
    t = np.atleast_1d(t)
    out = np.empty_like(t, dtype=float)
    idx = _phase_index(phases, t)
    for k, ph in enumerate(phases):
        sel = idx == k
        s = (t[sel] - ph["t0"]) / (ph["t1"] - ph["t0"])
        z0, z1 = ph["zmp"]
        out[sel] = z0 + (z1 - z0) * smoothstep9(s)
    return out


def feet(phases, p: GaitParams, t):
    """World sole positions (xL, zL, xR, zR) at times t."""
    t = np.atleast_1d(t)
    idx = _phase_index(phases, t)
    xl, zl, xr, zr = (np.zeros_like(t, dtype=float) for _ in range(4))
    for k, ph in enumerate(phases):
        sel = idx == k
        s = (t[sel] - ph["t0"]) / (ph["t1"] - ph["t0"])
        for (x, z), key in (((xl, zl), "left"), ((xr, zr), "right")):
            a, b = ph[key]
            x[sel] = a + (b - a) * smoothstep9(s)
            z[sel] = p.clearance * bump10(s) if ph["swing"] == key else 0.0
    return xl, zl, xr, zr


# ----------------------------------------------------------------------------------------
# preview control (Kajita et al. 2003, eqs. 7-11)


def preview_gains(dt, zc, g, n_preview, qe=1.0, r=1e-6):
    A = np.array([[1.0, dt, dt * dt / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    B = np.array([dt ** 3 / 6, dt * dt / 2, dt])
    C = np.array([1.0, 0.0, -zc / g])
    At = np.zeros((4, 4))
    At[0, 0] = 1.0
    At[0, 1:] = C @ A
    At[1:, 1:] = A
    Bt = np.concatenate([[C @ B], B])[:, None]
    It = np.array([1.0, 0.0, 0.0, 0.0])
    Qt = np.diag([qe, 0.0, 0.0, 0.0])
    P = solve_discrete_are(At, Bt, Qt, np.array([[r]]))
    S = float(r + (Bt.T @ P @ Bt).item())
    K = (Bt.T @ P @ At).ravel() / S
    Gi, Gx = K[0], K[1:]
    Ac = At - Bt @ K[None, :]
    X = -Ac.T @ P @ It
    Gp = np.empty(n_preview)
    Gp[0] = -Gi
    for j in range(1, n_preview):
        Gp[j] = float(Bt.ravel() @ X) / S
        X = Ac.T @ X
    return A, B, C, Gi, Gx, Gp


def preview_control(pref, n_preview, x0, gains):
    """CoM states (x, xd, xdd) and cart-table ZMP for the reference pref[k] (which must extend
    n_preview samples past the last state wanted); gains from preview_gains."""
    A, B, C, Gi, Gx, Gp = gains
    n = len(pref) - n_preview
    x = np.array([x0, 0.0, 0.0])
    states = np.empty((n, 3))
    zmp = np.empty(n)
    err = 0.0
    for k in range(n):
        states[k] = x
        zmp[k] = C @ x
        err += zmp[k] - pref[k]
        u = -Gi * err - Gx @ x - Gp @ pref[k + 1:k + 1 + n_preview]
        x = A @ x + B * u
    return states, zmp


# ----------------------------------------------------------------------------------------
# planar kinematics


class Kinematics:
    """Leg lengths from the model and the analytic two-link solution.  Angles are the
    physical joint angles (positive: hip extension, knee flexion, foot relative to shank)."""

    def __init__(self, models):
        self.models = models
        self.lss, self.rss, self.ds = (models.model(n) for n in ("LSS", "RSS", "DS"))
        z = lambda f: float(self.lss.frame_position(f, np.zeros(6))[1])  # noqa: E731
        self.foot = z("l_foot")
        self.shank = z("l_shank") - z("l_foot")
        self.thigh = z("l_thigh") - z("l_shank")
        self.reach = self.shank + self.thigh
        self.mass = self.lss.total_mass
        self.g = self.lss.gravity_constant

    def leg(self, hip, sole):
        """(ankle, knee, hip) angles with the upper body upright and the sole flat, and the
        excess of the hip-ankle distance over the reach (> 0: unreachable)."""
        ux = hip[0] - sole[0]
        uz = hip[1] - (sole[1] + self.foot)
        L2 = ux * ux + uz * uz
        l1, l2 = self.thigh, self.shank
        c = (L2 - l1 * l1 - l2 * l2) / (2 * l1 * l2)
        qk = math.acos(min(1.0, max(-1.0, c)))
        gam = math.atan2(l2 * math.sin(qk), l1 + l2 * math.cos(qk))
        qh = math.atan2(ux, uz) - gam
        return (-(qh + qk), qk, qh), math.sqrt(L2) - self.reach

    def joints(self, hip, left, right):
        (la, lk, lh), el = self.leg(hip, left)
        (ra, rk, rh), er = self.leg(hip, right)
        return np.array([la, lk, lh, rh, rk, ra]), el, er

    def com(self, q, phase, left, right):
        """Whole-body CoM (x, z) in the world from the phase's model."""
        if phase == "RSS":
            c = self.rss.com(q[::-1])
            return np.array([c[0] + right[0], c[1] + right[1]])
        if (phase == "DS" and abs(left[0] - right[0]) < 1e-12
                and np.allclose(q[:3], q[5:2:-1], rtol=0, atol=1e-12)):
            c = self.ds.com(q[:3])  # feet side by side: the DS model (legs lumped)
        else:
            c = self.lss.com(q)
        return np.array([c[0] + left[0], c[1] + left[1]])

    def solve(self, phase, target_x, hip_z, left, right, x_guess, tol=1e-15):
        """Hip x such that the whole-body CoM x equals target_x: secant iteration with the
        step limited to 5 cm (the CoM moves 0.5-0.9 times as far as the hip).  Returns
        (hip x, q, reach excess left, right, |CoM x error|)."""
        def f(xh):
            q, el, er = self.joints((xh, hip_z), left, right)
            return self.com(q, phase, left, right)[0] - target_x, q, el, er

        def step(d):
            return max(-0.05, min(0.05, d))

        x0 = x_guess
        f0, q, el, er = f(x0)
        f1 = f0
        x1 = x0 + step(-f0 / 0.8)
        for _ in range(40):
            if abs(f0) < tol:
                x1, f1 = x0, f0
                break
            f1, q, el, er = f(x1)
            if abs(f1) < tol or f1 == f0:
                break
            slope = (f1 - f0) / (x1 - x0)
            if not slope > 0.05:  # flat (a leg at full stretch) or wrong sign: fixed slope
                slope = 0.8
            x0, f0, x1 = x1, f1, x1 + step(-f1 / slope)
        return x1, q, el, er, abs(f1)


# ----------------------------------------------------------------------------------------
# the plan


class PiecewiseSpline:
    """One degree-9 interpolating spline per phase (not-a-knot ends).  Inside a phase the
    joint angles are analytic functions of time; at lift-off and touch-down they are C4
    only (the swing polynomials), which a single global spline would smear over several
    knots.  Adjacent pieces agree in value and first four derivatives to the interpolation
    error (the summary reports the largest jump)."""

    def __init__(self, phases, h, f):
        self.t0 = np.array([ph["t0"] for ph in phases])
        self.pieces = []
        for ph in phases:
            n = max(12, int(math.ceil((ph["t1"] - ph["t0"]) / h - 1e-9)))
            tt = np.linspace(ph["t0"], ph["t1"], n + 1)
            self.pieces.append(make_interp_spline(tt, f(tt), k=9))

    def __call__(self, t, nu=0):
        t = np.atleast_1d(t)
        idx = np.clip(np.searchsorted(self.t0, t, side="right") - 1, 0, len(self.pieces) - 1)
        out = None
        for k in np.unique(idx):
            sel = idx == k
            v = self.pieces[k](t[sel], nu)
            if out is None:
                out = np.empty((len(t),) + v.shape[1:])
            out[sel] = v
        return out

    def joint_jumps(self, nu_max=4):
        """Largest |left - right| of each derivative at the phase boundaries."""
        jumps = np.zeros(nu_max + 1)
        for a, b, t in zip(self.pieces, self.pieces[1:], self.t0[1:]):
            for nu in range(nu_max + 1):
                jumps[nu] = max(jumps[nu], float(np.abs(a(t, nu) - b(t, nu)).max()))
        return jumps


def _rest_spline(t, y):
    """Degree-9 interpolating spline with zero 1st..4th derivatives at both ends."""
    zero = [(d, np.zeros(y.shape[1:])) for d in (1, 2, 3, 4)]
    return make_interp_spline(t, y, k=9, bc_type=(zero, zero))


def _ik_pass(kin, phases, p, com_x, hip_z, xh0):
    """Per-phase splines of the joint angles and of the whole-body CoM for the planned CoM x
    (a function of time), the largest CoM residual and a message for the first sample where
    a leg cannot reach its sole (None if none; the legs are then clipped at full stretch)."""
    state = {"xh": xh0, "ik": 0.0, "com": {}, "fail": None}

    def solve(tt):
        xl, zl, xr, zr = feet(phases, p, tt)
        ph = phases[_phase_index(phases, tt[len(tt) // 2:len(tt) // 2 + 1])[0]]["phase"]
        cx = com_x(tt)
        Q = np.empty((len(tt), 6))
        C = np.empty((len(tt), 2))
        for k in range(len(tt)):
            left, right = (xl[k], zl[k]), (xr[k], zr[k])
            state["xh"], q, el, er, res = kin.solve(ph, cx[k], hip_z, left, right, state["xh"])
            state["ik"] = max(state["ik"], res)
            if state["fail"] is None and max(el, er) > -1e-9:
                side = "left" if el >= er else "right"
                state["fail"] = (
                    f"the {side} leg cannot reach its sole at t = {tt[k]:.3f} s ({ph}): the "
                    f"hip would have to be {max(el, er) * 1000:.1f} mm beyond the leg length "
                    f"{kin.reach:.3f} m from the ankle for the CoM to follow the plan (hips "
                    f"{p.com_height_drop * 1000:.0f} mm below the straight stance); shorten the "
                    f"step (--step-length {p.step_length:g}), lengthen the step period "
                    f"(--step-period {p.step_period:g}) or lower the hips (--com-height-drop)")
            Q[k] = q
            C[k] = kin.com(q, ph, left, right)
        state["com"][float(tt[0])] = C
        return Q

    qs = PiecewiseSpline(phases, p.ik_dt, solve)
    cs = PiecewiseSpline(phases, p.ik_dt, lambda tt: state["com"][float(tt[0])])
    return qs, cs, state["ik"], state["fail"]


def _full_zmp_at(kin, phases, p, qs, cs, t):
    names = np.array([ph["phase"] for ph in phases])[_phase_index(phases, t)]
    xl, zl, xr, zr = feet(phases, p, t)
    return full_dynamics_zmp(kin, names, qs(t), qs(t, 1), qs(t, 2), cs(t), cs(t, 2),
                             (xl, zl), (xr, zr))


def plan(models, p: GaitParams):
    kin = Kinematics(models)
    phases = build_schedule(p)
    T = phases[-1]["t1"]
    if not 0.0 < p.com_height_drop < kin.reach:
        raise InputError("--com-height-drop must be between 0 and the leg length")
    hip_z = kin.foot + kin.reach - p.com_height_drop

    # geometric pre-check: with the hips at hip_z the ankles can be at most `span` apart
    span = 2.0 * math.sqrt(max(0.0, kin.reach ** 2 - (hip_z - kin.foot) ** 2))
    widest = max(abs(ph["left"][1] - ph["right"][1]) for ph in phases)
    if widest >= span:
        raise PlanningError(
            f"the feet would be {widest:.3f} m apart in double support, but with the hips "
            f"{p.com_height_drop * 1000:.0f} mm below the straight stance (hip height "
            f"{hip_z:.3f} m) the legs span at most {span:.3f} m between the ankles; shorten the "
            f"step (--step-length {p.step_length:g}) or lower the hips (--com-height-drop)")

    # initial stance: feet together at 0, CoM x at the ZMP reference, hips lowered
    x0 = p.zmp_offset
    xf = phases[-1]["zmp"][1]
    xh0, q0, *_ = kin.solve("DS", x0, hip_z, (0.0, 0.0), (0.0, 0.0), x0)
    zc = float(kin.com(q0, "DS", (0.0, 0.0), (0.0, 0.0))[1])

    # CoM x by preview control on the cart-table model
    dt = p.preview_dt
    n_prev = int(round(p.preview_horizon / dt))
    n = int(math.ceil(T / dt - 1e-9)) + 1
    tpp = np.arange(n + n_prev) * dt
    pref = zmp_reference(phases, tpp)
    pref[tpp > T] = xf
    gains = preview_gains(dt, zc, kin.g, n_prev, p.preview_qe, p.preview_r)
    states, zmp_discrete = preview_control(pref, n_prev, x0, gains)
    tp = tpp[:n]
    pref = pref[:n]
    xc = states[:, 0].copy()
    rest_residual = {"start_velocity": float(abs(states[0, 1])),
                     "start_jerk_input": float(abs(states[1, 2] - states[0, 2]) / dt),
                     "end_offset_m": float(abs(states[-1, 0] - xf)),
                     "end_velocity": float(abs(states[-1, 1]))}
    # exact rest at both ends: blend to the start/end value over half of the standing phases
    ws = smoothstep9(tp / (0.5 * p.initial_ds))
    we = smoothstep9((tp - (T - 0.5 * p.final_ds)) / (0.5 * p.final_ds))

    def blended(x):
        return xf + (1 - we) * ((x0 + ws * (x - x0)) - xf)

    # Pass 0 is the LIPM plan.  Kajita et al. 2003, section IV: the multibody model's ZMP
    # error drives a second preview controller whose CoM correction is added to the plan;
    # repeated p.dynamics_filter times.  The feasible pass with the smallest error is kept.
    passes = []
    for it in range(p.dynamics_filter + 1):
        com_plan = _rest_spline(tp, blended(xc)[:, None])
        qs, cs, ik_res, fail = _ik_pass(kin, phases, p, lambda tt: com_plan(tt)[:, 0], hip_z,
                                        xh0)
        dp = pref - _full_zmp_at(kin, phases, p, qs, cs, tp)
        err = float(np.abs(dp).max())
        passes.append(dict(err=err, fail=fail, com_plan=com_plan, qs=qs, cs=cs, ik=ik_res))
        if it == p.dynamics_filter or not np.isfinite(err):
            break
        corr, _ = preview_control(np.concatenate([dp, np.zeros(n_prev)]), n_prev, 0.0, gains)
        xc = xc + corr[:, 0]
    filter_log = [ps["err"] for ps in passes]
    feasible = [i for i, ps in enumerate(passes)
                if ps["fail"] is None and np.isfinite(ps["err"])]
    if not feasible:
        raise PlanningError(passes[0]["fail"] or "the multibody ZMP is not finite")
    chosen = min(feasible, key=lambda i: passes[i]["err"])
    com_plan, qs, cs, ik_res = (passes[chosen][k] for k in ("com_plan", "qs", "cs", "ik"))

    # output samples
    n_out = int(math.floor(T * p.rate + 1e-9)) + 1
    t = np.arange(n_out) / p.rate
    d = [qs(t, nu) for nu in range(5)]
    oxl, ozl, oxr, ozr = feet(phases, p, t)
    names = np.array([ph["phase"] for ph in phases])[_phase_index(phases, t)]
    com_exact = np.empty((n_out, 2))
    for k in range(n_out):
        com_exact[k] = kin.com(d[0][k], names[k], (oxl[k], ozl[k]), (oxr[k], ozr[k]))
    c, cdd = cs(t), cs(t, 2)
    zmp_mb = c[:, 0] - c[:, 1] * cdd[:, 0] / (kin.g + cdd[:, 1])
    cp = com_plan(t)[:, 0]
    zmp_cart = cp - zc / kin.g * com_plan(t, 2)[:, 0]
    zmp_full = full_dynamics_zmp(kin, names, d[0], d[1], d[2], c, cdd, (oxl, ozl), (oxr, ozr))

    return dict(params=p, phases=phases, t=t, phase=names, q=d, com=com_exact, com_spline=c,
                zmp=zmp_full, zmp_com=zmp_mb, zmp_cart=zmp_cart, zmp_ref=zmp_reference(phases, t),
                zmp_discrete=zmp_discrete, pref=pref, feet=(oxl, oxr, ozl, ozr), zc=zc,
                hip_z=hip_z, com_plan=cp, ik_residual=ik_res, kin=kin,
                rest_residual=rest_residual, filter_log=filter_log, filter_pass=chosen,
                normal_force=1.0 + cdd[:, 1] / kin.g, x0=x0, xf=xf,
                spline_jumps=qs.joint_jumps().tolist())


def full_dynamics_zmp(kin, names, q, qd, qdd, c, cdd, left, right):
    """ZMP of the rigid multibody model including the rate of angular momentum: from the
    balance of moments about the stationary support ankle A,
    x_zmp = A_x + (m g (c_x - A_x) - A_z m cdd_x - dL_A/dt) / (m (g + cdd_z)),
    with L_A = -(M qd)_0 (the support ankle is traversed against its URDF direction) and
    dL_A/dt = -(M qdd + C qd)_0 (the kinetic energy does not depend on q_0)."""
    out = np.empty(len(names))
    m, g = kin.mass, kin.g
    for k, ph in enumerate(names):
        if ph == "RSS":
            model, qq, vv, aa, sole = kin.rss, q[k][::-1], qd[k][::-1], qdd[k][::-1], right
        else:
            model, qq, vv, aa, sole = kin.lss, q[k], qd[k], qdd[k], left
        dL = -float((model.mass_matrix(qq) @ aa + model.coriolis(qq, vv))[0])
        ax, az = sole[0][k], sole[1][k] + kin.foot
        fz = m * (g + cdd[k, 1])
        out[k] = ax + (m * g * (c[k, 0] - ax) - az * m * cdd[k, 0] - dL) / fz
    return out


# ----------------------------------------------------------------------------------------
# checks and summary


def support_polygon(phase, xl, xr):
    if phase == "LSS":
        return xl - HEEL, xl + TOE
    if phase == "RSS":
        return xr - HEEL, xr + TOE
    return min(xl, xr) - HEEL, max(xl, xr) + TOE


def _zmp_margin(res, zmp):
    xl, xr = res["feet"][0], res["feet"][1]
    lo = np.empty(len(zmp))
    hi = np.empty(len(zmp))
    for k, ph in enumerate(res["phase"]):
        lo[k], hi[k] = support_polygon(ph, xl[k], xr[k])
    marg = np.minimum(zmp - lo, hi - zmp)
    k = int(np.argmin(marg))
    return {"worst_m": float(marg[k]), "t": float(res["t"][k]), "phase": str(res["phase"][k]),
            "zmp_x": float(zmp[k]), "polygon": [float(lo[k]), float(hi[k])]}


def summarise(res, models, preset):
    p: GaitParams = res["params"]
    t, q = res["t"], res["q"]
    lss = models.model("LSS")
    lower, upper = np.asarray(lss.lower), np.asarray(lss.upper)  # LSS order = drive order
    marg = np.minimum(q[0] - lower, upper - q[0])
    kmin = np.unravel_index(np.argmin(marg), marg.shape)
    knee = np.minimum(q[0][:, 1], q[0][:, 4])
    kk = int(np.argmin(knee))
    phases = res["phases"]
    switches = [{"t_d": ph["t0"], "from": prev["phase"], "to": ph["phase"]}
                for prev, ph in zip(phases, phases[1:])]
    xl, xr, zl, zr = res["feet"]
    swing_z = np.where(res["phase"] == "LSS", zr, np.where(res["phase"] == "RSS", zl, 0.0))
    # independent check of the IK: soles from the model's forward kinematics
    sole_err = 0.0
    for k in range(0, len(t), max(1, int(p.rate * 0.01))):
        rs = lss.frame_position("r_sole", q[0][k])
        sole_err = max(sole_err, abs(rs[0] + xl[k] - xr[k]), abs(rs[1] + zl[k] - zr[k]),
                       abs(lss.frame_pitch("r_sole", q[0][k])),
                       abs(lss.frame_pitch("upper_body", q[0][k])))
    com = res["com"]
    zm = {"cart_table": _zmp_margin(res, res["zmp_cart"]),
          "multibody_com": _zmp_margin(res, res["zmp_com"]),
          "multibody_full": _zmp_margin(res, res["zmp"])}
    s = {
        "format_version": FORMAT_VERSION,
        "preset": preset,
        "parameters": {k: v for k, v in asdict(p).items()},
        "step_advances_m": step_advances(p),
        "footholds": [{"swing": ph["swing"], "from": ph[ph["swing"]][0], "to": ph[ph["swing"]][1]}
                      for ph in phases if ph["swing"]],
        "duration_s": float(phases[-1]["t1"]),
        "samples": int(len(t)),
        "steps": int(p.steps),
        "com_travel_m": float(com[-1, 0] - com[0, 0]),
        "com_start_m": [float(v) for v in com[0]],
        "com_end_m": [float(v) for v in com[-1]],
        "com_z_range_m": [float(com[:, 1].min()), float(com[:, 1].max())],
        "lipm_zc_m": res["zc"],
        "stance_com_z_m": float(lss.com(np.zeros(6))[1]),
        "hip_height_m": res["hip_z"],
        "mean_speed_m_s": float((com[-1, 0] - com[0, 0]) / phases[-1]["t1"]),
        "phases": [{"phase": ph["phase"], "t0": ph["t0"], "t1": ph["t1"]} for ph in phases],
        "switching_times": switches,
        "max_abs_q_rad": dict(zip(DRIVES, np.abs(q[0]).max(axis=0).tolist())),
        "max_abs_qd_rad_s": dict(zip(DRIVES, np.abs(q[1]).max(axis=0).tolist())),
        "max_abs_qdd_rad_s2": dict(zip(DRIVES, np.abs(q[2]).max(axis=0).tolist())),
        "joint_limit_margin": {"worst_rad": float(marg[kmin]), "joint": DRIVES[kmin[1]],
                               "t": float(t[kmin[0]]), "required_rad": p.limit_margin},
        "min_knee_flexion": {"rad": float(knee[kk]), "t": float(t[kk]), "required_rad": p.min_knee},
        "zmp_margin": {**zm, "required_m": p.zmp_margin},
        "swing_clearance_m": float(swing_z.max()),
        "min_sole_z_m": float(min(zl.min(), zr.min())),
        "ik_com_residual_m": res["ik_residual"],
        "ik_sole_error_m": sole_err,
        "com_tracking_max_m": float(np.abs(com[:, 0] - res["com_plan"]).max()),
        "preview_zmp_tracking_max_m": float(np.abs(res["zmp_discrete"] - res["pref"]).max()),
        "multibody_zmp_vs_reference_max_m": float(np.abs(res["zmp"] - res["zmp_ref"]).max()),
        "dynamics_filter_zmp_error_m": res["filter_log"],
        "dynamics_filter_pass_used": res["filter_pass"],
        "min_normal_force_over_weight": float(res["normal_force"].min()),
        "spline_phase_joint_jumps": dict(zip(("q", "qd", "qdd", "q3", "q4"), res["spline_jumps"])),
        "rest_blend_residual": res["rest_residual"],
    }
    kn = int(np.argmin(res["normal_force"]))
    checks = [
        ("unilateral contact", s["min_normal_force_over_weight"] >= 0.1,
         f"the vertical ground reaction falls to {s['min_normal_force_over_weight']:.2f} times "
         f"the weight at t = {t[kn]:.3f} s (the CoM accelerates down at "
         f"{-(res['normal_force'][kn] - 1):.2f} g): the robot would leave the ground; lower "
         f"the clearance or lengthen the step period"),
        ("joint limits", s["joint_limit_margin"]["worst_rad"] >= p.limit_margin,
         f"joint-limit margin {s['joint_limit_margin']['worst_rad']:.3f} rad "
         f"({s['joint_limit_margin']['joint']} at t = {s['joint_limit_margin']['t']:.3f} s) "
         f"< {p.limit_margin} rad"),
        ("knee singularity", s["min_knee_flexion"]["rad"] >= p.min_knee,
         f"knee flexion {s['min_knee_flexion']['rad']:.3f} rad at t = "
         f"{s['min_knee_flexion']['t']:.3f} s < {p.min_knee} rad (near the straight-knee "
         f"singularity; raise --com-height-drop or shorten the step)"),
    ]
    for key, label in (("cart_table", "cart-table"), ("multibody_com", "multibody CoM"),
                       ("multibody_full", "multibody (with angular momentum)")):
        z = zm[key]
        checks.append((f"ZMP {label}", z["worst_m"] >= p.zmp_margin,
                       f"{label} ZMP margin {z['worst_m'] * 1000:.1f} mm at t = {z['t']:.3f} s "
                       f"({z['phase']}, ZMP {z['zmp_x']:.4f} m, support polygon "
                       f"[{z['polygon'][0]:.3f}, {z['polygon'][1]:.3f}] m) < "
                       f"{p.zmp_margin * 1000:.0f} mm"))
    s["checks"] = {name: ok for name, ok, _ in checks}
    s["ok"] = all(ok for _, ok, _ in checks)
    return s, [msg for _, ok, msg in checks if not ok]


# ----------------------------------------------------------------------------------------
# output


def columns():
    cols = ["t", "phase"] + [f"q_{j}" for j in DRIVES]
    for pre in ("qd", "qdd", "q3", "q4"):
        cols += [f"{pre}_{j}" for j in DRIVES]
    return cols + ["com_x", "com_z", "zmp_x", "left_sole_x", "right_sole_x", "left_sole_z",
                   "right_sole_z"]


def header_lines(res, s):
    p = res["params"]
    zm = s["zmp_margin"]
    lines = [
        f"coman trajectory format {FORMAT_VERSION}: sagittal walking reference; joints in drive "
        "order LA LK LH RH RK RA (rad, rad/s, rad/s^2, rad/s^3, rad/s^4); world x forward, "
        "z up, m; t in s; phase DS/LSS/RSS",
        f"preset: {s['preset']}",
        "parameters: " + " ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                                  for k, v in s["parameters"].items()),
        f"gait: {p.steps} swings, right foot first, start and stop at rest with the feet side "
        f"by side; foot-to-foot advances (m) " + " ".join(f"{a:g}" for a in s["step_advances_m"])
        + f"; CoM travel {s['com_travel_m']:.4f} m in {s['duration_s']:g} s; SS {p.t_ss:g} s, "
        f"DS {p.t_ds:g} s, standing {p.initial_ds:g} s before and {p.final_ds:g} s after",
        "footholds: " + ", ".join(f"{f['swing'][0].upper()} {f['from']:g}->{f['to']:g}"
                                  for f in s["footholds"]),
        f"CoM: ZMP preview control on the LIPM, z_c = {res['zc']:.4f} m (hips "
        f"{p.com_height_drop:g} m below the straight stance, hip height {res['hip_z']:.4f} m), "
        f"{p.dynamics_filter} multibody ZMP correction passes; com_x, com_z: whole-body CoM "
        "of the multibody model",
        "zmp_x: ZMP of the rigid multibody model along q(t) (CoM acceleration and rate of "
        "angular momentum)",
        "schedule: " + "; ".join(f"{ph['phase']} {ph['t0']:g}-{ph['t1']:g}"
                                 for ph in res["phases"]),
        "switching times t_d: " + " ".join(f"{w['t_d']:g}({w['from']}->{w['to']})"
                                           for w in s["switching_times"]),
        f"margins: joint limits {s['joint_limit_margin']['worst_rad']:.4f} rad; ZMP to the "
        f"support polygon: cart-table {zm['cart_table']['worst_m']:.4f} m, multibody CoM "
        f"{zm['multibody_com']['worst_m']:.4f} m, multibody full "
        f"{zm['multibody_full']['worst_m']:.4f} m",
    ]
    return ["# " + l for l in lines]


def write_csv(res, s, path):
    t, q = res["t"], res["q"]
    xl, xr, zl, zr = res["feet"]
    num = np.column_stack([t] + [q[0], q[1], q[2], q[3], q[4]]
                          + [res["com"][:, 0], res["com"][:, 1], res["zmp"], xl, xr, zl, zr])
    body = [f"{row[0]:.10g},{ph}," + ",".join(f"{v:.10g}" for v in row[1:])
            for row, ph in zip(num, res["phase"])]
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text("\n".join(header_lines(res, s) + [",".join(columns())] + body) + "\n")
    tmp.replace(path)


def read_csv(path):
    """(columns, phase array, numeric array without the phase column) of a trajectory file;
    InputError naming the file (and the line) when it is not one."""
    try:
        lines = Path(path).read_text(encoding="utf-8").splitlines()
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a trajectory file: not text (UTF-8 CSV)") from None
    i = 0
    while i < len(lines) and lines[i].startswith("#"):
        i += 1
    if i == len(lines):
        raise InputError(f"{path}: not a trajectory file: "
                         + ("empty" if not lines else "only comment lines, no column header"))
    cols = lines[i].split(",")
    rows, num = [], []
    for k, line in enumerate(lines[i + 1:], start=i + 2):
        if not line:
            continue
        r = line.split(",")
        try:
            if len(r) != len(cols):
                raise ValueError(f"{len(r)} columns, the header has {len(cols)}")
            num.append([float(v) for j, v in enumerate(r) if j != 1])
        except ValueError as e:
            raise InputError(f"{path}:{k}: not a trajectory row: {e}") from None
        rows.append(r)
    phase = np.array([r[1] for r in rows])
    return cols, phase, np.array(num)


# ----------------------------------------------------------------------------------------
# command line


def add_arguments(p):
    p.add_argument("--preset", choices=sorted(PRESETS), default="paper",
                   help="gait parameter set (default %(default)s); options below override it")
    p.add_argument("--step-length", type=positive_float, help="nominal step (foot-to-foot advance), m")
    p.add_argument("--steps", type=positive_int,
                   help="number of swings, including the start and stop steps and the closing step")
    p.add_argument("--distance", type=nonnegative_float,
                   help="CoM travel, m: sets the start and stop steps (0: half steps, the "
                   "default except for the paper preset)")
    p.add_argument("--step-period", type=positive_float, help="single + double support duration, s")
    p.add_argument("--ds-fraction", type=finite_float, help="double-support share of the step period")
    p.add_argument("--initial-ds", type=positive_float, help="standing (DS) time before the first step, s")
    p.add_argument("--final-ds", type=positive_float, help="standing (DS) time after the closing step, s")
    p.add_argument("--clearance", type=positive_float, help="swing-sole height at mid-swing, m")
    p.add_argument("--com-height-drop", type=finite_float,
                   help="hips lowered below the straight-leg stance (knee bend), m")
    p.add_argument("--zmp-offset", type=finite_float, default=0.02,
                   help="ZMP reference ahead of the ankle, m (default 0.02: centre of the sole)")
    p.add_argument("--rate", type=positive_float, default=1000.0, help="output sample rate, Hz")
    p.add_argument("--limit-margin", type=nonnegative_float, default=0.05,
                   help="required distance to every joint limit, rad")
    p.add_argument("--zmp-margin", type=nonnegative_float, default=0.01,
                   help="required ZMP distance to the support polygon's edges, m")
    p.add_argument("--min-knee", type=nonnegative_float, default=0.1,
                   help="required knee flexion (distance from the straight-knee singularity), rad")
    p.add_argument("--dynamics-filter", type=nonnegative_int, default=4,
                   help="passes of the multibody ZMP correction (Kajita 2003 section IV); "
                   "0: the LIPM preview plan only (default %(default)s)")
    p.add_argument("--config", type=existing_file,
                   help="robot configuration (default config/coman.yaml)")
    p.add_argument("--output", type=output_file,
                   help="CSV file to write, in an existing folder (nothing is written without it)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")


def params_from_args(args) -> GaitParams:
    base = dict(PRESETS[args.preset])
    overrides = []
    for k in base:
        v = getattr(args, k, None)
        if v is not None:
            base[k] = v
            overrides.append(k)
    if base["distance"] is not None and base["distance"] <= 0:
        base["distance"] = None  # --distance 0: half start and stop steps
    args.overrides = overrides
    p = GaitParams(**base, zmp_offset=args.zmp_offset, rate=args.rate,
                   limit_margin=args.limit_margin, zmp_margin=args.zmp_margin,
                   min_knee=args.min_knee, dynamics_filter=args.dynamics_filter)
    for name in ("step_period", "initial_ds", "final_ds", "rate"):
        if not getattr(p, name) > 0:
            raise InputError(f"--{name.replace('_', '-')} must be positive")
    if not 0.0 < p.ds_fraction < 1.0:
        raise InputError("--ds-fraction must be between 0 and 1")
    if p.step_length <= 0 or p.clearance <= 0:
        raise InputError("--step-length and --clearance must be positive")
    if p.dynamics_filter < 0:
        raise InputError("--dynamics-filter must be 0 or more")
    return p


def _print_text(s, written):
    print(f"preset {s['preset']}: {s['steps']} swings, advances "
          + " ".join(f"{a * 1000:.0f}" for a in s["step_advances_m"]) + " mm; "
          f"{s['duration_s']:g} s, CoM travel {s['com_travel_m']:.4f} m "
          f"({s['mean_speed_m_s']:.4f} m/s mean)")
    zr = s["com_z_range_m"]
    print(f"LIPM z_c {s['lipm_zc_m']:.4f} m (stance CoM {s['stance_com_z_m']:.4f} m), hips at "
          f"{s['hip_height_m']:.4f} m; CoM z {zr[0]:.4f}..{zr[1]:.4f} m")
    jl = s["joint_limit_margin"]
    print(f"joint-limit margin {jl['worst_rad']:.4f} rad ({jl['joint']} at {jl['t']:.3f} s; "
          f"required {jl['required_rad']}), min knee {s['min_knee_flexion']['rad']:.4f} rad")
    for k, v in s["zmp_margin"].items():
        if isinstance(v, dict):
            print(f"ZMP margin {k:<15} {v['worst_m'] * 1000:7.2f} mm at {v['t']:.3f} s "
                  f"({v['phase']})")
    print("max |q| rad: " + " ".join(f"{j} {v:.3f}" for j, v in s["max_abs_q_rad"].items()))
    print("switching times t_d: " + " ".join(f"{w['t_d']:g}({w['from']}->{w['to']})"
                                           for w in s["switching_times"]))
    print(f"written: {written}" if written else "nothing written (no --output)")


def run(args) -> int:
    p = params_from_args(args)
    models = load_models(args.config)
    try:
        res = plan(models, p)
        preset = args.preset + (f" (overridden: {', '.join(args.overrides)})"
                                if args.overrides else "")
        s, failures = summarise(res, models, preset)
    except PlanningError as e:
        if args.json:
            print(strict_json.dumps({"ok": False, "error": str(e)}, indent=2))
        print(f"coman trajectory: refused: {e}; nothing written", file=sys.stderr)
        return 1
    if failures:
        if args.json:
            print(strict_json.dumps({**s, "errors": failures, "written": None}, indent=2))
        for f in failures:
            print(f"coman trajectory: refused: {f}", file=sys.stderr)
        print("coman trajectory: nothing written", file=sys.stderr)
        return 1
    written = None
    if args.output:
        write_csv(res, s, args.output)
        written = str(args.output)
    s["written"] = written
    if args.json:
        print(strict_json.dumps(s, indent=2))
    else:
        _print_text(s, written)
    return 0
