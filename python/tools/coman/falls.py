"""Falls in a coman_daemon log: when the robot fell, in which step of the walk, and why, from
what the log holds (docs/experiments.md "Falls").

When: the first tick at which the daemon latched FAULT_FALL, the simulated robot's own fall
(the sim HAL reports its plant's fall truth, the upper body past the fall bounds; the loop
then goes safe).  Logs without that bit (older ones) show a fallen simulated plant as a
sensor stream that stopped (the plant no longer steps) with FAULT_SENSOR_STALE; that tick is
used then.  A robot log has neither: the robot has no fall detector.

Where: the phases the controller went through (walk_state_t.phase), counted from the start
of the walk: phase index 0 is the initial double support, 1 swing 1, 2 the double support
after it, and so on.

Why, from the log only:
- control stopped: a fault that forces safe mode latched before the fall (a joint past its
  limit, a sensor fault, ...): the robot fell unpowered;
- CoP at an edge: every loaded foot's CoP, from its own FT sensor, within EDGE_TOL of the
  same edge of its sole (heel or toe) without a break longer than EDGE_GAP up to the fall:
  the foot rolled about that edge (heel: backwards, toe: forwards);
- slip: a flat loaded foot (CoP inside the sole) whose tangential force reaches the friction
  coefficient times its normal force (the friction is the plant's, an input: default 0.9,
  the contact plant's);
- joint limit: a joint within JOINT_LIMIT_TOL of its URDF limit;
- unknown otherwise.
The cause reported is the control stop if there was one, else the one that began first in
the window before the fall; all that were found are listed."""
from __future__ import annotations

import numpy as np

from . import DRIVES, _core
from .msgs import controller_status_t, operator_command_t

# The sole about the ankle, m: the paper's 140 mm DS polygon, 50 mm behind and 90 mm ahead
# (coman/core/cop.hpp SupportPolygon, docs/parameters.md).
HEEL, TOE = _core.SOLE_HEEL_X, _core.SOLE_TOE_X   # the sole polygon (cpp/core/.../sole.hpp)
EDGE_TOL = 0.005        # m: a CoP this close to an edge is on it (the FT noise is ~1 mm)
EDGE_GAP = 0.02         # s: shorter breaks do not end a stay on an edge
EDGE_MIN = 0.05         # s on an edge before the fall for it to count as the cause
LOADED = 0.1            # fraction of the robot's weight a foot must carry to count
WINDOW = 0.5            # s before the fall searched for slip and joint limits
JOINT_LIMIT_TOL = 0.005 # rad
FRICTION = 0.9          # the contact plant's Coulomb coefficient (docs/sim.md)

FAULT_FALL = controller_status_t.FAULT_FALL
FAULT_STALE = controller_status_t.FAULT_SENSOR_STALE
SAFE = operator_command_t.MODE_SAFE
WALK = operator_command_t.MODE_WALK
PHASES = ("DS", "LSS", "RSS")
FAULT_NAMES = {getattr(controller_status_t, n): n for n in dir(controller_status_t) if n.startswith("FAULT_")}
# Faults that stop control (safety_policy.hpp: reaction Safe or E-stop), FAULT_FALL aside.
STOPPING = (controller_status_t.FAULT_SENSOR_NONFINITE | FAULT_STALE | controller_status_t.FAULT_ESTOP
            | controller_status_t.FAULT_HAL_WRITE | controller_status_t.FAULT_CONTROLLER
            | controller_status_t.FAULT_JOINT_BEYOND_LIMIT | controller_status_t.FAULT_SENSOR_JUMP
            | controller_status_t.FAULT_FT_RANGE | controller_status_t.FAULT_PLANT
            | controller_status_t.FAULT_DRIVER)


def fault_names(bits: int) -> list:
    return [name for b, name in sorted(FAULT_NAMES.items()) if bits & b]


class Geometry:
    """What the analysis needs of the robot: the FT sensor's offset from the sole point under
    the ankle (foot frame), the weight and the joint limits (drive order)."""

    def __init__(self, models=None):
        from . import load_models
        models = models or load_models()
        lss = models.model("LSS")   # rooted at the left sole; its order is the drive order
        zero = np.zeros(6)
        self.sensor = np.asarray(lss.frame_position("l_ft_sensor", zero)) - np.asarray(lss.frame_position("l_sole", zero))
        self.weight = lss.total_mass * lss.gravity_constant
        self.lower, self.upper = np.asarray(lss.lower), np.asarray(lss.upper)


_GEOMETRY = None


def geometry() -> Geometry:
    global _GEOMETRY
    if _GEOMETRY is None:
        _GEOMETRY = Geometry()
    return _GEOMETRY


