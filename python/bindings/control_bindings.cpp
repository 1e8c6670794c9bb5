// Bindings of the controllers, gains, linearisation and stability criteria.
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "coman/core/controller.hpp"
#include "coman/core/controller_registry.hpp"
#include "coman/core/criteria.hpp"
#include "coman/core/errors.hpp"
#include "coman/core/gains.hpp"
#include "coman/core/inverse_dynamics.hpp"
#include "coman/core/linear_model.hpp"
#include "py_model.hpp"

namespace py = pybind11;
using namespace coman;
using namespace coman::py_bind;

namespace {

// The paper's law variant of a registered controller name (the closed-loop analysis is
// of that law); the registry names the choices.
ControllerType ctype(const std::string& s) {
  const ControllerInfo& c = controller_or_throw(s, "controller");
  if (c.code > static_cast<int>(ControllerType::C))
    throw py::value_error("controller: " + s + " is not one of the paper's A, B, C (the analysis is of their law)");
  return static_cast<ControllerType>(c.code);
}

Phase phase_of(const std::string& s) {
  Phase p;
  if (parse_phase(s, p)) return p;
  throw py::value_error("phase: expected 'DS', 'LSS' or 'RSS', got '" + s + "'");
}

PhaseGains gains_from(const py::dict& d) {
  PhaseGains g;
  for (auto item : d) {
    const std::string k = item.first.cast<std::string>();
    const Vec6 v = to6(item.second.cast<Vec>(), k.c_str());
    if (!v.allFinite()) throw py::value_error("gains: " + k + " must be finite");
    if (k == "K_m1") g.K_m1 = v;
    else if (k == "K_m2") g.K_m2 = v;
    else if (k == "K_j1") g.K_j1 = v;
    else if (k == "K_j2") g.K_j2 = v;
    else throw py::key_error("gains: unknown gain '" + k + "' (K_m1, K_m2, K_j1, K_j2)");
  }
  return g;
}

py::dict gains_to(const PhaseGains& g) {
  py::dict d;
  d["K_m1"] = Vec(g.K_m1);
  d["K_m2"] = Vec(g.K_m2);
  d["K_j1"] = Vec(g.K_j1);
  d["K_j2"] = Vec(g.K_j2);
  return d;
}

JointReference reference_from(const VecRef& q, py::object qd, py::object qdd, py::object q3,
                              py::object q4) {
  JointReference r;
  r.q = to6(q, "q_d");
  if (!qd.is_none()) r.qd = to6(qd.cast<Vec>(), "qd_d");
  if (!qdd.is_none()) r.qdd = to6(qdd.cast<Vec>(), "qdd_d");
  if (!q3.is_none()) r.q3 = to6(q3.cast<Vec>(), "q3_d");
  if (!q4.is_none()) r.q4 = to6(q4.cast<Vec>(), "q4_d");
  return r;
}

// A feed-forward name (feedforward.hpp) or ValueError naming it.
unsigned feedforward_terms(const std::string& name) {
  unsigned t = 0;
  std::string why;
  if (!parse_feedforward(name, t, why)) throw py::value_error("feedforward: " + why);
  return t;
}

// Any registered controller, built through the registry.
class PyController {
 public:
  PyController(const PyModel& m, const std::string& type, const py::dict& gains, bool tracking,
               double limit, const std::string& feedforward)
      : fm_(m.shared()), info_(&controller_or_throw(type, "controller")) {
    ControllerParams p;
    p.gains = used_gains(*info_, gains_from(gains));
    p.feedforward = feedforward.empty() ? (tracking ? kFfExact : kFfGravityOnly) : feedforward_terms(feedforward);
    p.saturation = Saturation{Vec6::Constant(limit)};
    if (!p.saturation.limit.allFinite() || !(limit > 0.0))
      throw ConfigError("controller: voltage limit must be finite and > 0 for every drive");
    // A gain the controller needs and the dict left out would be a silent 0.
    const std::string bad = check_phase_gains(*info_, p.gains);
    if (!bad.empty()) throw py::value_error("gains: " + bad);
    ctrl_ = info_->make(*fm_, p);
  }
  py::dict compute(const VecRef& q, const VecRef& qdot, const VecRef& theta,
                   const VecRef& theta_dot, const VecRef& q_d, py::object qd_d, py::object qdd_d,
                   py::object q3_d, py::object q4_d) {
    SensorFrame s;
    s.q = to6(q, "q");
    s.qdot = to6(qdot, "qdot");
    s.theta = to6(theta, "theta");
    s.theta_dot = to6(theta_dot, "theta_dot");
    const JointReference r = reference_from(q_d, qd_d, qdd_d, q3_d, q4_d);
    ControlOutput out;
    ctrl_->update(s, r, out);
    py::dict d;
    d["volts"] = Vec(out.volts);
    d["unsaturated"] = Vec(out.unsaturated);
    d["saturated"] = static_cast<int>(out.saturated);
    d["fault"] = static_cast<int>(out.fault);
    d["theta_d"] = Vec(out.motor.theta);
    d["theta_dot_d"] = Vec(out.motor.theta_dot);
    d["v_ff"] = Vec(out.motor.v_ff);
    return d;
  }
  void activate(const VecRef& last) { ctrl_->activate(to6(last, "last_command")); }
  Vec gravity_compensation(const VecRef& q_d) {
    const auto* g = dynamic_cast<const GravityCompensationController*>(ctrl_.get());
    if (!g) throw py::value_error("gravity_compensation: controller " + info_->name + " is not the paper's law");
    return g->gravity_compensation(to6(q_d, "q_d"));
  }
  std::string type() const { return info_->name; }
  py::dict gains() const { return gains_to(ctrl_->gains()); }

