"""Per-joint tuning of controllers A (PDD) and C (PD) by the Routh-Hurwitz criterion, as the
paper's section 6.1 tuned them, for a bandwidth and a damping target per joint.

Each joint is taken alone about the stance (its diagonal inertia M, link friction N and
gravity stiffness G = d tau_g/dq; its drives lumped: in double support two drives with equal
gains act as one motor of twice the inertia, damping, stiffness and voltage gain).  With
V = K_m1 (theta_d - theta) + K_m2 (thetadot_d - thetadot) + K_j2 (qdot_d - qdot) the closed
loop's characteristic polynomial is the quartic

    c(s) = (J s^2 + (D + K K_m2) s + P + K K_m1)(M s^2 + N s + P - G) - P^2 + P K K_j2 s,

affine in the three gains, and with the set-point reference (the bandwidth input of Tables
6-8) the numerator is a constant, so |H(jw)/H(0)| = c(0)/|c(jw)| and the -3 dB frequency is
the smallest positive root of the polynomial |c(jw)|^2 - 2 c(0)^2 in w.

Design: a dominant pair s^2 + 2 zeta w s + w^2 is made a factor of c(s) (two linear
equations in K_m1, K_m2); for A the link-velocity gain K_j2 is the one, within the
dissipation bound of Theorem 1/2 (gamma > 0), that maximises the smallest damping ratio of the
four poles; w is then found so that the joint's -3 dB frequency is the target.  The Routh
array of c(s) (all first-column entries > 0) is the stability verdict of each joint.  Where
the Theorem 1/2 stiffness condition lambda_min(T) > alpha needs a larger K_m1 than the
bandwidth target gives, K_m1 is held at that bound and the bandwidth is met with the damping
(K_m2) instead.  The coupled model then corrects each joint's target by the bandwidth it
actually reaches (a few fixed-point iterations)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.optimize as so


@dataclass
class JointPlant:
    """One joint alone about a configuration: link M, N, G; its drives lumped (P, J, D, K)."""
    M: float
    N: float
    G: float
    P: float
    J: float
    D: float
    K: float
    drives: int = 1

    def parts(self):
        """c(s) = c0 + K_m1 ca + K_m2 cb + K_j2 cc (numpy coefficient arrays, highest first)."""
        M, N, G, P, J, D, K = self.M, self.N, self.G, self.P, self.J, self.D, self.K
        link = np.array([M, N, P - G])
        c0 = np.polymul([J, D, P], link) - np.array([0, 0, 0, 0, P * P])
        ca = K * np.concatenate([[0, 0], link])
        cb = K * np.concatenate([[0], link, [0]])
        cc = np.array([0, 0, 0, P * K, 0])
        return c0, ca, cb, cc

    def poly(self, km1, km2, kj2=0.0):
        c0, ca, cb, cc = self.parts()
        return c0 + km1 * ca + km2 * cb + kj2 * cc

    def kj2_bound(self, km2):
        """Largest |K_j2| (V s/rad, per drive) with the dissipation condition of Theorem 1
        (one drive: N (D + K K_m2) > (K K_j2)^2 / 4) or Theorem 2's full form (two drives of
        one joint: N (D_h + K_h K_m2) > (K_h K_j2)^2 / 2, per drive values)."""
        k, d = self.K / self.drives, self.D / self.drives
        if self.drives == 1:
            return 2.0 * np.sqrt(self.N * (d + k * km2)) / k
        return np.sqrt(2.0 * self.N * (d + k * km2)) / k


def joint_plants(model, q=None) -> list[JointPlant]:
    """The model's joints (model coordinates) as JointPlants about q (default the stance)."""
    q = np.zeros(model.dof) if q is None else np.asarray(q, float)
    M = np.asarray(model.mass_matrix(q))
    G = np.asarray(model.gravity_jacobian(q))
    S = np.asarray(model.S)
    N = np.asarray(model.N)
    P, J, D, K = (np.asarray(v) for v in (model.P, model.J, model.D, model.KVT))
    out = []
    for j in range(model.dof):
        h = np.nonzero(S[:, j] > 0.5)[0]
        out.append(JointPlant(float(M[j, j]), float(N[j]), float(G[j, j]), float(P[h].sum()),
                              float(J[h].sum()), float(D[h].sum()), float(K[h].sum()), len(h)))
    return out


