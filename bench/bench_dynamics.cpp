// Timing of the planar closed-form dynamics (coman_core) and, when built with Pinocchio
// (COMAN_BENCH_WITH_PINOCCHIO, see bench/CMakeLists.txt), of Pinocchio's C++ algorithms
// for the same quantity on the same model, in the same run.
//
//   quantity           ours                                Pinocchio
//   mass_matrix        mass_matrix                         crba + fill of the lower triangle
//   gravity            gravity_torque (= -g(q))            computeGeneralizedGravity
//   coriolis_v         coriolis_times_velocity             nonLinearEffects, gravity zeroed
//   gravity_jacobian   gravity_jacobian (= -dg/dq)         computeGeneralizedGravityDerivatives
//   inverse_dynamics   inverse_dynamics<double> (RNEA)     rnea(q, v, a)
//
// Benchmark names are "<quantity>/<model>/<impl>" (impl: ours, pinocchio,
// pinocchio_unaligned); bench/run_dynamics turns the JSON output into a table.  Every benchmark cycles through a fixed set of random
// configurations inside the joint limits, and reports heap allocations per call as the
// counter "allocs_per_call".
//
// Before anything is timed, our results are checked against Pinocchio's for every
// configuration (relative 1e-9), including M a + C v - tau_g composed from our routines
// against rnea; a mismatch aborts the run, since the timings would then compare different
// models.
//
// The Pinocchio model is built programmatically from our PlanarModel (no URDF parser: the
// pin wheel's urdfdom 6 must not meet Debian's urdfdom 3 that coman_core links).  Body i
// gets a revolute joint about +y (JointModelRY); a joint reversed because the tree is rooted
// at the support foot (sign -1) turns about -y, which is written as JointModelRY inside a
// joint frame flipped by Rx(pi) -- Rx(pi) Ry(q) Rx(pi)^T = Ry(-q) -- so Pinocchio runs its
// fastest joint type everywhere.  The same model with JointModelRevoluteUnaligned(0,-1,0)
// is built as a cross-check of the flip (verified, and timed as "pinocchio_unaligned").
#include <benchmark/benchmark.h>

#include <random>

#include "coman/core/controller.hpp"
#include "coman/core/gains.hpp"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <memory>
#include <new>
#include <random>
#include <string>
#include <vector>

#include "coman/core/coman_models.hpp"
#include "coman/core/inverse_dynamics.hpp"
#include "coman/core/planar_dynamics.hpp"

#ifdef COMAN_BENCH_WITH_PINOCCHIO
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea-derivatives.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>
#endif

// Heap-allocation counter shared with the tests (operator new replaced, glibc's malloc
// family wrapped: Eigen's dynamic-size storage goes to std::malloc directly).
#include "alloc_counter.hpp"
#define COMAN_BENCH_COUNT_MALLOC COMAN_TEST_COUNT_MALLOC