 private:
  std::shared_ptr<const FlexibleJointModel> fm_;
  const ControllerInfo* info_;
  std::unique_ptr<JointController> ctrl_;
};

}  // namespace

void bind_control(py::module_& m) {
  py::class_<PyController>(m, "Controller",
                           "A registered joint controller (the paper's A (PDD), B (PPDD), C (PD) with "
                           "gravity compensation, or any other): sensor frame + reference -> volts")
      .def(py::init<const PyModel&, const std::string&, const py::dict&, bool, double, const std::string&>(),
           py::arg("model"), py::arg("type"), py::arg("gains"), py::arg("tracking") = false,
           py::arg("voltage_limit") = 24.0, py::arg("feedforward") = "",
           "feedforward: exact, gravity, none or terms joined by '+' (overrides tracking)")
      .def("compute", &PyController::compute, py::arg("q"), py::arg("qdot"), py::arg("theta"),
           py::arg("theta_dot"), py::arg("q_d"), py::arg("qd_d") = py::none(),
           py::arg("qdd_d") = py::none(), py::arg("q3_d") = py::none(), py::arg("q4_d") = py::none())
      .def("activate", &PyController::activate, py::arg("last_command"),
           "bumpless start: the command the controller before it was giving")
      .def("gravity_compensation", &PyController::gravity_compensation, py::arg("q_d"),
           "u_gc of eq. (8)/(12)")
      .def_property_readonly("type", &PyController::type)
      .def_property_readonly("gains", &PyController::gains);

  m.def("load_gains", [](const std::string& path) {
    const GainSet g = load_gains(path);
    py::dict out;
    for (const char* p : {"DS", "LSS", "RSS"}) {
      py::dict per;
      for (const ControllerGains& c : g.controllers)
        per[c.controller.c_str()] = gains_to(c.phase[static_cast<int>(phase_of(p))]);
      out[p] = per;
    }
    py::dict mir;
    for (const ControllerGains& c : g.controllers) mir[c.controller.c_str()] = bool(c.lss_mirrored);
    out["lss_mirrored"] = mir;
    return out;
  }, py::arg("path"), "parse and validate a gains file (config/gains.yaml)");
  m.def("save_gains", [](const py::dict& gains, const std::string& path, const std::string& header,
                         bool lss_mirror) {
    GainSet g;
    // The controllers of the DS block, in registry order (as load_gains reads them).
    const py::dict ds = gains["DS"].cast<py::dict>();
    for (auto item : ds) controller_or_throw(item.first.cast<std::string>(), "save_gains: DS");
    for (const ControllerInfo* ci : registered_controllers()) {
      if (!ds.contains(ci->name)) continue;
      ControllerGains& cg = g.entry(ci->name);
      for (const char* p : {"DS", "LSS", "RSS"}) {
        if (lss_mirror && std::string(p) == "LSS") continue;
        cg.phase[static_cast<int>(phase_of(p))] = gains_from(gains[p].cast<py::dict>()[ci->name.c_str()].cast<py::dict>());
      }
      if (lss_mirror) {
        cg.phase[static_cast<int>(Phase::LSS)] = mirror_gains(cg.phase[static_cast<int>(Phase::RSS)]);
        cg.lss_mirrored = true;
      }
    }
    save_gains(g, path, header);
  }, py::arg("gains"), py::arg("path"), py::arg("header") = "", py::arg("lss_mirror") = true);
  m.def("controllers", [] {
    py::list out;
    for (const ControllerInfo* c : registered_controllers()) {
      py::dict d;
      d["name"] = c->name;
      d["code"] = static_cast<int>(c->code);
      d["description"] = c->description;
      py::list uses;
      for (auto [bit, k] : {std::pair{kUsesKm1, "K_m1"}, {kUsesKm2, "K_m2"}, {kUsesKj1, "K_j1"}, {kUsesKj2, "K_j2"}})
        if (c->uses & bit) uses.append(k);
      d["gains"] = uses;
      out.append(d);
    }
    return out;
  }, "the registered controllers: name, wire code, description, the gains each uses");
  m.def("mirror_gains", [](const py::dict& g) { return gains_to(mirror_gains(gains_from(g))); });

  m.def("linearize", [](const PyModel& pm, const VecRef& q, bool with_gravity) {
    const LinearModel lm = linearize(pm.flex(), pm.q(q), with_gravity);
    return py::make_tuple(lm.A, lm.B);
  }, py::arg("model"), py::arg("q"), py::arg("with_gravity") = true, "(A, B) of eq. (18)");
  m.def("closed_loop", [](const PyModel& pm, const std::string& type, const py::dict& g,
                          const VecRef& q) {
    const ClosedLoop cl = closed_loop(pm.flex(), ctype(type), gains_from(g), pm.q(q));
    return py::make_tuple(cl.A, cl.B, cl.C);
  }, py::arg("model"), py::arg("type"), py::arg("gains"), py::arg("q"),
        "(A_cl, B_cl, C_cl): closed loop from the set-point q_d to the link positions q");
  m.def("structured_feedback", [](const PyModel& pm, const py::dict& g) {
    return structured_feedback(pm.flex(), gains_from(g));
  }, py::arg("model"), py::arg("gains"));
  m.def("decentralise", [](const PyModel& pm, const Eigen::MatrixXd& K) {
    const int nx = 2 * pm.flex().nx();
    if (K.rows() != kNumDrives || K.cols() != nx)
      throw py::value_error("K: expected shape (6, " + std::to_string(nx) + ")");
    return gains_to(decentralise(pm.flex(), K));
  }, py::arg("model"), py::arg("K"));
  m.def("gamma_pdd", [](const PyModel& pm, const py::dict& g) { return Vec(gamma_pdd(pm.flex(), gains_from(g))); },
        py::arg("model"), py::arg("gains"), "gamma of eq. (15) / gamma_0 of eq. (16), per drive");
  m.def("gamma_lqr", [](const PyModel& pm, const py::dict& g) { return Vec(gamma_lqr(pm.flex(), gains_from(g))); },
        py::arg("model"), py::arg("gains"), "gamma_LQR of eq. (21), per drive");
  m.def("dissipation_matrix", [](const PyModel& pm, const py::dict& g) {
    return dissipation_matrix(pm.flex(), gains_from(g)); }, py::arg("model"), py::arg("gains"));
  m.def("stiffness_matrix_lqr", [](const PyModel& pm, const py::dict& g) {
    return stiffness_matrix_lqr(pm.flex(), gains_from(g)); }, py::arg("model"), py::arg("gains"));
  m.def("motor_reference", [](const PyModel& pm, const VecRef& q_d, py::object qd, py::object qdd,
                              py::object q3, py::object q4, bool tracking, const std::string& feedforward) {
    MotorReference mr;
    const JointReference r = reference_from(q_d, qd, qdd, q3, q4);
    if (feedforward.empty()) motor_reference(pm.flex(), r, tracking, mr);
    else motor_reference(pm.flex(), r, feedforward_terms(feedforward), mr);
    py::dict d;
    d["theta"] = Vec(mr.theta);
    d["theta_dot"] = Vec(mr.theta_dot);
    d["theta_ddot"] = Vec(mr.theta_ddot);
    d["v_ff"] = Vec(mr.v_ff);
    return d;
  }, py::arg("model"), py::arg("q_d"), py::arg("qd_d") = py::none(), py::arg("qdd_d") = py::none(),
        py::arg("q3_d") = py::none(), py::arg("q4_d") = py::none(), py::arg("tracking") = true,
        py::arg("feedforward") = "",
        "theta_d, its rates and V_mff (eq. C1); feedforward: exact, gravity, none or terms joined "
        "by '+' (overrides tracking)");
  m.def("inverse_dynamics", [](const PyModel& pm, const VecRef& q, const VecRef& v, const VecRef& a) {
    std::array<double, kMaxDof> qq{}, vv{}, aa{}, t{};
    const VecN q_ = pm.q(q), v_ = pm.q(v, "v"), a_ = pm.q(a, "a");
    for (int i = 0; i < pm.n(); ++i) { qq[i] = q_[i]; vv[i] = v_[i]; aa[i] = a_[i]; }
    inverse_dynamics<double>(pm.rigid(), qq, vv, aa, t);
    Vec out(pm.n());
    for (int i = 0; i < pm.n(); ++i) out[i] = t[i];
    return out;
  }, py::arg("model"), py::arg("q"), py::arg("v"), py::arg("a"), "M a + C v - tau_g (RNEA)");
}
