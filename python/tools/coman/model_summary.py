"""Summary of the three planar models (paper Table 1): DOF, mass, alpha of eq. (6) and
the smallest eigenvalue of the overall stiffness T_S (eq. 9) / T_D (eq. 13), beside the
paper's Table 4."""
from __future__ import annotations


import numpy as np

from . import load_models, paper, strict_json

from .cli_args import add_model_arguments

HELP = "model summary: DOF, mass, alpha (eq. 6), lambda_min(T_S)/lambda_min(T_D) vs Table 4"


def add_arguments(p):
    add_model_arguments(p)
    p.add_argument("--km1", type=float, default=paper.IMPLIED_KM1["SS"],
                   help="single-support motor position gain K_m1 in V/rad (default %(default)s)")
    p.add_argument("--km1-ds", type=float, default=paper.IMPLIED_KM1["DS"],
                   help="double-support motor position gain K_m1_0 in V/rad (default %(default)s)")
    p.add_argument("--starts", type=int, default=256, help="random starts of the alpha search")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")


def summarise(models, km1: float, km1_ds: float, starts: int = 256) -> dict:
    out = {"config": models.config_file, "urdf": models.urdf,
           "damping_variant": models.sea["variant"], "paper_total_mass_kg": paper.TOTAL_MASS_KG,
           "models": {}}
    for name in ("DS", "LSS", "RSS"):
        m = models.model(name)
        kind = "DS" if name == "DS" else "SS"
        k = km1_ds if kind == "DS" else km1
        bound = m.gravity_bound(random_starts=starts)
        q0 = np.zeros(m.dof)
        lam_T = float(np.linalg.eigvalsh(m.stiffness_matrix(k)).min())
        out["models"][name] = {
            "dof": m.dof,
            "joints": list(m.joint_names),
            "total_mass_kg": m.total_mass,
            "alpha": bound["alpha"],
            "alpha_argmax_q": bound["q"].tolist(),
            "alpha_at_stance": float(np.abs(np.linalg.eigvalsh(m.gravity_jacobian(q0))).max()),
            "K_m1": k,
            "lambda_min_T": lam_T,
            "theorem_condition_lambda_T_gt_alpha": bool(lam_T > bound["alpha"]),
            "paper": paper.TABLE4[kind],
        }
    return out


def run(args) -> int:
    models = load_models(args.config, args.damping_variant)
    s = summarise(models, args.km1, args.km1_ds, args.starts)
    if args.json:
        print(strict_json.dumps(s, indent=2))
        return 0
    print(f"config: {s['config']}  (damping variant: {s['damping_variant']})")
    print(f"urdf:   {s['urdf']}")
    print()
    hdr = (f"{'model':<5} {'DOF':>3} {'mass kg':>8} {'paper':>6} | {'alpha':>9} {'paper':>9} "
           f"{'@stance':>9} | {'K_m1':>5} {'lmin(T)':>9} {'paper':>9} | lmin(T)>alpha")
    print(hdr)
    print("-" * len(hdr))
    for name, r in s["models"].items():
        tname = "T_D" if name == "DS" else "T_S"
        print(f"{name:<5} {r['dof']:>3} {r['total_mass_kg']:>8.2f} {paper.TOTAL_MASS_KG:>6.2f} | "
              f"{r['alpha']:>9.4f} {r['paper']['alpha']:>9.4f} {r['alpha_at_stance']:>9.4f} | "
              f"{r['K_m1']:>5.1f} {r['lambda_min_T']:>9.4f} {r['paper']['lambda_min_T']:>9.4f} | "
              f"{'yes' if r['theorem_condition_lambda_T_gt_alpha'] else 'NO'} ({tname})")
    print()
    print("alpha: sup over the joint-limit box of ||d tau_g/dq||_2 (eq. 6), global search;")
    print("@stance: the same norm at q = 0 (upright).  K_m1 in V/rad.  Differences from the")
    print("paper's Table 4 are explained in docs/model.md.")
    return 0
