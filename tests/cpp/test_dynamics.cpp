// Structural checks of the planar dynamics: Mdot - 2C skew-symmetric, C v against the O(n)
// recursion, tau_g = -dU/dq, d tau_g/dq by finite differences, T = 1/2 v'Mv, the LSS/RSS
// mirror, and the DS model as the LSS model constrained to equal legs.
#include <gtest/gtest.h>

#include "coman/core/planar_dynamics.hpp"
#include "test_support.hpp"

using namespace coman;
using coman::test::random_q;
using coman::test::random_v;

namespace {

const FlexibleJointModel& phase(Phase p) { return coman::test::stock_models()->model(p); }

class EachPhase : public ::testing::TestWithParam<Phase> {};

TEST_P(EachPhase, MdotMinus2CIsSkewSymmetric) {
  const PlanarModel& m = phase(GetParam()).rigid;
  PlanarData d(m);
  std::mt19937_64 rng(1);
  for (int trial = 0; trial < 200; ++trial) {
    const VecN q = random_q(m, rng), v = random_v(m.nq, rng);
    const double h = 1e-6;
    const MatN Mp = mass_matrix(m, d, q + h * v);
    const MatN Mm = mass_matrix(m, d, q - h * v);
    const MatN Mdot = (Mp - Mm) / (2 * h);
    const MatN N = Mdot - 2.0 * coriolis_matrix(m, d, q, v);
    EXPECT_LT((N + N.transpose()).norm(), 1e-6 * (1.0 + Mdot.norm())) << "trial " << trial;
  }
}

TEST_P(EachPhase, CoriolisMatrixTimesVelocityEqualsRecursion) {
  const PlanarModel& m = phase(GetParam()).rigid;
  PlanarData d(m);
  std::mt19937_64 rng(2);
  for (int trial = 0; trial < 200; ++trial) {
    const VecN q = random_q(m, rng), v = random_v(m.nq, rng);
    const VecN cv = coriolis_matrix(m, d, q, v) * v;
    const VecN rec = coriolis_times_velocity(m, d, q, v);
    EXPECT_LT((cv - rec).norm(), 1e-12 * (1.0 + cv.norm()));
  }
}

TEST_P(EachPhase, GravityIsMinusGradientOfPotential) {
  const PlanarModel& m = phase(GetParam()).rigid;
  PlanarData d(m);
  std::mt19937_64 rng(3);
  for (int trial = 0; trial < 100; ++trial) {
    const VecN q = random_q(m, rng);
    const VecN g = gravity_torque(m, d, q);
    const MatN dg = gravity_jacobian(m, d, q);
    for (int k = 0; k < m.nq; ++k) {
      const double h = 1e-6;
      VecN qp = q, qm = q;
      qp[k] += h;
      qm[k] -= h;
      const double dU = (potential_energy(m, d, qp) - potential_energy(m, d, qm)) / (2 * h);
      EXPECT_NEAR(g[k], -dU, 1e-6 * (1.0 + std::abs(dU)));
      const VecN gp = gravity_torque(m, d, qp);  // copies: the routine returns its workspace
      const VecN gm = gravity_torque(m, d, qm);
      const VecN col = (gp - gm) / (2 * h);
      EXPECT_LT((dg.col(k) - col).norm(), 1e-6 * (1.0 + col.norm()));
    }
    EXPECT_LT((dg - dg.transpose()).norm(), 1e-12);
  }
}

TEST_P(EachPhase, KineticEnergyIsQuadraticFormOfMassMatrix) {
  const PlanarModel& m = phase(GetParam()).rigid;
  PlanarData d(m);
  std::mt19937_64 rng(4);
  for (int trial = 0; trial < 100; ++trial) {
    const VecN q = random_q(m, rng), v = random_v(m.nq, rng);
    const double t = kinetic_energy(m, d, q, v);
    const double vmv = 0.5 * v.dot(mass_matrix(m, d, q) * v);
    EXPECT_NEAR(t, vmv, 1e-12 * (1.0 + t));
    // CoM velocity is the time derivative of the CoM position.
    const double h = 1e-6;
    const Vec2 dc = (com_position(m, d, q + h * v) - com_position(m, d, q - h * v)) / (2 * h);
    EXPECT_LT((com_velocity(m, d, q, v) - dc).norm(), 1e-7);
  }
}

TEST_P(EachPhase, TotalMassIsTheRobotsMass) {
  EXPECT_NEAR(phase(GetParam()).rigid.total_mass, 17.28, 1e-12);
}

INSTANTIATE_TEST_SUITE_P(Phases, EachPhase, ::testing::Values(Phase::DS, Phase::LSS, Phase::RSS),
                         [](const auto& info) { return std::string(phase_name(info.param)); });

TEST(Mirror, LeftSupportEqualsRightSupportInModelCoordinates) {
  const auto& l = phase(Phase::LSS);
  const auto& r = phase(Phase::RSS);
  PlanarData dl(l.rigid), dr(r.rigid);
  std::mt19937_64 rng(5);
  for (int trial = 0; trial < 200; ++trial) {
    const VecN q = random_q(l.rigid, rng), v = random_v(6, rng);
    EXPECT_LT((mass_matrix(l.rigid, dl, q) - mass_matrix(r.rigid, dr, q)).norm(), 1e-13);
    EXPECT_LT((gravity_torque(l.rigid, dl, q) - gravity_torque(r.rigid, dr, q)).norm(), 1e-12);
    EXPECT_LT((coriolis_times_velocity(l.rigid, dl, q, v) -
               coriolis_times_velocity(r.rigid, dr, q, v)).norm(), 1e-12);
  }
  // The drive maps are mirror images: LSS is the identity, RSS the reversal.
  for (int h = 0; h < 6; ++h)
    for (int i = 0; i < 6; ++i) {
      EXPECT_EQ(l.S(h, i), h == i ? 1.0 : 0.0);
      EXPECT_EQ(r.S(h, i), h == 5 - i ? 1.0 : 0.0);
    }
}

// frame_jacobian_after_kinematics: d (x, z, pitch) / dq of every frame of the model against
// central differences of frame_position / frame_pitch.
TEST_P(EachPhase, FrameJacobianIsTheDerivativeOfThePose) {
  const PlanarModel& m = phase(GetParam()).rigid;
  PlanarData d(m), dd(m);
  std::mt19937_64 rng(7);
  double worst = 0.0;
  for (int trial = 0; trial < 50; ++trial) {
    const VecN q = random_q(m, rng);
    for (int f = 0; f < static_cast<int>(m.frames.size()); ++f) {
      forward_kinematics(m, d, q);
      const FrameJacobian J = frame_jacobian_after_kinematics(m, d, f);
      ASSERT_EQ(J.cols(), m.nq);
      for (int k = 0; k < m.nq; ++k) {
        const double h = 1e-6;
        VecN qp = q, qm = q;
        qp[k] += h;
        qm[k] -= h;
        Eigen::Vector3d fd;
        fd << (frame_position(m, dd, qp, f) - frame_position(m, dd, qm, f)) / (2 * h),
            (frame_pitch(m, dd, qp, f) - frame_pitch(m, dd, qm, f)) / (2 * h);
        worst = std::max(worst, (J.col(k) - fd).cwiseAbs().maxCoeff());
      }
    }
  }
  EXPECT_LT(worst, 1e-8);
  EXPECT_GT(m.frames.size(), 0u);
}

TEST(DoubleSupport, EqualsSingleSupportConstrainedToEqualLegs) {
  // With the right leg's angles equal to the left's, the swing foot of the LSS model sits
  // flat on the ground at the support foot: the DS model is LSS restricted to q = S_m q0.
  const auto& ds = phase(Phase::DS);
  const auto& ls = phase(Phase::LSS);
  PlanarData dd(ds.rigid), dl(ls.rigid);
  std::mt19937_64 rng(6);
  const Eigen::Matrix<double, 6, 3> S = ds.S;
  for (int trial = 0; trial < 200; ++trial) {
    const VecN q0 = random_q(ds.rigid, rng), v0 = random_v(3, rng);
    const VecN q = S * q0, v = S * v0;
    const MatN Ml = mass_matrix(ls.rigid, dl, q);
    EXPECT_LT((mass_matrix(ds.rigid, dd, q0) - S.transpose() * Ml * S).norm(), 1e-12);
    EXPECT_LT((gravity_torque(ds.rigid, dd, q0) - S.transpose() * gravity_torque(ls.rigid, dl, q)).norm(), 1e-11);
    EXPECT_LT((coriolis_times_velocity(ds.rigid, dd, q0, v0) -
               S.transpose() * coriolis_times_velocity(ls.rigid, dl, q, v)).norm(), 1e-11);
    const int sole = ls.swing_sole_frame;
    EXPECT_LT(frame_position(ls.rigid, dl, q, sole).norm(), 1e-14);
    EXPECT_NEAR(frame_pitch(ls.rigid, dl, q, sole), 0.0, 1e-14);
  }
}

TEST(DoubleSupport, AssignmentMatrixAndPseudoinverse) {
  const auto& ds = phase(Phase::DS);
  // S_m^T of eq. (5): each lumped joint driven by two drives (left i, right 5 - i).
  Eigen::Matrix<double, 6, 3> expect;
  expect << 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 1, 0, 1, 0, 1, 0, 0;
  EXPECT_EQ((ds.S - expect).norm(), 0.0);
  // (S^T)^+ = S (S^T S)^-1 = S / 2 ; S^T (S^T)^+ = I.
  EXPECT_LT((ds.St_pinv - 0.5 * expect).norm(), 1e-15);
  EXPECT_LT((ds.S.transpose() * ds.St_pinv - Eigen::Matrix3d::Identity()).norm(), 1e-15);
  // DS link friction is both legs' friction: N0 = S^T N S.
  EXPECT_NEAR(ds.N[0], 2 * 1.2, 1e-15);
  EXPECT_NEAR(ds.N[1], 2 * 0.2, 1e-15);
  EXPECT_NEAR(ds.N[2], 2 * 1.1, 1e-15);
}

TEST(Kinematics, UprightStanceGeometry) {
  const auto& ls = phase(Phase::LSS);
  PlanarData d(ls.rigid);
  const VecN q = VecN::Zero(6);
  forward_kinematics(ls.rigid, d, q);
  EXPECT_NEAR(d.joint_pos[0][1], 0.062, 1e-15);                   // support ankle
  EXPECT_NEAR(d.joint_pos[1][1], 0.062 + 0.201, 1e-15);           // knee
  EXPECT_NEAR(d.joint_pos[2][1], 0.062 + 0.201 + 0.226, 1e-15);   // hip
  const int top = ls.rigid.frame_index("upper_body_top");
  EXPECT_NEAR(frame_position(ls.rigid, d, q, top)[1], 0.790, 1e-15);   // stated height
  EXPECT_NEAR(frame_position(ls.rigid, d, q, ls.swing_ankle_frame)[1], 0.062, 1e-15);
  // Positive support-ankle angle tilts the robot backwards (the shank turns by -q about y).
  VecN qb = q;
  qb[0] = 0.1;
  EXPECT_LT(com_position(ls.rigid, d, qb)[0], 0.0);
  EXPECT_GT(gravity_torque(ls.rigid, d, qb)[0], 0.0);  // tau_g = -dU/dq pulls it further
}

}  // namespace
