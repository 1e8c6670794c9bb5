"""The stability of walk.gain_blend (issue 13; cpp/daemon/gain_blend.hpp, docs/controllers.md
"The gain blend"): the double-support law runs, near each end of a double support, with the
gains K(s) = K_DS + s (K_SS - K_DS), s in [0, 1], of the single support next to it (LSS or
RSS, per drive, the same drive order).  Each K(s) is a constant gain set on the DS model while
the blend is frozen; this checks that the linearised DS closed loop with it is stable over the
postures `coman tune` checks (posture_range: the paper walk's DS postures and seeded ones
within 0.3 rad of the stance), for every controller and s on a grid.

    python -m coman.gain_blend [--steps 11] [--json]

The frozen-gain check is the whole argument only for slow blends; the blend lasts
walk.gain_blend seconds and then holds a verified set, so it can delay but not destabilise
(docs/controllers.md gives the energy bound)."""
from __future__ import annotations

import argparse
import sys

import numpy as np

from . import _core, gains_io, load_models, posture_range, strict_json
from .linear_analysis import max_real_eig

GAINS = ("K_m1", "K_m2", "K_j1", "K_j2")


def blend(ds: dict, ss: dict, s: float) -> dict:
    """K_DS + s (K_SS - K_DS), gain by gain (gain_blend.hpp blend_gains)."""
    return {k: (np.asarray(ds[k], float) + s * (np.asarray(ss[k], float) - np.asarray(ds[k], float))).tolist()
            for k in GAINS}


def check(models=None, gains=None, controllers=("A", "B", "C"), steps=11, walk=None, eig_tol=1e-6) -> dict:
    """{controller: {SS phase: {"worst_max_real_eig", "at_s", "posture"}}} over s in
    linspace(0, 1, steps) and the DS postures; "stable": every entry below -eig_tol."""
    models = models or load_models()
    gains = gains or gains_io.load()
    walk = posture_range.walk_postures(models) if walk is None else walk
    ds = models.model("DS")
    pts = posture_range.postures(models, "DS", walk)
    out, stable = {}, True
    for c in controllers:
        out[c] = {}
        for ss in ("LSS", "RSS"):
            worst, at_s, where = -np.inf, None, None
            for s in np.linspace(0.0, 1.0, steps):
                g = blend(gains["DS"][c], gains[ss][c], float(s))
                for q in pts:
                    e = max_real_eig(_core.closed_loop(ds, c, g, q)[0])
                    if e > worst:
                        worst, at_s, where = e, float(s), np.asarray(q).tolist()
            out[c][ss] = {"worst_max_real_eig": float(worst), "at_s": at_s, "posture": where}
            stable = stable and worst < -eig_tol
    return {"postures": len(pts), "steps": steps, "controllers": out, "stable": stable}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m coman.gain_blend", description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=11, help="points of s in [0, 1] (default 11)")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    if a.steps < 2:
        print("python -m coman.gain_blend: --steps: expected at least 2", file=sys.stderr)
        return 2
    r = check(steps=a.steps)
    if a.json:
        print(strict_json.dumps(r, indent=1))
        return 0 if r["stable"] else 1
    print(f"DS model, gains K_DS + s (K_SS - K_DS), s on {a.steps} points of [0, 1], {r['postures']} DS postures:")
    print("  controller  towards  worst max Re(eig) 1/s  at s")
    for c, by in r["controllers"].items():
        for ss, e in by.items():
            print(f"  {c:>10}  {ss:>7}  {e['worst_max_real_eig']:21.4g}  {e['at_s']:.1f}"
                  + ("" if e["worst_max_real_eig"] < 0 else "  UNSTABLE"))
    print("stable along every blend" if r["stable"] else "NOT stable along every blend")
    return 0 if r["stable"] else 1


if __name__ == "__main__":
    sys.exit(main())
