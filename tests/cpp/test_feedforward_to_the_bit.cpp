// The jet inverse dynamics behind the exact feed-forward of eqs. (C1)-(C2) takes one sine
// and cosine per body and multiplies the model's constants as doubles (inverse_dynamics.hpp).
// The reference below is the form before that (every constant promoted to a jet, two
// rotations per body each with its own sin/cos), kept as the specification: on doubles the
// two agree to the bit, on jets to the bit except the sign of an exact zero (k a.d + 0 a.v
// is +0 where k a.d is -0: the rates of a state at rest), which no sum with a non-zero term
// keeps (the daemon's walk logs are the same to the bit, docs/performance.md).
#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <random>

#include "coman/core/feedforward.hpp"
#include "coman/core/inverse_dynamics.hpp"
#include "coman/core/jet.hpp"
#include "test_support.hpp"

using namespace coman;
using coman::test::stock_models;

namespace {

template <class S, class Q, class V, class A, class Out>
void plain_inverse_dynamics(const PlanarModel& m, const Q& q, const V& v, const A& a, Out& tau) {
  using std::cos;
  using std::sin;
  std::array<S, kMaxBodies> phi, om, al;
  std::array<Planar2<S>, kMaxBodies> p, c, ap, f;
  std::array<S, kMaxBodies> n;
  const Planar2<S> base_acc{S(0.0), S(m.gravity)};
  auto rot = [](const S& ph, const Vec2& r) {
    const S cs = cos(ph), sn = sin(ph);
    return Planar2<S>{cs * r[0] + sn * r[1], cs * r[1] - sn * r[0]};
  };
  for (int i = 0; i < m.nq; ++i) {
    const PlanarBody& b = m.bodies[i];
    const double sg = b.sign;
    if (b.parent < 0) {
      phi[i] = S(sg) * q[i];
      om[i] = S(sg) * v[i];
      al[i] = S(sg) * a[i];
      p[i] = Planar2<S>{S(m.base_origin_world[0] + b.joint_in_parent[0]),
                        S(m.base_origin_world[1] + b.joint_in_parent[1])};
      ap[i] = base_acc;
    } else {
      const int pa = b.parent;
      p[i] = p[pa] + rot(phi[pa], b.joint_in_parent - m.bodies[pa].joint_in_body);
      const Planar2<S> r = p[i] - p[pa];
      ap[i] = ap[pa] + scale(al[pa], perp(r)) - scale(om[pa] * om[pa], r);
      phi[i] = phi[pa] + S(sg) * q[i];
      om[i] = om[pa] + S(sg) * v[i];
      al[i] = al[pa] + S(sg) * a[i];
    }
    c[i] = p[i] + rot(phi[i], b.com - b.joint_in_body);
    const Planar2<S> rc = c[i] - p[i];
    const Planar2<S> acc = ap[i] + scale(al[i], perp(rc)) - scale(om[i] * om[i], rc);
    f[i] = scale(S(b.mass), acc);
    n[i] = S(b.inertia) * al[i] + dot(perp(c[i]), f[i]);
  }
  for (int i = m.nq - 1; i >= 0; --i) {
    const int pa = m.bodies[i].parent;
    tau[i] = S(m.bodies[i].sign) * (n[i] - dot(perp(p[i]), f[i]));
    if (pa >= 0) {
      f[pa] = f[pa] + f[i];
      n[pa] = n[pa] + n[i];
    }
  }
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

}  // namespace

TEST(FeedforwardToTheBit, JetInverseDynamicsAsThePlainForm) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  int compared = 0, value_diff = 0, bit_diff = 0, signed_zeros = 0;
  for (Phase ph : {Phase::DS, Phase::LSS, Phase::RSS}) {
    const PlanarModel& m = stock_models()->model(ph).rigid;
    for (int k = 0; k < 500; ++k) {
      std::array<Jet2, kMaxDof> q, v, a, t_new, t_ref;
      // Every fourth state at rest (zero rates: the exact zeros whose sign could differ).
      const bool rest = k % 4 == 0;
      for (int i = 0; i < m.nq; ++i) {
        q[i] = rest ? Jet2(u(rng)) : Jet2(u(rng), u(rng), u(rng));
        v[i] = rest ? Jet2(0.0) : Jet2(u(rng), u(rng), u(rng));
        a[i] = rest ? Jet2(0.0) : Jet2(u(rng), u(rng), u(rng));
      }
      inverse_dynamics<Jet2>(m, q, v, a, t_new);
      plain_inverse_dynamics<Jet2>(m, q, v, a, t_ref);
      for (int i = 0; i < m.nq; ++i)
        for (auto pr : {std::pair{t_new[i].v, t_ref[i].v}, std::pair{t_new[i].d, t_ref[i].d},
                        std::pair{t_new[i].dd, t_ref[i].dd}}) {
          ++compared;
          value_diff += pr.first == pr.second ? 0 : 1;
          const bool zero = pr.first == 0.0 && pr.second == 0.0;
          if (!same_bits(pr.first, pr.second)) ++(zero ? signed_zeros : bit_diff);
        }
      std::array<double, kMaxDof> qd, vd, ad, d_new, d_ref;
      for (int i = 0; i < m.nq; ++i) {
        qd[i] = q[i].v;
        vd[i] = v[i].d;
        ad[i] = a[i].dd;
      }
      inverse_dynamics<double>(m, qd, vd, ad, d_new);
      plain_inverse_dynamics<double>(m, qd, vd, ad, d_ref);
      for (int i = 0; i < m.nq; ++i) {
        ++compared;
        bit_diff += same_bits(d_new[i], d_ref[i]) ? 0 : 1;
        value_diff += d_new[i] == d_ref[i] ? 0 : 1;
      }
    }
  }
  EXPECT_GT(compared, 10000);
  EXPECT_EQ(value_diff, 0);
  EXPECT_EQ(bit_diff, 0) << "of " << compared;   // every other entry's bits equal
  // The rest states do have exact zeros of either sign (else this test would not see them).
  EXPECT_GT(signed_zeros, 0);
}