namespace {

using coman::test::AllocCounter;

[[noreturn]] void die(const std::string& msg) {
  std::fprintf(stderr, "bench_dynamics: %s\n", msg.c_str());
  std::exit(2);
}

// The instrument must see both kinds of allocation, or a zero would mean nothing.
void check_alloc_counter() {
  long via_new = 0, via_eigen = 0;
  {
    AllocCounter c;
    auto* v = new std::vector<double>(100);
    benchmark::DoNotOptimize(v->data());
    via_new = c.stop();
    delete v;
  }
  {
    AllocCounter c;
    Eigen::VectorXd x = Eigen::VectorXd::Zero(100);
    benchmark::DoNotOptimize(x.data());
    via_eigen = c.stop();
  }
  if (via_new < 1) die("allocation counter does not see operator new");
  if (COMAN_BENCH_COUNT_MALLOC && via_eigen < 1)
    die("allocation counter does not see Eigen heap storage (malloc wrapper not interposed)");
}

constexpr int kConfigs = 64;   // power of two: the index cycles with a mask

struct Case {
  std::string label;   // "LSS", "DS"
  const coman::PlanarModel* m = nullptr;
  std::vector<coman::VecN> q, v, a;
#ifdef COMAN_BENCH_WITH_PINOCCHIO
  pinocchio::Model pin, pin0;         // RY joints with flipped frames; gravity on / zero
  pinocchio::Model pin_ua, pin_ua0;   // RevoluteUnaligned variant; gravity on / zero
  std::vector<Eigen::VectorXd> pq, pv, pa;
#endif
};

#ifdef COMAN_BENCH_WITH_PINOCCHIO
// Our PlanarModel as a Pinocchio model.  Frames: Pinocchio's joint frame i sits at the
// joint point p_i with orientation Ry(phi_i) F_i, F_i = Rx(pi) for a reversed joint when
// `flip` (else identity).  Child placements and CoMs follow from the planar data:
//   joint point of i in the frame of parent joint p:  F_p^T (joint_in_parent_i - joint_in_body_p)
//   CoM of i in its joint frame:                      F_i^T (com_i - joint_in_body_i)
pinocchio::Model to_pinocchio(const coman::PlanarModel& m, bool flip, double gravity) {
  using pinocchio::SE3;
  auto v3 = [](const coman::Vec2& p) { return Eigen::Vector3d(p[0], 0.0, p[1]); };
  const Eigen::Matrix3d Fx = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();   // Rx(pi)
  pinocchio::Model pm;
  pm.name = m.name;
  std::vector<Eigen::Matrix3d> F(m.nq);
  std::vector<pinocchio::JointIndex> jid(m.nq);
  for (int i = 0; i < m.nq; ++i) {
    const coman::PlanarBody& b = m.bodies[i];
    const bool reversed = b.sign < 0.0;
    F[i] = (flip && reversed) ? Fx : Eigen::Matrix3d::Identity();
    Eigen::Matrix3d Fp = Eigen::Matrix3d::Identity();
    Eigen::Vector3d t;
    pinocchio::JointIndex parent = 0;
    if (b.parent < 0) {
      t = v3(m.base_origin_world + b.joint_in_parent);
    } else {
      Fp = F[b.parent];
      parent = jid[b.parent];
      t = Fp.transpose() * v3(b.joint_in_parent - m.bodies[b.parent].joint_in_body);
    }
    const SE3 placement(Fp.transpose() * F[i], t);
    if (reversed && !flip) {
      jid[i] = pm.addJoint(parent, pinocchio::JointModelRevoluteUnaligned(0.0, -1.0, 0.0),
                           placement, m.joint_names[i]);
    } else {
      jid[i] = pm.addJoint(parent, pinocchio::JointModelRY(), placement, m.joint_names[i]);
    }
    // Only the pitch inertia matters (every angular velocity is along y); the other two
    // principal moments are set equal to it to keep the spatial inertia physical.
    const Eigen::Matrix3d I = Eigen::Matrix3d::Identity() * b.inertia;
    pm.appendBodyToJoint(jid[i],
                         pinocchio::Inertia(b.mass, F[i].transpose() * v3(b.com - b.joint_in_body),
                                            F[i].transpose() * I * F[i]));
  }
  pm.lowerPositionLimit = m.lower;
  pm.upperPositionLimit = m.upper;
  pm.gravity.linear(Eigen::Vector3d(0.0, 0.0, -gravity));
  pm.gravity.angular().setZero();
  return pm;
}

struct PinWork {
  explicit PinWork(const pinocchio::Model& m)
      : data(m), dg(Eigen::MatrixXd::Zero(m.nv, m.nv)) {}
  pinocchio::Data data;
  Eigen::MatrixXd dg;
};

void fill_lower(Eigen::MatrixXd& M) {
  M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
}

// max |ours - ref| <= 1e-9 max(|ours|, |ref|), elementwise maxima over the whole result.
void expect_close(const std::string& what, const Case& c, int k, const Eigen::MatrixXd& ours,
                  const Eigen::MatrixXd& ref) {
  if (ours.rows() != ref.rows() || ours.cols() != ref.cols())
    die("MISMATCH in " + what + " on " + c.label + ": sizes differ");
  const double scale = std::max(ours.cwiseAbs().maxCoeff(), ref.cwiseAbs().maxCoeff());
  const double err = (ours - ref).cwiseAbs().maxCoeff();
  if (!(err <= 1e-9 * scale)) {
    char buf[256];
    std::snprintf(buf, sizeof buf, "max |diff| = %.3e, max |value| = %.3e (tolerance 1e-9 relative)",
                  err, scale);
    std::fprintf(stderr, "ours =\n");
    for (int r = 0; r < ours.rows(); ++r) {
      for (int col = 0; col < ours.cols(); ++col) std::fprintf(stderr, " %+.12e", ours(r, col));
      std::fprintf(stderr, "\n");
    }
    std::fprintf(stderr, "pinocchio =\n");
    for (int r = 0; r < ref.rows(); ++r) {
      for (int col = 0; col < ref.cols(); ++col) std::fprintf(stderr, " %+.12e", ref(r, col));
      std::fprintf(stderr, "\n");
    }
    die("MISMATCH between our " + what + " and Pinocchio's on model " + c.label +
        ", configuration " + std::to_string(k) + ": " + buf +
        ". The benchmark would compare different models; not timing anything.");
  }
}

void verify_against(const Case& c, const pinocchio::Model& pin, const std::string& variant) {
  const coman::PlanarModel& m = *c.m;
  coman::PlanarData d(m);
  PinWork w(pin);
  pinocchio::Model pin0 = pin;
  pin0.gravity.setZero();
  pinocchio::Data d0(pin0);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(m.nq);
  for (int k = 0; k < kConfigs; ++k) {
    const Eigen::VectorXd& q = c.pq[k];
    const Eigen::VectorXd& v = c.pv[k];
    const Eigen::VectorXd& a = c.pa[k];
    const std::string sfx = " (" + variant + ")";

    Eigen::MatrixXd M = pinocchio::crba(pin, w.data, q);
    fill_lower(M);
    expect_close("mass matrix" + sfx, c, k, coman::mass_matrix(m, d, c.q[k]), M);

    const Eigen::VectorXd g = pinocchio::computeGeneralizedGravity(pin, w.data, q);
    expect_close("gravity torque (ours = -g)" + sfx, c, k, coman::gravity_torque(m, d, c.q[k]), -g);

    const Eigen::VectorXd cv = pinocchio::nonLinearEffects(pin0, d0, q, v);
    expect_close("C(q,v) v" + sfx, c, k, coman::coriolis_times_velocity(m, d, c.q[k], c.v[k]), cv);
    const Eigen::VectorXd cv2 = pinocchio::rnea(pin, w.data, q, v, zero) - g;
    expect_close("C(q,v) v vs rnea(q,v,0) - g" + sfx, c, k, coman::coriolis_times_velocity(m, d, c.q[k], c.v[k]), cv2);
    expect_close("C(q,v) v vs coriolis_matrix(q,v) v" + sfx, c, k,
                 coman::MatN(coman::coriolis_matrix(m, d, c.q[k], c.v[k])) * c.v[k], cv);

    w.dg.setZero();
    pinocchio::computeGeneralizedGravityDerivatives(pin, w.data, q, w.dg);
    expect_close("gravity jacobian (ours = -dg/dq)" + sfx, c, k, coman::gravity_jacobian(m, d, c.q[k]),
                 -w.dg);

    const Eigen::VectorXd tau = pinocchio::rnea(pin, w.data, q, v, a);
    coman::VecN ours(m.nq);
    coman::inverse_dynamics<double>(m, c.q[k], c.v[k], c.a[k], ours);
    expect_close("inverse dynamics vs rnea" + sfx, c, k, ours, tau);
    const coman::VecN composed = coman::MatN(coman::mass_matrix(m, d, c.q[k])) * c.a[k] +
                                 coman::coriolis_times_velocity(m, d, c.q[k], c.v[k]) -
                                 coman::gravity_torque(m, d, c.q[k]);
    expect_close("M a + C v - tau_g vs rnea" + sfx, c, k, composed, tau);
  }
}
#endif  // COMAN_BENCH_WITH_PINOCCHIO

std::vector<std::unique_ptr<Case>> make_cases(const coman::ComanModels& models) {
  std::vector<std::unique_ptr<Case>> out;
  std::mt19937_64 rng(20180101);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (const coman::FlexibleJointModel* fm : {&models.lss, &models.ds}) {
    auto c = std::make_unique<Case>();
    c->m = &fm->rigid;
    c->label = coman::phase_name(fm->phase);
    const coman::PlanarModel& m = *c->m;
    for (int k = 0; k < kConfigs; ++k) {
      coman::VecN q(m.nq), v(m.nq), a(m.nq);
      for (int i = 0; i < m.nq; ++i) {
        q[i] = m.lower[i] + u(rng) * (m.upper[i] - m.lower[i]);
        v[i] = -2.0 + 4.0 * u(rng);
        a[i] = -5.0 + 10.0 * u(rng);
      }
      c->q.push_back(q);
      c->v.push_back(v);
      c->a.push_back(a);
    }
#ifdef COMAN_BENCH_WITH_PINOCCHIO
    c->pin = to_pinocchio(m, /*flip=*/true, m.gravity);
    c->pin0 = c->pin;
    c->pin0.gravity.setZero();
    c->pin_ua = to_pinocchio(m, /*flip=*/false, m.gravity);
    c->pin_ua0 = c->pin_ua;
    c->pin_ua0.gravity.setZero();
    for (int k = 0; k < kConfigs; ++k) {
      c->pq.emplace_back(c->q[k]);
      c->pv.emplace_back(c->v[k]);
      c->pa.emplace_back(c->a[k]);
    }
#endif
    out.push_back(std::move(c));
  }
  return out;
}

// Runs f(k) for k cycling through the configurations; counts heap allocations in the loop.
template <class F>
void timed(benchmark::State& st, F&& f) {
  f(0);   // warm up caches (and any lazy first-call work) outside the count
  int k = 0;
  AllocCounter count;
  for (auto _ : st) {
    f(k);
    k = (k + 1) & (kConfigs - 1);
  }
  const long n = count.stop();
  st.counters["allocs_per_call"] =
      benchmark::Counter(static_cast<double>(n), benchmark::Counter::kAvgIterations);
}

void add(const std::string& quantity, const Case& c, const std::string& impl,
         std::function<void(benchmark::State&)> fn) {
  benchmark::RegisterBenchmark((quantity + "/" + c.label + "/" + impl).c_str(),
                               [fn](benchmark::State& st) { fn(st); });
}

void register_ours(const Case& c) {
  const coman::PlanarModel& m = *c.m;
  auto d = std::make_shared<coman::PlanarData>(m);
  const Case* pc = &c;
  add("mass_matrix", c, "ours", [&m, d, pc](benchmark::State& st) {
    timed(st, [&](int k) { benchmark::DoNotOptimize(coman::mass_matrix(m, *d, pc->q[k]).data()); });
  });
  add("gravity", c, "ours", [&m, d, pc](benchmark::State& st) {
    timed(st, [&](int k) { benchmark::DoNotOptimize(coman::gravity_torque(m, *d, pc->q[k]).data()); });
  });
  add("coriolis_v", c, "ours", [&m, d, pc](benchmark::State& st) {
    timed(st, [&](int k) {
      benchmark::DoNotOptimize(coman::coriolis_times_velocity(m, *d, pc->q[k], pc->v[k]).data());
    });
  });
  add("gravity_jacobian", c, "ours", [&m, d, pc](benchmark::State& st) {
    timed(st, [&](int k) { benchmark::DoNotOptimize(coman::gravity_jacobian(m, *d, pc->q[k]).data()); });
  });
  add("inverse_dynamics", c, "ours", [&m, pc](benchmark::State& st) {
    coman::VecN tau(m.nq);
    timed(st, [&](int k) {
      coman::inverse_dynamics<double>(m, pc->q[k], pc->v[k], pc->a[k], tau);
      benchmark::DoNotOptimize(tau.data());
      benchmark::ClobberMemory();
    });
  });
}

// One full controller step (controller B with the tracking feed-forward of eqs. C1-C2, the
// configuration the daemon runs while walking), from a sensor frame to saturated volts.
void register_controller(const coman::FlexibleJointModel& fm, const std::string& label) {
  auto gains = std::make_shared<coman::GainSet>(coman::load_gains(COMAN_SOURCE_DIR "/config/gains.yaml"));
  auto ctrl = std::make_shared<coman::GravityCompensationController>(
      fm, coman::ControllerType::B, gains->get(fm.phase, coman::ControllerType::B), true,
      coman::Saturation{});
  auto frames = std::make_shared<std::vector<std::pair<coman::SensorFrame, coman::JointReference>>>();
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  for (int k = 0; k < kConfigs; ++k) {
    coman::SensorFrame s;
    coman::JointReference r;
    for (int i = 0; i < 6; ++i) {
      s.q[i] = u(rng); s.qdot[i] = u(rng); s.theta[i] = u(rng); s.theta_dot[i] = u(rng);
      r.q[i] = u(rng); r.qd[i] = u(rng); r.qdd[i] = u(rng); r.q3[i] = u(rng); r.q4[i] = u(rng);
    }
    frames->emplace_back(s, r);
  }
  benchmark::RegisterBenchmark(("controller_B_ff/" + label + "/ours").c_str(),
                               [ctrl, frames, gains](benchmark::State& st) {
    coman::ControlOutput out;
    timed(st, [&](int k) {
      ctrl->compute((*frames)[k].first, (*frames)[k].second, out);
      benchmark::DoNotOptimize(out.volts.data());
      benchmark::ClobberMemory();
    });
  });
}

#ifdef COMAN_BENCH_WITH_PINOCCHIO
void register_pinocchio(const Case& c, const pinocchio::Model& pin, const pinocchio::Model& pin0,
                        const std::string& impl, bool all) {
  auto w = std::make_shared<PinWork>(pin);
  auto w0 = std::make_shared<PinWork>(pin0);
  const Case* pc = &c;
  const pinocchio::Model* pm = &pin;
  const pinocchio::Model* pm0 = &pin0;
  add("mass_matrix", c, impl, [pm, w, pc](benchmark::State& st) {
    timed(st, [&](int k) {
      pinocchio::crba(*pm, w->data, pc->pq[k]);
      fill_lower(w->data.M);
      benchmark::DoNotOptimize(w->data.M.data());
      benchmark::ClobberMemory();
    });
  });
  if (all) {
    add("gravity", c, impl, [pm, w, pc](benchmark::State& st) {
      timed(st, [&](int k) {
        benchmark::DoNotOptimize(pinocchio::computeGeneralizedGravity(*pm, w->data, pc->pq[k]).data());
        benchmark::ClobberMemory();
      });
    });
    add("coriolis_v", c, impl, [pm0, w0, pc](benchmark::State& st) {
      timed(st, [&](int k) {
        benchmark::DoNotOptimize(
            pinocchio::nonLinearEffects(*pm0, w0->data, pc->pq[k], pc->pv[k]).data());
        benchmark::ClobberMemory();
      });
    });
    add("gravity_jacobian", c, impl, [pm, w, pc](benchmark::State& st) {
      timed(st, [&](int k) {
        pinocchio::computeGeneralizedGravityDerivatives(*pm, w->data, pc->pq[k], w->dg);
        benchmark::DoNotOptimize(w->dg.data());
        benchmark::ClobberMemory();
      });
    });
  }
  add("inverse_dynamics", c, impl, [pm, w, pc](benchmark::State& st) {
    timed(st, [&](int k) {
      benchmark::DoNotOptimize(pinocchio::rnea(*pm, w->data, pc->pq[k], pc->pv[k], pc->pa[k]).data());
      benchmark::ClobberMemory();
    });
  });
}
#endif

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  check_alloc_counter();

