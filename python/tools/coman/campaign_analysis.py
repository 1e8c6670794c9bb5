"""The analysis of a campaign's table (campaign.py): Tables 9 and 10 per controller with
bootstrap 95 % confidence intervals, the paired differences B - A and B - C per joint (the
same robot, seed and trajectory under each controller) with intervals, whether the paper's
ordering B < A < C holds and is significant, fall rates with Wilson intervals, and box plots
per joint and controller.

Averages cover the trials that walked to the end (status ok); the fall rate covers every
trial that ran (ok or fell); failed trials (the daemon could not run) are counted apart.
Intervals: percentile bootstrap, 4000 resamples of the trials (of the pairs for a paired
difference), a generator seeded with 0, so the same table gives the same intervals."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from . import paper

JOINTS = ("ankle", "knee", "hip")
RESAMPLES = 4000
ORDER = ("B", "A", "C")   # the paper's claim: B < A < C in joint error


def bootstrap_ci(x, stat=np.mean, n=RESAMPLES, seed=0, level=0.95):
    """(estimate, low, high): percentile bootstrap interval of stat over the rows of x."""
    x = np.asarray(x, dtype=float)
    if len(x) == 0:
        return float("nan"), float("nan"), float("nan")
    est = float(stat(x))
    if len(x) == 1:
        return est, float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(x), size=(n, len(x)))
    boots = np.array([stat(x[i]) for i in idx])
    a = (1 - level) / 2
    return est, float(np.quantile(boots, a)), float(np.quantile(boots, 1 - a))


def wilson(k: int, n: int, z: float = 1.959963984540054):
    """Wilson score interval of a proportion k / n."""
    if n == 0:
        return float("nan"), float("nan"), float("nan")
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return p, max(0.0, c - h), min(1.0, c + h)


def _ci(t, fmt="{:.4f}"):
    est, lo, hi = t
    if not np.isfinite(est):
        return "-"
    if not np.isfinite(lo):
        return fmt.format(est) + " (one trial)"
    return f"{fmt.format(est)} [{fmt.format(lo)}, {fmt.format(hi)}]"


def _table(header, rows):
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(out + ["| " + " | ".join(str(c) for c in r) + " |" for r in rows])


def groups(rows: list) -> dict:
    """(plant, imperfections, trajectory, push, feedforward) -> that group's rows (the
    latest row of each cell)."""
    from .campaign import latest_rows
    out = {}
    for r in latest_rows(rows).values():
        out.setdefault((r["plant"], r["imperfections"], r["trajectory"], r["push"], r["feedforward"]), []).append(r)
    return out


def paired(rows: list, a: str, b: str, col: str):
    """b - a on the conditions both walked to the end: the per-condition differences."""
    by = {}
    for r in rows:
        if r["status"] == "ok":
            by.setdefault(r["condition"], {})[r["controller"]] = r[col]
    d = [(v[b], v[a]) for v in by.values() if a in v and b in v]
    return np.array(d, dtype=float).reshape(-1, 2)


def analyse(rows: list) -> dict:
    """Per controller: n, walked, fell, failed, fall rate, Table 9 and 10 with intervals;
    per pair (B-A, B-C, A-C) and joint: mean difference and relative difference with
    intervals; the ordering verdict per joint."""
    ctrls = sorted({r["controller"] for r in rows})
    res = {"controllers": {}, "pairs": {}, "ordering": {}}
    for c in ctrls:
        rs = [r for r in rows if r["controller"] == c]
        ok = [r for r in rs if r["status"] == "ok"]
        ran = [r for r in rs if r["status"] in ("ok", "fell")]
        fell = [r for r in ran if r["status"] == "fell"]
        res["controllers"][c] = {
            "n": len(rs), "walked": len(ok), "fell": len(fell), "failed": len(rs) - len(ran),
            "fall_rate": wilson(len(fell), len(ran)),
            "joint": {j: bootstrap_ci([r[f"{j}_rad"] for r in ok]) for j in JOINTS},
            "xcom": {k: bootstrap_ci([r[col] for r in ok])
                     for k, col in (("mean", "xcom_mean_mm"), ("final", "xcom_final_mm"),
                                    ("gradient", "xcom_gradient_mm_s"))},
            "fall_times": [r["fall_time_s"] for r in fell if r["fall_time_s"] is not None]}
    for a, b in (("A", "B"), ("C", "B"), ("C", "A")):
        if a not in ctrls or b not in ctrls:
            continue
        per = {}
        for j in JOINTS:
            d = paired(rows, a, b, f"{j}_rad")
            diff = bootstrap_ci(d[:, 0] - d[:, 1]) if len(d) else (float("nan"),) * 3
            rel = (bootstrap_ci(d, stat=lambda x: 100.0 * (x[:, 0].mean() - x[:, 1].mean()) / x[:, 1].mean())
                   if len(d) else (float("nan"),) * 3)
            per[j] = {"pairs": len(d), "diff": diff, "rel_pct": rel}
        res["pairs"][f"{b}-{a}"] = per
    if all(p in res["pairs"] for p in ("B-A", "A-C")):
        for j in JOINTS:
            ba, ac = res["pairs"]["B-A"][j]["diff"], res["pairs"]["A-C"][j]["diff"]
            holds = ba[0] < 0 and ac[0] < 0
            sig = holds and ba[2] < 0 and ac[2] < 0
            res["ordering"][j] = ("holds, significant (both paired 95 % intervals below zero)" if sig else
                                  "holds in the means, not significant (an interval reaches zero)" if holds else
                                  "does not hold" + _why(ba, ac))
    return res


def _why(ba, ac):
    parts = []
    if not ba[0] < 0:
        parts.append("B is not below A" + (" (significantly above)" if ba[1] > 0 else ""))
    if not ac[0] < 0:
        parts.append("A is not below C" + (" (significantly above)" if ac[1] > 0 else ""))
    return ": " + "; ".join(parts) if parts else ""


def section(rows: list, figs: Path, rel_figs: str, title: str) -> list:
    """The Markdown of one group (plant, imperfections, trajectory, push), figures written
    to figs and linked as rel_figs/<name>."""
    res = analyse(rows)
    ctrls = sorted(res["controllers"])
    tag = "_".join(str(x) for x in (rows[0]["plant"], rows[0]["imperfections"], rows[0]["trajectory"],
                                     rows[0]["push"])).replace("/", "-").replace("@", "at")
    md = [f"### {title}", "",
          "Trials per controller, walked to the end / fell / failed (the daemon could not run), and the fall "
          "rate with its Wilson 95 % interval:", "",
          _table(["controller", "trials", "walked", "fell", "failed", "fall rate [95 %]", "mean fall time (s)"],
                 [[c, v["n"], v["walked"], v["fell"], v["failed"],
                   _ci(v["fall_rate"], "{:.2f}"),
                   f"{np.mean(v['fall_times']):.2f}" if v["fall_times"] else "-"]
                  for c, v in res["controllers"].items()]), "",
          "Table 9, average joint tracking error (rad) of the trials that walked to the end: mean [bootstrap 95 % "
          "interval]; the paper's value (ten trials on COMAN) beside it:", "",
          _table(["joint"] + [f"{c} (n = {res['controllers'][c]['walked']})" for c in ctrls] +
                 [f"paper {c}" for c in ctrls],
                 [[j] + [_ci(res["controllers"][c]["joint"][j]) for c in ctrls] +
                  [f"{paper.TABLE9[c][j]:.4f}" for c in ctrls] for j in JOINTS]), "",
          "Table 10, X-CoM tracking error (mm), same trials:", "",
          _table([""] + ctrls + [f"paper {c}" for c in ctrls],
                 [[k] + [_ci(res["controllers"][c]["xcom"][k], "{:.1f}" if k != "gradient" else "{:.2f}")
                         for c in ctrls] + [f"{paper.TABLE10[c][k]}" for c in ctrls]
                  for k in ("mean", "final", "gradient")]), ""]
    if res["pairs"]:
        md += ["Paired differences of the joint error per joint (rad; the same robot, seed and trajectory under "
               "both controllers, pairs where both walked to the end), and relative to the second controller (%); "
               "the paper's B-over-A and B-over-C improvements are 20 / 15 / 9 % and larger:", "",
               _table(["joint"] + [f"{p} (rad)" for p in res["pairs"]] + [f"{p} (%)" for p in res["pairs"]],
                      [[j] + [_ci(res["pairs"][p][j]["diff"], "{:+.5f}") + f", {res['pairs'][p][j]['pairs']} pairs"
                              for p in res["pairs"]] +
                       [_ci(res["pairs"][p][j]["rel_pct"], "{:+.1f}") for p in res["pairs"]] for j in JOINTS]), ""]
    if res["ordering"]:
        md += ["The paper's ordering B < A < C (joint error): " +
               "; ".join(f"{j}: {v}" for j, v in res["ordering"].items()) + ".", ""]
    md += _plots(rows, ctrls, figs, rel_figs, tag)
    return md


def _plots(rows, ctrls, figs: Path, rel: str, tag: str) -> list:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    figs.mkdir(parents=True, exist_ok=True)
    fig, axs = plt.subplots(1, 3, figsize=(10, 3.6))
    rng = np.random.default_rng(0)
    for ax, j in zip(axs, JOINTS):
        data = [[r[f"{j}_rad"] for r in rows if r["controller"] == c and r["status"] == "ok"] for c in ctrls]
        keep = [k for k, d in enumerate(data) if d]
        if keep:
            ax.violinplot([data[k] for k in keep], positions=[k + 1 for k in keep], showextrema=False)
            ax.boxplot([data[k] for k in keep], positions=[k + 1 for k in keep], widths=0.25, showfliers=False)
            for k in keep:
                ax.plot(k + 1 + 0.06 * rng.standard_normal(len(data[k])), data[k], ".", ms=3, alpha=0.5, color="k")
        for k, c in enumerate(ctrls):
            ax.axhline(paper.TABLE9[c][j], color=f"C{k}", ls=":", lw=0.8)
        ax.set_xticks(range(1, len(ctrls) + 1), ctrls)
        ax.set_title(f"{j}")
        ax.set_ylabel("mean |q - q_d| (rad)")
    fig.suptitle("joint error per trial that walked to the end (violin, box, points; dotted: the paper's)")
    fig.tight_layout()
    name = f"campaign_joint_error_{tag}.png"
    fig.savefig(figs / name, dpi=100)
    plt.close(fig)
    return [f"![joint error per controller]({rel}/{name})", ""]


def markdown(rows: list, figs: Path, rel_figs: str, heading: str = "##") -> list:
    from .campaign import latest_rows
    latest = latest_rows(rows)
    revs = sorted({r["git_revision"] for r in latest.values() if r.get("git_revision")})
    names = sorted({r["campaign"] for r in latest.values() if r.get("campaign")})
    md = [f"{heading} Robustness campaign{'s' if len(names) > 1 else ''} {', '.join(names)}", "",
          f"{len(latest)} cells ({len(rows)} rows, a re-run failure adds one), git revision "
          f"{', '.join(revs) or 'unknown'}; each trial a daemon walk with its own seeded imperfections "
          "(docs/sim.md \"Imperfections\") and sensor noise, the seed in the table.", ""]
    for (plant, imp, traj, push, ff), rs in sorted(groups(rows).items()):
        md += section(rs, figs, rel_figs, f"{plant} plant, imperfections {imp}, {traj} trajectory, push {push}, "
                                          f"feed-forward {ff}")
    return md


def write(folder: Path, rows: list) -> Path:
    folder = Path(folder)
    md = ["# Campaign analysis", ""] + markdown(rows, folder / "figures", "figures")
    path = folder / "campaign.md"
    path.write_text("\n".join(md) + "\n")
    return path


def report_section(folder: Path, figs: Path) -> list:
    """The report's hook: the campaign under <experiment folder>/campaign, if one ran."""
    from .campaign import ResultsTable
    t = ResultsTable(Path(folder) / "campaign")
    if not t.files():
        return []
    rows = t.rows()
    return markdown(rows, figs, "figures") if rows else []