// S q for q = to_model_coordinates(x): the controller and the motor reference read S's index
// map (drive_side) instead of multiplying by the 6 x n S.  The means are never -0 (each sum
// starts from +0), so the index read gives the product's bits, exact zeros included.
TEST(FeedforwardToTheBit, DriveSideOfModelCoordinatesAsTheProduct) {
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  int compared = 0, bit_diff = 0, zeros = 0;
  for (Phase ph : {Phase::DS, Phase::LSS, Phase::RSS}) {
    const FlexibleJointModel& fm = stock_models()->model(ph);
    ASSERT_TRUE(fm.S_is_selection);
    for (int k = 0; k < 2000; ++k) {
      Vec6 x;
      for (int i = 0; i < kNumDrives; ++i) {
        const int pick = static_cast<int>(rng() % 4);   // exact zeros of either sign, often
        x[i] = pick == 0 ? 0.0 : pick == 1 ? -0.0 : u(rng);
      }
      const VecN q = to_model_coordinates(fm, x);
      const Vec6 fast = drive_side(fm, q), product = fm.S * q;
      for (int i = 0; i < kNumDrives; ++i) {
        ++compared;
        zeros += product[i] == 0.0 ? 1 : 0;
        bit_diff += same_bits(fast[i], product[i]) ? 0 : 1;
      }
    }
  }
  EXPECT_GT(zeros, 1000);
  EXPECT_EQ(bit_diff, 0) << "of " << compared;
}

// (S^T)^+ f as the index map (drive_share) against the product with the decomposition's
// matrix: the same bits for every non-zero result, an equal (zero) value otherwise.
TEST(FeedforwardToTheBit, DriveShareOfJointTorquesAsTheProduct) {
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> u(-30.0, 30.0);
  int compared = 0, bit_diff = 0, zeros = 0;
  for (Phase ph : {Phase::DS, Phase::LSS, Phase::RSS}) {
    const FlexibleJointModel& fm = stock_models()->model(ph);
    ASSERT_TRUE(fm.St_pinv_is_selection) << phase_name(ph);
    for (int k = 0; k < 2000; ++k) {
      VecN f(fm.nq());
      for (int j = 0; j < fm.nq(); ++j) {
        const int pick = static_cast<int>(rng() % 4);
        f[j] = pick == 0 ? 0.0 : pick == 1 ? -0.0 : u(rng);
      }
      const Vec6 fast = drive_share(fm, f), product = fm.St_pinv * f;
      for (int i = 0; i < kNumDrives; ++i) {
        ++compared;
        if (product[i] == 0.0) {
          ++zeros;
          bit_diff += fast[i] == 0.0 ? 0 : 1;
        } else {
          bit_diff += same_bits(fast[i], product[i]) ? 0 : 1;
        }
      }
    }
  }
  EXPECT_GT(zeros, 1000);
  EXPECT_EQ(bit_diff, 0) << "of " << compared;
}
