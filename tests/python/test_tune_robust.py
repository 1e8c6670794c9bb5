"""coman tune --robust (tune_robust.py): a tiny search, two Q_q scalings x two seeded
paper-like trials on the short walk (reduced plant, cut to 1.5 s so that it stays cheap):
the chosen candidate is the lowest mean error among those evaluated (none falls here), its
file is the one that candidate's trials walked and passes `coman check`."""
import hashlib
import json
import subprocess
import sys

import numpy as np
from coman import gains_io, tune_robust


def coman(*args, timeout=900):
    return subprocess.run([sys.executable, "-m", "coman.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


def test_robust_tuning_chooses_the_lowest_mean_error_and_writes_a_checked_file(tmp_path, capsys):
    out = tmp_path / "robust_gains.yaml"
    # Scales 0.5 and 1: both verified with the shipped weights (a quarter of them leaves
    # eq. (21) unmet in single support against Q_qdot 3, docs/controllers.md "Robust tuning").
    r = coman("tune", "--robust", "--scales", "0.5,1", "--trials", 2, "--robust-plant", "reduced",
              "--robust-trajectory", "short", "--duration", 1.5, "--output", out, "--json")
    assert r.returncode == 0, r.stdout + r.stderr
    rep = json.loads(r.stdout)
    cands = rep["candidates"]
    assert [c["scale"] for c in cands] == [0.5, 1.0] and all(c["status"] == "evaluated" for c in cands), cands
    assert all(c["trials"] == 2 and c["fall_rate"] == 0.0 for c in cands)
    for c in cands:   # the summary is the trials' mean and worst
        assert np.isclose(c["mean_error_rad"], np.mean(c["errors_rad"]))
        assert np.isclose(c["worst_error_rad"], max(c["errors_rad"]))
    assert cands[0]["mean_error_rad"] != cands[1]["mean_error_rad"]   # the weights matter
    best = min(cands, key=lambda c: c["mean_error_rad"])
    assert rep["chosen_scale"] == best["scale"]

    # The written file is the chosen candidate's (the file its trials walked, a header line
    # added), and the candidates' gains differ.
    lines = out.read_text().splitlines(keepends=True)
    assert lines[0].startswith(f"# coman tune --robust: Q_q x {best['scale']:g} of lqr.yaml chosen")
    assert hashlib.sha1("".join(lines[1:]).encode()).hexdigest() == best["gains_sha1"]
    assert cands[0]["gains_sha1"] != cands[1]["gains_sha1"]
    g = gains_io.load(out)
    assert all(np.all(np.isfinite(np.asarray(v))) for ph in ("DS", "LSS", "RSS") for v in g[ph]["B"].values())

    chk = coman("check", "--gains", out)
    assert chk.returncode == 0, chk.stdout + chk.stderr

    # The table printed without --json: a row per candidate, the chosen one marked.
    tune_robust.print_table(rep)
    lines = capsys.readouterr().out.splitlines()
    chosen = [l for l in lines if l.endswith("<- chosen")]
    assert len(chosen) == 1 and chosen[0].split()[0] == f"{best['scale']:g}"
    assert f"{best['mean_error_rad']:.5f}" in chosen[0]


def test_robust_tuning_refuses_other_controllers_and_bad_scales():
    r = coman("tune", "--robust", "--controller", "A")
    assert r.returncode == 2 and "--robust tunes controller B" in r.stderr
    r = coman("tune", "--robust", "--scales", "1,-2")
    assert r.returncode == 2 and "--scales" in r.stderr and "Traceback" not in r.stderr