  auto models = coman::load_coman_models(COMAN_SOURCE_DIR "/config/coman.yaml");
  auto cases = make_cases(*models);

#ifdef COMAN_BENCH_WITH_PINOCCHIO
  for (const auto& c : cases) {
    verify_against(*c, c->pin, "RY joints, flipped frames");
    verify_against(*c, c->pin_ua, "RevoluteUnaligned about -y");
    std::fprintf(stderr, "bench_dynamics: %s (%d DOF): ours == Pinocchio %s on %d configurations "
                 "(M, tau_g, C v, d tau_g/dq, inverse dynamics; relative 1e-9)\n",
                 c->label.c_str(), c->m->nq, PINOCCHIO_VERSION, kConfigs);
  }
  benchmark::AddCustomContext("pinocchio", PINOCCHIO_VERSION);
#else
  std::fprintf(stderr, "bench_dynamics: built without Pinocchio; timing our routines only\n");
  benchmark::AddCustomContext("pinocchio", "none");
#endif

  register_controller(models->lss, "LSS");
  register_controller(models->ds, "DS");
  for (const auto& c : cases) {
    register_ours(*c);
#ifdef COMAN_BENCH_WITH_PINOCCHIO
    register_pinocchio(*c, c->pin, c->pin0, "pinocchio", true);
    register_pinocchio(*c, c->pin_ua, c->pin_ua0, "pinocchio_unaligned", false);
#endif
  }
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
