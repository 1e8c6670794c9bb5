"""Stability criteria of the paper for the gains in use: alpha (eq. 6), lambda_min(T_S)
(eq. 9), lambda_min(T_D) (eq. 13), lambda_min(gamma) (eq. 15), lambda_min(gamma_0) (eq. 16,
shorthand and the full symmetric form), lambda_min(gamma_LQR) (eq. 21), beside Table 4 and
Section 6.1, with a verdict for the conditions of Theorems 1, 2, 4 and 5.  Exit status 1
when any condition fails."""
from __future__ import annotations


import numpy as np

from . import _core, gains_io, load_models, paper, strict_json

from .cli_args import add_model_arguments
from .cli_types import existing_file

HELP = "stability criteria (Theorems 1, 2, 4, 5) for the gains in use, beside Table 4; exit 1 on failure"


def add_arguments(p):
    add_model_arguments(p)
    p.add_argument("--gains", type=existing_file, help="gains file (default config/gains.yaml)")
    p.add_argument("--alpha", choices=["sup", "stance"], default="sup",
                   help="alpha over the joint-limit box (eq. 6, default) or at the stance only")
    p.add_argument("--json", action="store_true")


def criteria(models, gains, alpha_mode="sup") -> dict:
    out = {}
    for phase in ("DS", "LSS", "RSS"):
        m = models.model(phase)
        gA, gB = gains[phase]["A"], gains[phase]["B"]
        if alpha_mode == "sup":
            alpha = m.gravity_bound()["alpha"]
        else:
            alpha = float(np.abs(np.linalg.eigvalsh(m.gravity_jacobian(np.zeros(m.dof)))).max())
        lam_T = float(np.linalg.eigvalsh(m.stiffness_matrix(np.asarray(gA["K_m1"]))).min())
        gam = _core.gamma_pdd(m, gA)
        Dm = _core.dissipation_matrix(m, gA)
        lam_full = float(np.linalg.eigvalsh(0.5 * (Dm + Dm.T)).min())
        lam_lqr = float(_core.gamma_lqr(m, gB).min())
        ds = phase == "DS"
        out[phase] = {
            "alpha": alpha,
            "lambda_min_T": lam_T,
            "lambda_min_gamma": float(gam.min()),
            "lambda_min_gamma_full": lam_full,
            "lambda_min_gamma_lqr": lam_lqr,
            "theorem": "2" if ds else "1",
            "stiffness_condition": lam_T > alpha,
            "dissipation_condition": (lam_full > 0) if ds else (float(gam.min()) > 0),
            "lqr_theorem": "5" if ds else "4",
            "lqr_condition": lam_lqr > 0,
            "paper": {**paper.TABLE4["DS" if ds else "SS"],
                      "lambda_min_gamma_lqr": paper.GAMMA_LQR["DS" if ds else "SS"]},
        }
    return out


def run(args) -> int:
    models = load_models(args.config, args.damping_variant)
    gains = gains_io.load(args.gains)
    c = criteria(models, gains, args.alpha)
    ok = all(r["stiffness_condition"] and r["dissipation_condition"] and r["lqr_condition"]
             for r in c.values())
    if args.json:
        print(strict_json.dumps({"gains": str(args.gains or gains_io.default_gains_path()),
                          "damping_variant": models.sea["variant"], "alpha_mode": args.alpha,
                          "criteria": c, "all_conditions_hold": ok}, indent=2))
        return 0 if ok else 1
    print(f"gains: {args.gains or gains_io.default_gains_path()}   damping variant: "
          f"{models.sea['variant']}   alpha: {'sup over joint limits' if args.alpha == 'sup' else 'at the stance'}")
    print()
    hdr = f"{'':<5}{'quantity':<34}{'ours':>12}{'paper':>12}   condition"
    print(hdr)
    print("-" * (len(hdr) + 10))
    for phase, r in c.items():
        T = "T_D" if phase == "DS" else "T_S"
        g = "gamma_0" if phase == "DS" else "gamma"
        p = r["paper"]
        rows = [
            ("alpha (eq. 6)", r["alpha"], p["alpha"], ""),
            (f"lambda_min({T}), K_m1 of A", r["lambda_min_T"], p["lambda_min_T"],
             f"Thm {r['theorem']}: > alpha  {'ok' if r['stiffness_condition'] else 'FAILS'}"),
            (f"lambda_min({g}) (eq. {'16' if phase == 'DS' else '15'})", r["lambda_min_gamma"],
             p["lambda_min_gamma"], "" if phase == "DS" else
             f"Thm 1: > 0  {'ok' if r['dissipation_condition'] else 'FAILS'}"),
            (f"lambda_min(sym [[N,0],[KVT Kj2 S, D+KVT Km2]])", r["lambda_min_gamma_full"], float("nan"),
             f"Thm 2: > 0  {'ok' if r['dissipation_condition'] else 'FAILS'}" if phase == "DS" else ""),
            ("lambda_min(gamma_LQR) (eq. 21), B", r["lambda_min_gamma_lqr"], p["lambda_min_gamma_lqr"],
             f"Thm {r['lqr_theorem']}: > 0  {'ok' if r['lqr_condition'] else 'FAILS'}"),
        ]
        for i, (name, ours, pap, cond) in enumerate(rows):
            ps = "" if np.isnan(pap) else f"{pap:12.4f}"
            print(f"{phase if i == 0 else '':<5}{name:<34}{ours:12.4f}{ps:>12}   {cond}")
        print()
    print("all conditions hold" if ok else "SOME CONDITIONS FAIL")
    return 0 if ok else 1