def routh_first_column(coeffs) -> np.ndarray:
    """First column of the Routh array of a polynomial (highest power first); the polynomial
    is Hurwitz iff every entry is > 0 (leading coefficient > 0).  A zero pivot gives -inf
    (not Hurwitz; the epsilon method is not needed for a verdict)."""
    c = np.asarray(coeffs, float)
    n = len(c)
    rows = [c[0::2].copy(), c[1::2].copy()]
    width = len(rows[0])
    rows = [np.pad(r, (0, width - len(r))) for r in rows]
    for _ in range(n - 2):
        a, b = rows[-2], rows[-1]
        if b[0] == 0:
            return np.concatenate([[r[0] for r in rows], [-np.inf]])
        new = np.zeros(width)
        for k in range(width - 1):
            new[k] = (b[0] * a[k + 1] - a[0] * b[k + 1]) / b[0]
        rows.append(new)
    return np.array([r[0] for r in rows])


def hurwitz(coeffs) -> bool:
    return bool(np.all(routh_first_column(coeffs) > 0))


def bandwidth_hz(poly) -> float:
    """-3 dB frequency (Hz) of a constant-numerator loop with denominator `poly`: the smallest
    positive root of |poly(jw)|^2 - 2 poly(0)^2 (exact, no frequency sweep)."""
    p = np.asarray(poly, float)
    deg = len(p) - 1
    pc = np.array([p[k] * (1j) ** (deg - k) for k in range(len(p))])   # poly(j w) in w
    mag2 = np.real(np.polymul(pc, np.conj(pc)))
    mag2[-1] -= 2.0 * p[-1] ** 2
    r = np.roots(mag2)
    pos = [x.real for x in r if abs(x.imag) < 1e-7 * max(1.0, abs(x)) and x.real > 0]
    return min(pos) / (2 * np.pi) if pos else float("nan")


def damping_ratios(poly) -> np.ndarray:
    r = np.roots(poly)
    return -r.real / np.abs(r)


def place_pair(jp: JointPlant, w: float, zeta: float, kj2: float = 0.0):
    """(K_m1, K_m2) making s^2 + 2 zeta w s + w^2 a factor of c(s) for the given K_j2."""
    c0, ca, cb, cc = jp.parts()
    s0 = w * complex(-zeta, np.sqrt(max(0.0, 1.0 - zeta * zeta)))
    rhs = -(np.polyval(c0, s0) + kj2 * np.polyval(cc, s0))
    va, vb = np.polyval(ca, s0), np.polyval(cb, s0)
    A = np.array([[va.real, vb.real], [va.imag, vb.imag]])
    km1, km2 = np.linalg.solve(A, np.array([rhs.real, rhs.imag]))
    return float(km1), float(km2)


KM2_FLOOR = 0.05     # V s/rad: the smallest motor-velocity gain a design uses (the loader needs > 0)


@dataclass
class JointDesign:
    km1: float
    km2: float
    kj2: float
    bandwidth_hz: float
    min_damping: float
    routh: list
    held_at_bound: bool = False     # K_m1 held at the Theorem 1/2 stiffness bound
    km2_at_floor: bool = False      # the placement needed K_m2 <= 0; K_m2 at KM2_FLOOR


def _best_kj2(jp, solve_for_kj2, use_kj2):
    """(km1, km2, kj2) with the K_j2 (within the dissipation bound, 90 %) that maximises the
    smallest damping ratio; solve_for_kj2(kj2) -> (km1, km2)."""
    if not use_kj2:
        a, b = solve_for_kj2(0.0)
        return a, b, 0.0
    best = None
    for kj2 in np.linspace(-3.0, 3.0, 25):
        a, b = solve_for_kj2(kj2)
        if not (a > 0 and b > 0) or abs(kj2) > 0.9 * jp.kj2_bound(b):
            continue
        p = jp.poly(a, b, kj2)
        if not hurwitz(p):
            continue
        z = float(damping_ratios(p).min())
        if best is None or z > best[0]:
            best = (z, a, b, kj2)
    if best is None:
        a, b = solve_for_kj2(0.0)
        return a, b, 0.0
    return best[1], best[2], best[3]


