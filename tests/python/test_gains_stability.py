"""The shipped gains keep the linearised closed loop stable at every posture the robot
works in, not only at the stance they were tuned at: for each phase model and controller,
the largest real part of the closed-loop eigenvalues over 150 seeded postures within
0.3 rad of the stance (knees flexed) stays below zero.  The truncation-decentralised LQR
set for single support fitted with Q_qdot = 1 failed this (max Re +0.78 1/s at some
postures; its nonlinear closed loop then oscillated: test_controllers'
EachController.ConvergesToSetpoint LSS_B); the shipped one, fitted with Q_qdot = 3, passes
(test_single_support_b.py)."""
import numpy as np
import pytest

from coman import gains_io, load_models, linear_analysis as la


@pytest.mark.parametrize("phase", ["DS", "LSS", "RSS"])
@pytest.mark.parametrize("controller", ["A", "B", "C"])
def test_closed_loop_stable_over_the_working_postures(phase, controller):
    m = load_models().model(phase)
    g = gains_io.load()[phase][controller]
    rng = np.random.default_rng(1)
    worst = -np.inf
    for _ in range(150):
        q = rng.uniform(-0.3, 0.3, m.dof)
        q[1] = abs(q[1])                 # a knee flexed (its limit is -10 deg)
        if m.dof == 6:
            q[4] = abs(q[4])
        worst = max(worst, la.max_real_eig(la.closed_loop(m, controller, g, q)[0]))
    assert worst < 0.0, f"{phase} {controller}: max Re(eig) {worst:.3f} 1/s at some posture"
