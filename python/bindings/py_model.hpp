// PyModel: one phase model with its own workspace, shared by the binding files.
#pragma once

#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "coman/core/coman_models.hpp"
#include "coman/core/gravity_bound.hpp"
#include "coman/core/planar_dynamics.hpp"

namespace coman::py_bind {

namespace py = pybind11;
using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;
using VecRef = Eigen::Ref<const Eigen::VectorXd>;

inline VecN to_q(const VecRef& x, int n, const char* what, const std::string& model) {
  if (x.size() != n)
    throw py::value_error(std::string(what) + ": expected " + std::to_string(n) +
                          " values for model " + model + ", got " + std::to_string(x.size()));
  return VecN(x);
}

inline Vec6 to6(const VecRef& x, const char* what) {
  if (x.size() != kNumDrives)
    throw py::value_error(std::string(what) + ": expected " + std::to_string(kNumDrives) +
                          " values (one per drive), got " + std::to_string(x.size()));
  return Vec6(x);
}

// One phase model plus its own workspace.
class PyModel {
 public:
  PyModel(std::shared_ptr<const FlexibleJointModel> fm) : fm_(std::move(fm)), data_(fm_->rigid) {}

  const PlanarModel& rigid() const { return fm_->rigid; }
  const FlexibleJointModel& flex() const { return *fm_; }
  const std::shared_ptr<const FlexibleJointModel>& shared() const { return fm_; }
  int n() const { return fm_->rigid.nq; }
  VecN q(const VecRef& x, const char* what = "q") const { return to_q(x, n(), what, rigid().name); }

  Mat mass_matrix(const VecRef& q_) { return coman::mass_matrix(rigid(), data_, q(q_)); }
  Vec gravity(const VecRef& q_) { return gravity_torque(rigid(), data_, q(q_)); }
  Mat gravity_jacobian(const VecRef& q_) { return coman::gravity_jacobian(rigid(), data_, q(q_)); }
  Mat coriolis_matrix(const VecRef& q_, const VecRef& v) {
    return coman::coriolis_matrix(rigid(), data_, q(q_), q(v, "v"));
  }
  Vec coriolis(const VecRef& q_, const VecRef& v) {
    return coriolis_times_velocity(rigid(), data_, q(q_), q(v, "v"));
  }
  double potential(const VecRef& q_) { return potential_energy(rigid(), data_, q(q_)); }
  double kinetic(const VecRef& q_, const VecRef& v) {
    return kinetic_energy(rigid(), data_, q(q_), q(v, "v"));
  }
  Vec com(const VecRef& q_) { return com_position(rigid(), data_, q(q_)); }
  Vec com_vel(const VecRef& q_, const VecRef& v) {
    return com_velocity(rigid(), data_, q(q_), q(v, "v"));
  }
  int frame(const std::string& name) const {
    const int f = rigid().frame_index(name);
    if (f < 0) throw py::key_error("model " + rigid().name + " has no frame '" + name + "'");
    return f;
  }
  Vec frame_pos(const std::string& name, const VecRef& q_) {
    return frame_position(rigid(), data_, q(q_), frame(name));
  }
  double frame_pitch_(const std::string& name, const VecRef& q_) {
    return frame_pitch(rigid(), data_, q(q_), frame(name));
  }
  Vec swing_point(int f, const VecRef& q_) {
    if (f < 0) throw py::value_error("model " + rigid().name + " has no swing foot");
    return frame_position(rigid(), data_, q(q_), f);
  }
  py::tuple forward_dynamics(const VecRef& q_, const VecRef& v, const VecRef& th,
                             const VecRef& thd, const VecRef& V) {
    VecN qdd;
    Vec6 thdd;
    flexible_forward_dynamics(flex(), data_, q(q_), q(v, "v"), to6(th, "theta"),
                              to6(thd, "theta_dot"), to6(V, "V"), qdd, thdd);
    return py::make_tuple(Vec(qdd), Vec(thdd));
  }
  double energy(const VecRef& q_, const VecRef& v, const VecRef& th, const VecRef& thd) {
    return flexible_energy(flex(), data_, q(q_), q(v, "v"), to6(th, "theta"),
                           to6(thd, "theta_dot"));
  }
  Mat inertia_F(const VecRef& q_) { return flexible_inertia(flex(), data_, q(q_)); }
  Mat stiffness(const py::object& km1) {
    Vec6 k;
    if (py::isinstance<py::float_>(km1) || py::isinstance<py::int_>(km1))
      k.setConstant(km1.cast<double>());
    else
      k = to6(km1.cast<Vec>(), "K_m1");
    return stiffness_matrix(flex(), k);
  }
  PyModel with_sea(py::dict changes) const {
    auto fm = std::make_shared<FlexibleJointModel>(*fm_);
    SeaParams sea;
    for (auto item : changes) {
      const std::string k = item.first.cast<std::string>();
      const Vec6 val = to6(item.second.cast<Vec>(), k.c_str());
      if (k == "P") fm->P = val;
      else if (k == "J") fm->J = val;
      else if (k == "D") fm->D = val;
      else if (k == "KVT") fm->KVT = val;
      else if (k == "N") fm->N = (fm->S.transpose() * val.asDiagonal() * fm->S).diagonal();
      else throw py::key_error("with_sea: unknown parameter '" + k + "' (P, J, D, N, KVT)");
    }
    return PyModel(fm);
  }
  py::dict gravity_bound(int random_starts, int refine, std::uint64_t seed) const {
    GravityBoundOptions o;
    o.random_starts = random_starts;
    o.refine = refine;
    o.seed = seed;
    const GravityBound b = gravity_hessian_bound(rigid(), o);
    py::dict d;
    d["alpha"] = b.alpha;
    d["q"] = Vec(b.q_at_max);
    d["evaluations"] = b.evaluations;
    return d;
  }

 private:
  std::shared_ptr<const FlexibleJointModel> fm_;
  PlanarData data_;
};

}  // namespace coman::py_bind