def _design(jp, a, b, c, held=False):
    p = jp.poly(a, b, c)
    return JointDesign(a, b, c, bandwidth_hz(p), float(damping_ratios(p).min()),
                       routh_first_column(p).tolist(), held)


def _kj2_for(jp, a, b, use_kj2):
    """The K_j2 within 90 % of the dissipation bound that maximises the smallest damping ratio
    for fixed K_m1 = a, K_m2 = b (0 for controller C)."""
    if not use_kj2:
        return 0.0
    best = None
    for kj2 in np.linspace(-0.9, 0.9, 19) * jp.kj2_bound(b):
        p = jp.poly(a, b, kj2)
        if hurwitz(p):
            z = float(damping_ratios(p).min())
            if best is None or z > best[0]:
                best = (z, kj2)
    return best[1] if best else 0.0


def _design_km1(jp, f_target, km1_min, use_kj2):
    """K_m2 at its floor, K_m1 (>= km1_min) found for the bandwidth target."""
    b = KM2_FLOOR

    def bw_a(a):
        c = _kj2_for(jp, a, b, use_kj2)
        p = jp.poly(a, b, c)
        return (bandwidth_hz(p) if hurwitz(p) else float("nan")), c

    lo = max(km1_min, 1e-3)
    if km1_min > 0 and bw_a(km1_min)[0] > f_target:
        return _design_km2(jp, f_target, km1_min, use_kj2)     # even the bound is too fast
    as_ = np.logspace(np.log10(lo), np.log10(max(lo * 2, 400.0)), 60)
    vals = [bw_a(a) for a in as_]
    for k in range(len(as_) - 1):
        f0, f1 = vals[k][0], vals[k + 1][0]
        if np.isfinite(f0) and np.isfinite(f1) and (f0 - f_target) * (f1 - f_target) <= 0:
            a = so.brentq(lambda a: bw_a(a)[0] - f_target, as_[k], as_[k + 1], xtol=1e-10)
            d = _design(jp, a, b, bw_a(a)[1], held=a <= km1_min * (1 + 1e-9))
            d.km2_at_floor = True
            return d
    ok = [(abs(np.log(v[0] / f_target)), a, v[1]) for a, v in zip(as_, vals) if np.isfinite(v[0])]
    if not ok:
        raise ValueError("no admissible gains for this joint")
    _, a, c = min(ok, key=lambda x: x[0])
    d = _design(jp, a, b, c, held=a <= km1_min * (1 + 1e-9))
    d.km2_at_floor = True
    return d


def design_joint(jp: JointPlant, f_target: float, zeta: float, km1_min: float,
                 use_kj2: bool) -> JointDesign:
    """Gains of one joint meeting f_target (Hz) with the dominant pair's damping ratio zeta,
    K_m1 >= km1_min (the stiffness bound), K_m2 > 0 and a Hurwitz quartic.  Where the
    bandwidth cannot be reached the closest admissible design is returned (its bandwidth
    says by how much)."""
    def at_w(w):
        return _best_kj2(jp, lambda kj2: place_pair(jp, w, zeta, kj2), use_kj2)

    def bw_w(w):
        a, b, c = at_w(w)
        if not (a > 0 and b > 0) or not hurwitz(jp.poly(a, b, c)):
            return float("nan"), (a, b, c)
        return bandwidth_hz(jp.poly(a, b, c)), (a, b, c)

    ws = 2 * np.pi * np.logspace(np.log10(0.2), np.log10(12.0), 40)
    vals = [bw_w(w) for w in ws]
    best = None
    for k in range(len(ws) - 1):
        f0, f1 = vals[k][0], vals[k + 1][0]
        if np.isfinite(f0) and np.isfinite(f1) and (f0 - f_target) * (f1 - f_target) <= 0:
            w = so.brentq(lambda w: bw_w(w)[0] - f_target, ws[k], ws[k + 1], xtol=1e-10)
            best = bw_w(w)[1]
            break
    if best is None:
        # The placement needs K_m2 <= 0: the motor damping D (it carries the back-EMF) alone
        # damps more than the target.  K_m2 at its floor, K_m1 sets the bandwidth; the
        # damping ratio comes out above the target.
        return _design_km1(jp, f_target, km1_min, use_kj2)
    a, b, c = best
    if a >= km1_min:
        return _design(jp, a, b, c)
    return _design_km2(jp, f_target, km1_min, use_kj2)


