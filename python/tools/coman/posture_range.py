"""`coman tune`'s check over the posture range a walk visits (issue 13), not only at the
stance the gains were tuned at.

Theorems 1/2 hold or fail for every posture at once (alpha bounds the gravity stiffness
over all postures; the dissipation conditions have no posture in them), so what changes
with the posture is the linearised closed loop: its eigenvalues at each posture must have
real parts below -eig_tol.  The postures: the `paper` walk's own (its trajectory's rows of
the phase, every STRIDE-th, in the model's link coordinates) and seeded postures within
0.3 rad of the stance with the knees flexed (as tests/python/test_gains_stability.py),
which cover the walk's neighbourhood inside the joint limits.  The first posture of each
phase where a controller's set is unstable is reported with its phase, controller and
angles; `coman tune` then exits 1 and writes nothing."""
from __future__ import annotations

import numpy as np

from . import _core
from .linear_analysis import max_real_eig

RANDOM_POSTURES = 150      # seeded postures per phase
RADIUS = 0.3               # rad about the stance
SEED = 1
TRAJECTORY_STRIDE = 50     # every 50th row (50 ms) of the walk's phase rows


def random_postures(model, n=RANDOM_POSTURES, radius=RADIUS, seed=SEED) -> list:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        q = rng.uniform(-radius, radius, model.dof)
        q[1] = abs(q[1])                 # a knee flexed (its limit is -10 deg)
        if model.dof == 6:
            q[4] = abs(q[4])
        out.append(q)
    return out


def walk_postures(models, preset="paper", stride=TRAJECTORY_STRIDE) -> dict:
    """{phase: [link-coordinate postures]} of the preset's trajectory (planned here)."""
    from . import trajectory
    res = trajectory.plan(models, trajectory.GaitParams(**trajectory.PRESETS[preset]))
    q, names = np.asarray(res["q"][0]), np.asarray(res["phase"])
    out = {}
    for phase in ("DS", "LSS", "RSS"):
        m = models.model(phase)
        St = m.S.T
        counts = St.sum(axis=1)
        rows = q[names == phase][::stride]
        out[phase] = [(St @ r) / counts for r in rows]
    return out


def postures(models, phase: str, walk: dict | None) -> list:
    pts = list(walk.get(phase, [])) if walk else []
    return pts + random_postures(models.model(phase))


def worst_posture(models, controller: str, phase: str, gains: dict, walk: dict | None) -> tuple:
    """(worst max Re(eig), the posture where, number of postures) of one phase's set."""
    m = models.model(phase)
    pts = postures(models, phase, walk)
    worst, where = -np.inf, None
    for q in pts:
        e = max_real_eig(_core.closed_loop(m, controller, gains, q)[0])
        if e > worst:
            worst, where = e, q
    return float(worst), where, len(pts)


def check(models, controller: str, gains_by_phase: dict, walk: dict | None, eig_tol: float = 1e-6) -> dict:
    """Per phase: the worst max Re(eig) over the postures and where; 'failures' lists the
    phases whose set is unstable somewhere ({phase, controller, posture, max_real_eig})."""
    report = {"postures": {}, "failures": []}
    for phase in ("DS", "RSS", "LSS"):
        worst, where, count = worst_posture(models, controller, phase, gains_by_phase[phase], walk)
        report["postures"][phase] = {"count": count, "worst_max_real_eig": float(worst),
                                     "worst_posture": np.asarray(where).tolist()}
        if not worst < -eig_tol:
            report["failures"].append({"phase": phase, "controller": controller,
                                       "posture": np.asarray(where).tolist(), "max_real_eig": float(worst)})
    return report


def failure_text(f: dict, model_labels=None) -> str:
    q = ", ".join(f"{x:+.3f}" for x in f["posture"])
    return (f"{f['phase']} controller {f['controller']}: unstable at posture q = ({q}) rad "
            f"(max Re(eig) {f['max_real_eig']:.3g} 1/s)")


def print_summary(report: dict) -> None:
    pr = report.get("posture_range")
    if not pr:
        return
    print("\nposture range (the paper walk's postures and seeded postures within 0.3 rad of the stance):")
    for phase, p in pr["postures"].items():
        q = ", ".join(f"{x:+.3f}" for x in p["worst_posture"])
        print(f"  {phase}: {p['count']} postures, worst max Re(eig) {p['worst_max_real_eig']:.4g} 1/s at q = ({q})"
              + ("  UNSTABLE" if p["worst_max_real_eig"] >= 0 else ""))