def foot_cop(ft: np.ndarray, geo: Geometry):
    """Per tick: the CoP on the sole line in the foot frame (m from the ankle, NaN when the
    foot carries less than LOADED of the weight), the normal and the tangential force (N)."""
    fx, fz, ty = ft[:, 0], ft[:, 2], ft[:, 4]
    loaded = np.isfinite(fz) & (fz > LOADED * geo.weight)
    with np.errstate(invalid="ignore", divide="ignore"):
        x = geo.sensor[0] - (ty + geo.sensor[1] * fx) / fz
    return np.where(loaded, x, np.nan), fz, fx


def fall_tick(run):
    """(index of the fall tick, how it was found) or None."""
    if not run.status:
        return None
    st_t = np.array([1e-6 * s.utime for s in run.status])
    flags = np.array([int(s.fault_flags) for s in run.status])
    fell = np.nonzero(flags & FAULT_FALL)[0]
    if fell.size:
        k = fell[0]
        after = st_t[k - 1] if k > 0 else -np.inf
        win = np.nonzero((run.t > after) & (run.t <= st_t[k] + 1e-9))[0]
        for i in win:   # the tick the fall sent the loop into safe mode
            if run.mode[i] == SAFE and (i == 0 or run.mode[i - 1] != SAFE):
                return int(i), "FAULT_FALL"
        # already safe for another reason: the status that first showed it
        return int(min(np.searchsorted(run.t, st_t[k] - 1e-9), len(run.t) - 1)), "FAULT_FALL"
    stale = np.nonzero(flags & FAULT_STALE)[0]
    if stale.size:
        # the sensor stream froze: the last new frame (the plant's state as it fell), repeated
        # up to that status
        end = int(min(np.searchsorted(run.t, st_t[stale[0]] + 1e-9), len(run.t)))
        moving = np.nonzero(np.any(run.q[1:end] != run.q[:end - 1], axis=1))[0]
        i = int(moving[-1] + 1) if moving.size else 0
        if i + 1 < end and np.all(run.q[i + 1:end] == run.q[i]):
            return i, "sensor stream stopped (FAULT_SENSOR_STALE)"
    return None


def step_of(run, i: int) -> dict:
    """Where tick i is in the walk: phase, its index since the walk began, the swing count."""
    walk = np.nonzero(run.mode == WALK)[0]
    ph = int(run.phase[i])
    if walk.size == 0 or walk[0] > i:
        mode = int(run.mode[max(i - 1, 0)])
        names = {v: n[5:].lower() for n, v in vars(operator_command_t).items() if n.startswith("MODE_")}
        return {"phase": PHASES[ph], "phase_index": None, "swing": None,
                "step": f"{names.get(mode, '?')} mode, {PHASES[ph]}"}
    seq = run.phase[walk[0]:i + 1]
    changes = np.nonzero(np.diff(seq) != 0)[0] + 1
    swings = int(np.count_nonzero(seq[changes] != 0))
    if ph != 0:
        label = f"swing {swings} ({PHASES[ph]}, {'right' if ph == 1 else 'left'} foot swinging)"
    else:
        label = "initial double support" if swings == 0 else f"double support after swing {swings}"
    return {"phase": PHASES[ph], "phase_index": int(len(changes)), "swing": swings, "step": label}


def _edge_state(cl, cr):
    """Per tick: 'heel' / 'toe' when every loaded foot's CoP is on that edge, 'inside',
    or '' when no foot is loaded."""
    heel = lambda c: np.isnan(c) | (c <= HEEL + EDGE_TOL)
    toe = lambda c: np.isnan(c) | (c >= TOE - EDGE_TOL)
    any_loaded = np.isfinite(cl) | np.isfinite(cr)
    out = np.full(len(cl), "inside", dtype=object)
    out[heel(cl) & heel(cr)] = "heel"
    out[toe(cl) & toe(cr)] = "toe"
    out[~any_loaded] = ""
    return out


