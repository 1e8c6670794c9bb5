"""coman tune --robust (tune_robust.py): a tiny search, two Q_q scalings x two seeded
paper-like trials on the short walk (reduced plant, cut to 1.5 s so that it stays cheap):
the chosen candidate is the lowest mean error among those evaluated (none falls here), its
file carries that candidate's designed B gains and passes `coman check`."""
import json
import subprocess
import sys

import numpy as np
import yaml

from coman import gains_io, tune_robust


def coman(*args, timeout=900):
    return subprocess.run([sys.executable, "-m", "coman.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


def test_robust_tuning_chooses_the_lowest_mean_error_and_writes_a_checked_file(tmp_path, capsys):
    out = tmp_path / "robust_gains.yaml"
    r = coman("tune", "--robust", "--scales", "0.5,2", "--trials", 2, "--robust-plant", "reduced",
              "--robust-trajectory", "short", "--duration", 1.5, "--output", out, "--json")
    assert r.returncode == 0, r.stdout + r.stderr
    rep = json.loads(r.stdout)
    cands = rep["candidates"]
    assert [c["scale"] for c in cands] == [0.5, 2.0] and all(c["status"] == "evaluated" for c in cands), cands
    assert all(c["trials"] == 2 and c["fall_rate"] == 0.0 for c in cands)
    for c in cands:   # the summary is the trials' mean and worst
        assert np.isclose(c["mean_error_rad"], np.mean(c["errors_rad"]))
        assert np.isclose(c["worst_error_rad"], max(c["errors_rad"]))
    assert cands[0]["mean_error_rad"] != cands[1]["mean_error_rad"]   # the weights matter
    best = min(cands, key=lambda c: c["mean_error_rad"])
    assert rep["chosen_scale"] == best["scale"]

    # The written file holds the chosen candidate's design: coman tune on its scaled weights.
    w = yaml.safe_load(open(gains_io.default_weights_path()))
    for ph in ("DS", "RSS"):
        w[ph]["Q_q"] = [q * best["scale"] for q in w[ph]["Q_q"]]
    wf = tmp_path / "w.yaml"
    wf.write_text(yaml.safe_dump(w))
    ref = tmp_path / "ref.yaml"
    assert coman("tune", "--weights", wf, "--output", ref).returncode == 0
    got, want = gains_io.load(out), gains_io.load(ref)
    for ph in ("DS", "LSS", "RSS"):
        for k, v in want[ph]["B"].items():
            assert np.allclose(got[ph]["B"][k], v), (ph, k)
    assert "coman tune --robust" in out.read_text().splitlines()[0]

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
