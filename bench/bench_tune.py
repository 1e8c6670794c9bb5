"""pytest-benchmark: `coman tune` end to end (DS, RSS, mirrored LSS; both decentralisations;
verification, bandwidths and step voltages) beside one scipy CARE solve of the 24-state
single-support problem as the in-run reference.

    .venv/bin/python -m pytest bench/bench_tune.py --benchmark-only -q
"""
import argparse
import contextlib
import io

import numpy as np
import scipy.linalg as sla

import coman
from coman import _core, tune
from coman.lqr_tuning import load_weights
from coman.gains_io import default_weights_path


def _tune_args():
    p = argparse.ArgumentParser()
    tune.add_arguments(p)
    return p.parse_args([])


def test_tune_all_phases(benchmark):
    args = _tune_args()

    def run():
        with contextlib.redirect_stdout(io.StringIO()):
            return tune.run(args)
    assert benchmark.pedantic(run, rounds=5, iterations=1) == 0


def test_reference_one_care_solve(benchmark):
    m = coman.load_models().model("RSS")
    A, B = _core.linearize(m, np.zeros(6), True)
    Q, R = load_weights(default_weights_path(), "RSS", m)
    X = benchmark(sla.solve_continuous_are, A, B, Q, R)
    assert np.all(np.isfinite(X))
