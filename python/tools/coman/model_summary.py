"""Summary of the three planar models (paper Table 1): DOF, mass, alpha of eq. (6) and
the smallest eigenvalue of the overall stiffness T_S (eq. 9) / T_D (eq. 13), beside the
paper's Table 4.  The stiffness criterion uses the gains in use (controller A's K_m1 of the
gains file, as `coman check` does) unless --km1 / --km1-ds name others; the K_m1 that
Table 4 implies (27 V/rad in single support, 33 V/rad in double support) is shown beside."""
from __future__ import annotations


import numpy as np

from . import gains_io, load_models, paper, strict_json

from .cli_args import add_model_arguments
from .cli_types import existing_file, positive_float, positive_int

HELP = "model summary: DOF, mass, alpha (eq. 6), lambda_min(T_S)/lambda_min(T_D) vs Table 4"


def add_arguments(p):
    add_model_arguments(p)
    p.add_argument("--gains", type=existing_file,
                   help="gains file whose controller-A K_m1 the criterion uses (default config/gains.yaml)")
    p.add_argument("--km1", type=positive_float,
                   help="single-support motor position gain K_m1 in V/rad (default: the gains file's)")
    p.add_argument("--km1-ds", type=positive_float,
                   help="double-support motor position gain K_m1_0 in V/rad (default: the gains file's)")
    p.add_argument("--starts", type=positive_int, default=256, help="random starts of the alpha search")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")


def summarise(models, km1, km1_ds, starts: int = 256, gains=None, gains_file=None) -> dict:
    """km1, km1_ds: a number (V/rad, every drive) or None for controller A's K_m1 of `gains`."""
    out = {"config": models.config_file, "urdf": models.urdf,
           "damping_variant": models.sea["variant"], "paper_total_mass_kg": paper.TOTAL_MASS_KG,
           "gains": str(gains_file) if gains_file else None, "models": {}}
    for name in ("DS", "LSS", "RSS"):
        m = models.model(name)
        kind = "DS" if name == "DS" else "SS"
        given = km1_ds if kind == "DS" else km1
        k = np.full(6, float(given)) if given is not None else np.asarray(gains[name]["A"]["K_m1"], float)
        bound = m.gravity_bound(random_starts=starts)
        q0 = np.zeros(m.dof)
        lam_T = float(np.linalg.eigvalsh(m.stiffness_matrix(k)).min())
        k_paper = paper.IMPLIED_KM1[kind]
        lam_T_paper = float(np.linalg.eigvalsh(m.stiffness_matrix(k_paper)).min())
        out["models"][name] = {
            "dof": m.dof,
            "joints": list(m.joint_names),
            "total_mass_kg": m.total_mass,
            "alpha": bound["alpha"],
            "alpha_argmax_q": bound["q"].tolist(),
            "alpha_at_stance": float(np.abs(np.linalg.eigvalsh(m.gravity_jacobian(q0))).max()),
            "K_m1": float(k[0]) if np.all(k == k[0]) else k.tolist(),
            "K_m1_source": "option" if given is not None else "gains (controller A)",
            "lambda_min_T": lam_T,
            "theorem_condition_lambda_T_gt_alpha": bool(lam_T > bound["alpha"]),
            "table4_implied_K_m1": k_paper,
            "lambda_min_T_table4_K_m1": lam_T_paper,
            "paper": paper.TABLE4[kind],
        }
    return out


def run(args) -> int:
    models = load_models(args.config, args.damping_variant)
    gains_file = args.gains or gains_io.default_gains_path()
    gains = gains_io.load(gains_file) if args.km1 is None or args.km1_ds is None else None
    s = summarise(models, args.km1, args.km1_ds, args.starts, gains, gains_file if gains else None)
    if args.json:
        print(strict_json.dumps(s, indent=2))
        return 0
    print(f"config: {s['config']}  (damping variant: {s['damping_variant']})")
    print(f"urdf:   {s['urdf']}")
    if s["gains"]:
        print(f"gains:  {s['gains']}  (K_m1 of controller A, where no --km1 / --km1-ds)")
    print()
    hdr = (f"{'model':<5} {'DOF':>3} {'mass kg':>8} {'paper':>6} | {'alpha':>9} {'paper':>9} "
           f"{'@stance':>9} | {'K_m1':>5} {'lmin(T)':>9} {'paper':>9} | {'lmin(T)>alpha':<13} | "
           f"Table 4's K_m1 lmin(T)")
    print(hdr)
    print("-" * len(hdr))
    for name, r in s["models"].items():
        tname = "T_D" if name == "DS" else "T_S"
        k = r["K_m1"] if not isinstance(r["K_m1"], list) else min(r["K_m1"])
        verdict = f"{'yes' if r['theorem_condition_lambda_T_gt_alpha'] else 'NO'} ({tname})"
        print(f"{name:<5} {r['dof']:>3} {r['total_mass_kg']:>8.2f} {paper.TOTAL_MASS_KG:>6.2f} | "
              f"{r['alpha']:>9.4f} {r['paper']['alpha']:>9.4f} {r['alpha_at_stance']:>9.4f} | "
              f"{k:>5.1f} {r['lambda_min_T']:>9.4f} {r['paper']['lambda_min_T']:>9.4f} | {verdict:<13} | "
              f"{r['table4_implied_K_m1']:>14.1f} {r['lambda_min_T_table4_K_m1']:>9.4f}")
    print()
    print("alpha: sup over the joint-limit box of ||d tau_g/dq||_2 (eq. 6), global search;")
    print("@stance: the same norm at q = 0 (upright).  K_m1 in V/rad (per-drive gains: the")
    print("smallest shown); lmin(T) from the gains in use, as `coman check` evaluates Theorems 1")
    print("and 2; the last columns: the K_m1 Table 4 implies and its lmin(T), beside the paper's.")
    print("Differences from the paper's Table 4 are explained in docs/model.md.")
    return 0