def analyse(run, friction: float = FRICTION, geo: Geometry | None = None) -> dict | None:
    """The fall of a run (None when it did not fall): time, step, cause and the evidence."""
    found = fall_tick(run)
    if found is None:
        return None
    geo = geo or geometry()
    i, how = found
    t = run.t
    out = {"time_s": float(t[i]), "detected_by": how, **step_of(run, i)}
    walk = np.nonzero(run.mode == WALK)[0]
    out["walk_time_s"] = float(t[i] - t[walk[0]]) if walk.size and walk[0] <= i else None
    causes = []
    # Control stopped before the fall (safe mode from another fault).
    safe_before = np.nonzero(run.mode[:i] == SAFE)[0]
    if safe_before.size:
        k0 = int(safe_before[0])
        bits = 0
        for s in run.status:
            if 1e-6 * s.utime >= t[k0] - 1e-9:
                bits = int(s.fault_flags) & STOPPING
                break
        names = fault_names(bits)
        causes.append({"cause": "joint_limit" if bits & controller_status_t.FAULT_JOINT_BEYOND_LIMIT
                       else "control_stopped", "onset_s": float(t[k0]), "faults": names,
                       "text": f"control had stopped at {t[k0]:.3f} s ({', '.join(names) or 'safe mode'}): "
                               "the robot fell unpowered"})
    cl, fzl, fxl = foot_cop(run.ft_left, geo)
    cr, fzr, fxr = foot_cop(run.ft_right, geo)
    # CoP at an edge, up to the fall.
    state = _edge_state(cl[:i + 1], cr[:i + 1])
    loaded = np.nonzero(state != "")[0]
    edge, onset = None, None
    if loaded.size and state[loaded[-1]] in ("heel", "toe"):
        edge = state[loaded[-1]]
        seen = loaded[-1]
        for k in range(loaded[-1], -1, -1):
            if state[k] == edge:
                seen = k
            elif t[seen] - t[k] > EDGE_GAP:
                break
        onset = int(seen)
        if t[loaded[-1]] - t[onset] >= EDGE_MIN:
            where = step_of(run, onset)
            causes.append({"cause": f"cop_{edge}_edge", "onset_s": float(t[onset]), "onset_step": where["step"],
                           "text": f"CoP on the {edge} edge of the support polygon from {t[onset]:.3f} s "
                                   f"({where['step']}): the foot rolled "
                                   f"{'back onto its heel' if edge == 'heel' else 'forward onto its toe'}"})
    win = (t > t[i] - WINDOW) & (np.arange(len(t)) <= i)
    # Slip: a flat loaded foot whose friction demand reaches the friction coefficient.
    ratio = np.full(len(t), 0.0)
    for c, fz, fx in ((cl, fzl, fxl), (cr, fzr, fxr)):
        flat = np.isfinite(c) & (c > HEEL + EDGE_TOL) & (c < TOE - EDGE_TOL)
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = np.maximum(ratio, np.where(flat, np.abs(fx) / fz, 0.0))
    peak = int(np.argmax(np.where(win, ratio, -1.0)))
    slips = np.nonzero(win & (ratio >= friction))[0]
    if slips.size:
        causes.append({"cause": "slip", "onset_s": float(t[slips[0]]),
                       "text": f"a flat foot slipped from {t[slips[0]]:.3f} s (tangential force "
                               f"{ratio[peak]:.2f} x normal, friction {friction:g})"})
    # Joint limits (the log's link positions against the URDF limits).
    margin = np.minimum(run.q - geo.lower, geo.upper - run.q)
    m_win = np.where(win[:, None], margin, np.inf)
    j_tick, j = np.unravel_index(int(np.argmin(m_win)), m_win.shape)
    at_limit = np.nonzero(win & (margin.min(axis=1) <= JOINT_LIMIT_TOL))[0]
    if at_limit.size and not any(c["cause"] == "joint_limit" for c in causes):
        causes.append({"cause": "joint_limit", "onset_s": float(t[at_limit[0]]),
                       "text": f"{DRIVES[int(j)]} at its limit from {t[at_limit[0]]:.3f} s"})
    stopped = [c for c in causes if "faults" in c]   # control had stopped: that comes first
    primary = stopped[0] if stopped else (min(causes, key=lambda c: c["onset_s"]) if causes else None)
    out["cause"] = primary["cause"] if primary else "unknown"
    out["cause_text"] = primary["text"] if primary else "no CoP edge, slip, joint limit or fault found before the fall"
    out["onset_s"] = primary["onset_s"] if primary else None
    out["onset_step"] = step_of(run, int(np.searchsorted(t, primary["onset_s"])))["step"] if primary else None
    out["direction"] = {"cop_heel_edge": "backward", "cop_toe_edge": "forward"}.get(out["cause"])
    out["causes"] = causes
    out["evidence"] = {
        "edge": edge, "edge_since_s": float(t[onset]) if onset is not None else None,
        "max_friction_ratio": float(ratio[peak]) if win.any() else None, "friction_assumed": friction,
        "closest_joint_to_limit": DRIVES[int(j)], "joint_limit_margin_rad": float(margin[j_tick, j]),
        "faults_at_fall": fault_names(next((int(s.fault_flags) for s in run.status
                                            if 1e-6 * s.utime >= t[i] - 1e-9), 0)),
    }
    return out


def walked(run, fall: dict | None) -> dict:
    """Time and distance walked: from the first walk tick to the fall (or the last walk
    tick); the distance is the trajectory's CoM travel over that time (com_x_d)."""
    walk = np.nonzero(run.mode == WALK)[0]
    if walk.size == 0:
        return {"time_walked_s": None, "distance_walked_m": None}
    end = walk[-1]
    if fall is not None:
        end = min(end, int(np.searchsorted(run.t, fall["time_s"] - 1e-9)))
    end = max(end, walk[0])
    return {"time_walked_s": float(run.t[end] - run.t[walk[0]]),
            "distance_walked_m": float(run.com_x_d[end] - run.com_x_d[walk[0]])}
