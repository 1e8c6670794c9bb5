"""The report's side-by-side of the paper-law walk set and the jump-free one (issue 13):
`coman experiment all --full` walks A, B, C twice per plant, with the paper's lumped DS law
and with `--ds-law per_leg --ds-feedforward whole_body --gain-blend 0.05` (docs/controllers.md
"Switching jumps", "The gain blend"), the same trials, seeds and variations, bumpless offset
off in both.  Per set, controller and plant: the raw switch jumps (min / median / max) against
the paper's 0.8-1.2 V band, the applied step, the eq. (27) violations, and Table 9 over the runs
that walked with the B vs A vs C ordering at each joint."""
from __future__ import annotations

import numpy as np

JUMP_FREE_SET = "jump_free"
# the daemon options of the jump-free set (coman experiment all --full)
JUMP_FREE_OPTIONS = {"ds_law": "per_leg", "ds_feedforward": "whole_body", "gain_blend": 0.05}
BAND_V = (0.8, 1.2)   # the paper's switching band (section 5.2)
JOINTS = ("ankle", "knee", "hip")


def is_jump_free(r: dict) -> bool:
    return r.get("walk_set") == JUMP_FREE_SET


def _table(header, rows):
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(out)


def _fell(r: dict) -> bool:
    return bool((r.get("metrics") or {}).get("fall"))


def _options(rs) -> str:
    r = rs[0]
    return (f"ds_law {r.get('ds_law', 'auto')}, ds_feedforward {r.get('ds_feedforward', 'paper')}, "
            f"gain_blend {r.get('gain_blend', 0.0):g} s, bumpless {r.get('bumpless', 'on')}")


def switch_row(rs) -> list:
    """Cells for one set, plant and controller: switches, raw jump min / median / max,
    <= 1.2 V, inside 0.8-1.2 V, largest applied step, eq. (27) violations."""
    lo, hi = BAND_V
    raw = np.concatenate([np.asarray(r["metrics"]["switches"]["jumps_V"], float) for r in rs] or [np.zeros(0)])
    app = np.concatenate([np.asarray(r["metrics"]["switches"]["applied_jumps_V"], float) for r in rs]
                         or [np.zeros(0)])
    viol = sum(len(r["metrics"]["switches"].get("violations", [])) for r in rs)
    if not raw.size:
        return [0, "-", "-", "-", "-", viol]
    return [raw.size, f"{raw.min():.2f} / {np.median(raw):.2f} / {raw.max():.2f}",
            f"{int((raw <= hi).sum())} of {raw.size}", f"{int(((raw >= lo) & (raw <= hi)).sum())} of {raw.size}",
            f"{app.max():.2f}", viol]


def table9(rs_by_ctrl: dict) -> dict:
    """controller -> {"n", "of", joint -> mean error over the runs that walked (NaN if none)}."""
    out = {}
    for c, rs in rs_by_ctrl.items():
        ok = [r for r in rs if not _fell(r)]
        out[c] = {"n": len(ok), "of": len(rs),
                  **{j: float(np.mean([r["metrics"]["joint_error_rad"][j] for r in ok])) if ok else float("nan")
                     for j in JOINTS}}
    return out


def ordering(t9: dict) -> str:
    """Per joint the controllers from the smallest error up ('ankle B < A < C'), and whether
    the paper's B < A < C holds at every joint."""
    ctrls = [c for c in sorted(t9) if t9[c]["n"]]
    parts = [f"{j} " + " < ".join(sorted(ctrls, key=lambda c: t9[c][j])) for j in JOINTS]
    paper = [c for c in ("B", "A", "C") if c in ctrls]
    holds = len(paper) == 3 and all(t9["B"][j] < t9["A"][j] < t9["C"][j] for j in JOINTS)
    missing = [c for c in sorted(t9) if not t9[c]["n"]]
    return ("; ".join(parts) + ": the paper's B < A < C "
            + ("holds at every joint" if holds else "does not hold at every joint")
            + (f" ({', '.join(missing)} with no run that walked)" if missing else ""))


def section(paper_walks: list, jump_free_walks: list) -> list:
    """The report's Markdown lines comparing the two walk sets ([] without jump-free runs)."""
    if not jump_free_walks:
        return []
    lo, hi = BAND_V
    sets = [("paper law", paper_walks), ("jump-free", jump_free_walks)]
    md = ["## Switch jumps and Table 9: the paper's DS law against the jump-free options (issue 13)", "",
          f"Two walk sets per plant, the same trials, seeds and variations: the paper-law set (the Table 9 "
          f"above; {_options(paper_walks)}) and the jump-free set ({_options(jump_free_walks)}; "
          "docs/controllers.md \"Switching jumps\", \"The gain blend\"). Raw jump: the largest |dV| over "
          "the drives between the two controllers on the same state at each switch; applied: the largest "
          f"|dV| that reached the motors on a switch tick. The paper: every raw jump inside {lo}-{hi} V by "
          "its gains, no bumpless transfer. Every switch is listed in switches_<plant>.md (paper law) and "
          "switches_<plant>_jump_free.md.", ""]
    plants = sorted({r["plant"] for _, ws in sets for r in ws})
    ctrls = sorted({r["controller"] for _, ws in sets for r in ws})
    rows = []
    for p in plants:
        for c in ctrls:
            for name, ws in sets:
                rs = [r for r in ws if r["plant"] == p and r["controller"] == c]
                if rs:
                    rows.append([p, c, name, *switch_row(rs)])
    md += ["### Raw switch jumps against the band", "",
           _table(["plant", "controller", "set", "switches", "raw jump V min / median / max", f"<= {hi} V",
                   f"inside {lo}-{hi} V", "largest applied step V", "eq. (27) violations"], rows), ""]
    md += ["### Table 9 per set: mean joint error (rad) over the runs that walked, ankle / knee / hip", ""]
    rows, orders = [], []
    for p in plants:
        for name, ws in sets:
            by = {c: [r for r in ws if r["plant"] == p and r["controller"] == c] for c in ctrls}
            by = {c: rs for c, rs in by.items() if rs}
            if not by:
                continue
            t9 = table9(by)
            rows.append([p, name] + [(" / ".join(f"{t9[c][j]:.4f}" for j in JOINTS) if t9[c]["n"] else "-")
                                     + f" ({t9[c]['n']} of {t9[c]['of']})" if c in t9 else "-" for c in ctrls])
            orders.append(f"- {p} plant, {name} set: {ordering(t9)}.")
    md += [_table(["plant", "set", *(f"{c} (runs that walked)" for c in ctrls)], rows), "",
           "B vs A vs C, each set (per joint, smallest error first):", "", *orders, ""]
    return md
