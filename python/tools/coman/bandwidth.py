"""Link-side -3 dB bandwidths of every joint (closed loop from q_d to q of the linearised
flexible-joint model about the stance) for controllers A, B, C in DS, RSS and LSS, printed
as the paper's Tables 6-8 with the paper's values beside ours, and a Bode plot."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from . import gains_io, load_models, paper, strict_json
from .linear_analysis import DRIVES, frequency_response, link_bandwidths_hz, to_drive_order

from .cli_args import add_model_arguments
from .cli_types import existing_file, output_file

HELP = "link-side bandwidths of controllers A, B, C (Tables 6-8) and a Bode plot"


def add_arguments(p):
    add_model_arguments(p)
    p.add_argument("--gains", type=existing_file, help="gains file (default config/gains.yaml)")
    p.add_argument("--plot", type=output_file,
                   help="write a Bode plot PNG here (in an existing folder)")
    p.add_argument("--json", action="store_true")


def bandwidths(models, gains) -> dict:
    out = {}
    for ctrl, (table, ref) in paper.BANDWIDTH_TABLES.items():   # the paper's A, B, C (Tables 6-8)
        out[ctrl] = {"paper_table": table, "phases": {}}
        for phase in ("DS", "RSS", "LSS"):
            m = models.model(phase)
            bw = to_drive_order(m, link_bandwidths_hz(m, ctrl, gains[phase][ctrl]))
            out[ctrl]["phases"][phase] = {"ours": bw.tolist(), "paper": ref[phase]}
    return out


def bode_plot(models, gains, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    f = np.logspace(-1, 1.5, 400)
    fig, axes = plt.subplots(2, 3, figsize=(14, 7), sharex=True)
    for col, phase in enumerate(("DS", "RSS", "LSS")):
        m = models.model(phase)
        for ctrl, style in (("A", "-"), ("B", "--"), ("C", ":")):
            H = frequency_response(m, ctrl, gains[phase][ctrl], f)
            for i in range(m.dof):
                lab = f"{ctrl} {m.joint_labels[i]}"    # every curve named, in its own column's legend
                axes[0, col].semilogx(f, 20 * np.log10(np.abs(H[i])), style, color=f"C{i}", lw=1, label=lab)
                axes[1, col].semilogx(f, np.degrees(np.unwrap(np.angle(H[i]))), style, color=f"C{i}", lw=1)
        axes[0, col].axhline(-3, color="k", lw=0.5)
        axes[0, col].set_title(f"{phase}: q_d,i -> q_i")
        axes[0, col].set_ylim(-40, 10)
        axes[1, col].set_xlabel("frequency (Hz)")
    axes[0, 0].set_ylabel("magnitude (dB)")
    axes[1, 0].set_ylabel("phase (deg)")
    for col in range(3):
        axes[0, col].legend(fontsize=5, ncol=3, loc="lower left")
    fig.suptitle("Link-side closed loops (A solid, B dashed, C dotted), linearised at the stance")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(args) -> int:
    models = load_models(args.config, args.damping_variant)
    gains = gains_io.load(args.gains)
    b = bandwidths(models, gains)
    if args.plot:
        bode_plot(models, gains, args.plot)
    if args.json:
        print(strict_json.dumps({"damping_variant": models.sea["variant"], "bandwidth_hz": b,
                          "plot": args.plot}, indent=2))
        return 0
    for ctrl, r in b.items():
        print(f"{r['paper_table']}: controller {ctrl} link-side bandwidths (Hz), ours / paper")
        print(f"{'':<6}" + "".join(f"{d:>13}" for d in DRIVES))
        for phase, v in r["phases"].items():
            print(f"{phase:<6}" + "".join(f"{o:6.2f} /{p:5.2f}" for o, p in zip(v["ours"], v["paper"])))
        print()
    if args.plot:
        print(f"Bode plot: {args.plot}")
    return 0