def _design_km2(jp, f_target, a, use_kj2):
    """The stiffness bound binds: K_m1 held at it (a), the bandwidth met with K_m2 (more
    damping lowers it), K_j2 chosen for the best damping for each K_m2."""
    def bw_b(b):
        c = _kj2_for(jp, a, b, use_kj2)
        p = jp.poly(a, b, c)
        return (bandwidth_hz(p) if hurwitz(p) else float("nan")), c

    bs = np.logspace(np.log10(KM2_FLOOR), 1.5, 60)
    vals = [bw_b(b) for b in bs]
    for k in range(len(bs) - 1):
        f0, f1 = vals[k][0], vals[k + 1][0]
        if np.isfinite(f0) and np.isfinite(f1) and (f0 - f_target) * (f1 - f_target) <= 0:
            b = so.brentq(lambda b: bw_b(b)[0] - f_target, bs[k], bs[k + 1], xtol=1e-10)
            return _design(jp, a, b, bw_b(b)[1], held=True)
    ok = [(abs(np.log(v[0] / f_target)), b, v[1]) for b, v in zip(bs, vals) if np.isfinite(v[0])]
    if not ok:
        raise ValueError("no admissible gains for this joint")
    _, b, c = min(ok, key=lambda x: x[0])
    return _design(jp, a, b, c, held=True)


def stiffness_bound_km1(model, alpha: float, margin: float = 0.02) -> float:
    """Smallest uniform K_m1 (V/rad) with lambda_min(T) > (1 + margin) alpha (Theorem 1 / 2;
    T is block-diagonal per joint and P equal on every drive, so one bound serves all)."""
    def lam(k):
        return float(np.linalg.eigvalsh(model.stiffness_matrix(np.full(6, k))).min())
    target = (1.0 + margin) * alpha
    lo, hi = 0.0, 1.0
    while lam(hi) <= target:
        hi *= 2.0
        if hi > 1e5:
            raise ValueError(f"lambda_min(T) cannot exceed alpha = {alpha:.4g} for any K_m1")
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if lam(mid) <= target else (lo, mid)
    return hi


def drive_gains(model, designs, controller: str) -> dict:
    """Per-drive gains (drive order) from per-joint designs (model coordinates)."""
    S = np.asarray(model.S)
    g = {"K_m1": np.zeros(6), "K_m2": np.zeros(6)}
    if controller == "A":
        g["K_j2"] = np.zeros(6)
    for h in range(6):
        d = designs[int(np.argmax(S[h]))]
        g["K_m1"][h], g["K_m2"][h] = d.km1, d.km2
        if controller == "A":
            g["K_j2"][h] = d.kj2
    return g


def tune_phase(model, controller: str, target_hz, zeta, km1_min: float, iters: int = 14,
               tol: float = 0.02):
    """Per-joint Routh designs for `target_hz` (per joint, model coordinates) on the
    decoupled joints, each joint's design target then corrected by the bandwidth the coupled
    linearised model reaches (fixed point f_design <- f_design * target / reached).  Returns
    (drive-order gains, per-joint designs, coupled bandwidths per joint)."""
    from .linear_analysis import link_bandwidths_hz
    target = np.asarray(target_hz, float)
    zeta = np.broadcast_to(np.asarray(zeta, float), target.shape)
    plants = joint_plants(model)
    f_design = target.copy()
    best = None
    for _ in range(iters):
        designs = [design_joint(jp, f, z, km1_min, controller == "A")
                   for jp, f, z in zip(plants, f_design, zeta)]
        g = drive_gains(model, designs, controller)
        bw = link_bandwidths_hz(model, controller, g)
        err = float(np.nanmax(np.abs(np.log(bw / target)))) if np.all(np.isfinite(bw)) else np.inf
        if best is None or err < best[0]:
            best = (err, g, designs, bw)
        if err < tol:
            break
        f_design = f_design * np.clip(target / bw, 0.7, 1.4) ** 0.8   # damped: the joints interact
    return best[1], best[2], best[3]
