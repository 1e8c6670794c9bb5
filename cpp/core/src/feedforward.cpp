#include "coman/core/feedforward.hpp"

#include <array>
#include <cmath>
#include <cstring>

#include "coman/core/inverse_dynamics.hpp"
#include "coman/core/jet.hpp"

namespace coman {

namespace {

struct TermName {
  const char* name;
  unsigned bit;
};
// "motor" first: feedforward_name prints it for the pair.
constexpr std::array<TermName, 8> kTermNames{{{"gravity", kFfGravity},
                                              {"coriolis", kFfCoriolis},
                                              {"inertia", kFfInertia},
                                              {"friction", kFfFriction},
                                              {"motor", kFfMotor},
                                              {"motor-inertia", kFfMotorInertia},
                                              {"motor-damping", kFfMotorDamping},
                                              {"rates", kFfRates}}};

}  // namespace

bool parse_feedforward(const std::string& text, unsigned& terms, std::string& error) {
  const std::string words = "exact, gravity, none, or terms joined by '+' (gravity, coriolis, inertia, "
                            "friction, motor, motor-inertia, motor-damping, rates)";
  if (text == "exact") {
    terms = kFfExact;
    return true;
  }
  if (text == "none") {
    terms = kFfNone;
    return true;
  }
  unsigned t = 0;
  std::size_t start = 0;
  while (true) {
    const std::size_t end = text.find('+', start);
    const std::string part = text.substr(start, end == std::string::npos ? std::string::npos : end - start);
    bool known = false;
    for (const TermName& n : kTermNames)
      if (part == n.name) {
        t |= n.bit;
        known = true;
      }
    if (!known) {
      error = "expected " + words + ", got '" + text + "'" + (part != text ? " ('" + part + "' unknown)" : "");
      return false;
    }
    if (end == std::string::npos) break;
    start = end + 1;
  }
  terms = t;
  return true;
}

std::string feedforward_name(unsigned terms) {
  if (terms == kFfExact) return "exact";
  if (terms == kFfNone) return "none";
  std::string s;
  unsigned left = terms;
  for (const TermName& n : kTermNames)
    if ((left & n.bit) == n.bit) {
      s += (s.empty() ? "" : "+") + std::string(n.name);
      left &= ~n.bit;
    }
  return s;
}

VecN to_model_coordinates(const FlexibleJointModel& fm, const Vec6& x) {
  // (S^T S)^-1 S^T x: (S^T S) is diagonal (each drive moves one joint), so each joint's
  // value is the mean of its drives' values.  With S an index map (every model of
  // coman.yaml) the sums read entries instead of multiplying by the 6 x n S (called ~15
  // times per control tick); the same sums in IEEE arithmetic (the zero products of the
  // matrix form add nothing), up to the sign of an exactly zero mean.  A non-finite entry
  // takes the matrix form, which spreads it to every joint (0 x inf = NaN), as before.
  // (The counts are the model's joint_drives: S's column sums, the same doubles.)
  if (fm.S_is_selection) {
    double sum[kMaxDof] = {};
    bool finite = true;
    for (int i = 0; i < kNumDrives; ++i) {
      finite &= static_cast<bool>(std::isfinite(x[i]));
      sum[fm.drive_joint[i]] += x[i];
    }
    if (finite) {
      const int n = fm.nq();
      VecN out(n);
      for (int j = 0; j < n; ++j) out[j] = sum[j] / fm.joint_drives[static_cast<std::size_t>(j)];
      return out;
    }
  }
  const VecN counts = fm.S.colwise().sum().transpose();
  return (fm.S.transpose() * x).cwiseQuotient(counts);
}

void motor_reference(const FlexibleJointModel& fm, const JointReference& ref, bool tracking,
                     MotorReference& out) {
  motor_reference(fm, ref, tracking ? kFfExact : kFfGravityOnly, out);
}

void motor_reference(const FlexibleJointModel& fm, const JointReference& ref, unsigned terms,
                     MotorReference& out) {
  const int n = fm.nq();
  const bool rates = terms & kFfRates;
  out.q_link = to_model_coordinates(fm, ref.q);
  std::array<Jet2, kMaxDof> q, v, a, zero, tau, part;
  VecN qd = VecN::Zero(n), qdd = VecN::Zero(n);   // model coordinates of the reference rates
  const bool moving = terms & (kFfCoriolis | kFfInertia | kFfFriction | kFfRates);
  if (moving) {
    qd = to_model_coordinates(fm, ref.qd);
    qdd = to_model_coordinates(fm, ref.qdd);
  }
  if (rates) {
    const VecN q3 = to_model_coordinates(fm, ref.q3);
    const VecN q4 = to_model_coordinates(fm, ref.q4);
    for (int i = 0; i < n; ++i) {
      q[i] = Jet2(out.q_link[i], qd[i], qdd[i]);
      v[i] = Jet2(qd[i], qdd[i], q3[i]);
      a[i] = Jet2(qdd[i], q3[i], q4[i]);
    }
  } else {
    // At the present sample, no time derivatives (the set-point laws).
    for (int i = 0; i < n; ++i) {
      q[i] = Jet2(out.q_link[i]);
      v[i] = Jet2(qd[i]);
      a[i] = Jet2(qdd[i]);
    }
  }
  for (int i = 0; i < n; ++i) zero[i] = Jet2(0.0);
  // RNEA(q, v, a) = M a + C v - tau_g; the terms asked for, by linearity in a and the
  // split RNEA(q, v, 0) - RNEA(q, 0, 0) = C v.  The exact and gravity-only variants take one
  // pass (as before the split existed).
  const unsigned link = terms & (kFfGravity | kFfCoriolis | kFfInertia);
  for (int i = 0; i < n; ++i) tau[i] = Jet2(0.0);
  auto add = [&] {
    for (int i = 0; i < n; ++i) tau[i] += part[i];
  };
  if (link == (kFfGravity | kFfCoriolis | kFfInertia)) {
    inverse_dynamics<Jet2>(fm.rigid, q, v, a, tau);
  } else if (link != 0) {
    // g = RNEA(q,0,0), c = RNEA(q,v,0) - g, i = RNEA(q,v,a) - RNEA(q,v,0)
    std::array<Jet2, kMaxDof> g, qv;
    const bool need_g = terms & (kFfGravity | kFfCoriolis);
    const bool need_qv = terms & (kFfCoriolis | kFfInertia);
    if (need_g) inverse_dynamics<Jet2>(fm.rigid, q, zero, zero, g);
    if (need_qv) inverse_dynamics<Jet2>(fm.rigid, q, v, zero, qv);
    if (terms & kFfGravity) {
      part = g;
      add();
    }
    if (terms & kFfCoriolis) {
      for (int i = 0; i < n; ++i) part[i] = qv[i] - g[i];
      add();
    }
    if (terms & kFfInertia) {
      inverse_dynamics<Jet2>(fm.rigid, q, v, a, part);
      for (int i = 0; i < n; ++i) part[i] -= qv[i];
      add();
    }
  }
  // f = tau + N v (link coordinates) -> drive side through (S^T)^+ and P^-1
  VecN f0(n), f1(n), f2(n);
  for (int i = 0; i < n; ++i) {
    const Jet2 fi = (terms & kFfFriction) ? tau[i] + Jet2(fm.N[i]) * v[i] : tau[i];
    f0[i] = fi.v;
    f1[i] = fi.d;
    f2[i] = fi.dd;
  }
  // S q_d as S's index map (drive_side; the same bits as the product for these means).
  const Vec6 Sq = drive_side(fm, out.q_link);
  const Vec6 Sqd = rates ? drive_side(fm, qd) : Vec6::Zero();
  const Vec6 Sqdd = rates ? drive_side(fm, qdd) : Vec6::Zero();
  // (S^T)^+ f as its index map too (drive_share).
  const Vec6 defl = drive_share(fm, f0).cwiseQuotient(fm.P);   // theta_d - S q_d
  out.theta = Sq + defl;
  out.theta_dot = Sqd + drive_share(fm, f1).cwiseQuotient(fm.P);
  out.theta_ddot = Sqdd + drive_share(fm, f2).cwiseQuotient(fm.P);
  const Vec6 spring = fm.P.cwiseProduct(defl);
  const unsigned motor = terms & kFfMotor;
  if (motor == kFfMotor)   // the exact sum, in the order eq. (C1) writes it
    out.v_ff = (fm.J.cwiseProduct(out.theta_ddot) + fm.D.cwiseProduct(out.theta_dot) + spring)
                   .cwiseQuotient(fm.KVT);
  else if (motor == kFfMotorInertia)
    out.v_ff = (fm.J.cwiseProduct(out.theta_ddot) + spring).cwiseQuotient(fm.KVT);
  else if (motor == kFfMotorDamping)
    out.v_ff = (fm.D.cwiseProduct(out.theta_dot) + spring).cwiseQuotient(fm.KVT);
  else
    out.v_ff = spring.cwiseQuotient(fm.KVT);
}

}  // namespace coman
