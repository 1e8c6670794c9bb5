// Bindings of the simulated plants (coman_sim) as the submodule coman._core.sim.
// Numpy arrays in and out; options as (nested) dicts, validated in C++; runs of many
// ticks (simulate_open_loop, simulate) stay in C++ and return numpy arrays.
#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <sstream>

#include "coman/core/errors.hpp"
#include "coman/core/gains.hpp"
#include "coman/sim/contact_plant.hpp"
#include "coman/sim/ft.hpp"
#include "coman/sim/mujoco_plant.hpp"
#include "coman/sim/plant.hpp"
#include "coman/sim/plant_registry.hpp"
#include "coman/sim/reduced_plant.hpp"
#include "coman/core/controller_registry.hpp"
#include "coman/sim/controller_policy.hpp"
#include "coman/sim/simulate.hpp"
#include "py_model.hpp"
#include "sensor_frame_dict.hpp"

namespace py = pybind11;
using namespace coman;
using namespace coman::sim;
using coman::py_bind::sensors_dict;
using coman::py_bind::to6;
using coman::py_bind::Vec;
using coman::py_bind::VecRef;

namespace {

Phase phase_of(const std::string& s) {
  Phase p;
  if (parse_phase(s, p)) return p;
  throw OptionsError("phase: expected 'DS', 'LSS' or 'RSS', got '" + s + "'");
}

Integrator integrator_of(const std::string& s) {
  for (Integrator i : {Integrator::Default, Integrator::SemiImplicitEuler, Integrator::RK4,
                       Integrator::Verlet})
    if (s == integrator_name(i)) return i;
  throw OptionsError("integrator: expected 'default', 'semi-implicit-euler', 'velocity-verlet' or "
                     "'rk4', got '" + s + "'");
}

Vec2 to2(const VecRef& x, const char* what) {
  if (x.size() != 2)
    throw OptionsError(std::string(what) + ": expected 2 values (x, z), got " +
                       std::to_string(x.size()));
  return Vec2(x);
}

Vec3 to3(const VecRef& x, const char* what) {
  if (x.size() != 3)
    throw OptionsError(std::string(what) + ": expected 3 values (x, z, pitch), got " +
                       std::to_string(x.size()));
  return Vec3(x);
}

// --- options <-> dicts ------------------------------------------------------------------
struct Field {
  const char* name;
  double* d = nullptr;
  bool* b = nullptr;
  std::uint64_t* u = nullptr;
  std::string* s = nullptr;
};

[[noreturn]] void unknown(const std::string& where, const std::string& key,
                          const std::vector<Field>& fields, const char* extra = nullptr) {
  std::ostringstream os;
  os << "plant option '" << where << key << "' is unknown; expected one of:";
  for (const Field& f : fields) os << " " << f.name;
  if (extra) os << " " << extra;
  throw OptionsError(os.str());
}

void set_fields(const py::dict& d, const std::string& where, const std::vector<Field>& fields) {
  for (auto item : d) {
    const std::string k = py::str(item.first);
    bool found = false;
    for (const Field& f : fields) {
      if (k != f.name) continue;
      found = true;
      try {
        if (f.d) *f.d = item.second.cast<double>();
        if (f.b) *f.b = item.second.cast<bool>();
        if (f.u) *f.u = item.second.cast<std::uint64_t>();
        if (f.s) {
          if (!py::isinstance<py::str>(item.second)) throw py::cast_error();
          *f.s = item.second.cast<std::string>();
        }
      } catch (const py::cast_error&) {
        throw OptionsError("plant option '" + where + k + "': wrong type (" +
                           std::string(py::str(py::type::of(item.second))) + ")");
      }
    }
    if (!found) unknown(where, k, fields);
  }
}

py::dict as_dict(const std::vector<Field>& fields) {
  py::dict d;
  for (const Field& f : fields) {
    if (f.d) d[f.name] = *f.d;
    if (f.b) d[f.name] = *f.b;
    if (f.u) d[f.name] = *f.u;
    if (f.s) d[f.name] = *f.s;
  }
  return d;
}

std::vector<Field> noise_fields(SensorNoise& n) {
  return {{"q", &n.q}, {"qdot", &n.qdot}, {"theta", &n.theta}, {"theta_dot", &n.theta_dot},
          {"tau", &n.tau}, {"force", &n.force}, {"torque", &n.torque}};
}
std::vector<Field> quant_fields(SensorQuantisation& n) {
  return {{"q", &n.q}, {"qdot", &n.qdot}, {"theta", &n.theta}, {"theta_dot", &n.theta_dot},
          {"tau", &n.tau}, {"force", &n.force}, {"torque", &n.torque}};
}
std::vector<Field> sensor_fields(SensorOptions& s) {
  return {{"noise", nullptr, &s.noise}, {"seed", nullptr, nullptr, &s.seed},
          {"quantise", nullptr, &s.quantise}, {"delay_one_tick", nullptr, &s.delay_one_tick}};
}
std::vector<Field> fall_fields(FallBounds& f) {
  return {{"pitch_min", &f.pitch_min}, {"pitch_max", &f.pitch_max},
          {"height_min", &f.height_min}, {"height_max", &f.height_max}};
}
std::vector<Field> contact_fields(ContactOptions& c) {
  return {{"heel_x", &c.heel_x},
          {"toe_x", &c.toe_x},
          {"stiffness", &c.stiffness},
          {"damping", &c.damping},
          {"friction", &c.friction},
          {"tangential_stiffness", &c.tangential_stiffness},
          {"tangential_damping", &c.tangential_damping},
          {"ground", nullptr, &c.ground},
          {"lock_joints", nullptr, &c.lock_joints}};
}
std::vector<Field> mujoco_fields(MujocoOptions& m) {
  return {{"model", nullptr, nullptr, nullptr, &m.model}, {"joint_map", nullptr, nullptr, nullptr, &m.joint_map}};
}
std::vector<Field> top_fields(PlantOptions& o) {
  return {{"io_period", &o.io_period},
          {"internal_step", &o.internal_step},
          {"saturate_voltage", nullptr, &o.saturate_voltage}};
}

py::dict need_dict(const py::handle& h, const std::string& key) {
  if (!py::isinstance<py::dict>(h)) throw OptionsError("plant option '" + key + "' must be a dict");
  return py::reinterpret_borrow<py::dict>(h);
}

// imperfections: a preset name ("none", "paper-like") or a dict with an optional "preset"
// and any field of Imperfections (docs/sim.md).
Imperfections imperfections_from(const py::handle& h) {
  if (py::isinstance<py::str>(h)) return imperfections_preset(h.cast<std::string>(), 1);
  py::dict d = need_dict(h, "imperfections");
  Imperfections imp;
  if (d.contains("preset")) imp = imperfections_preset(py::str(d["preset"]), 1);
  for (auto item : d) {
    const std::string k = py::str(item.first);
    if (k == "preset") continue;
    double v = 0.0;
    try {
      v = py::isinstance<py::bool_>(item.second) ? (item.second.cast<bool>() ? 1.0 : 0.0) : item.second.cast<double>();
    } catch (const py::cast_error&) {
      throw OptionsError("plant option 'imperfections." + k + "': wrong type (" +
                         std::string(py::str(py::type::of(item.second))) + ")");
    }
    if (!set_imperfection(imp, k, v)) {
      std::string all;
      for (const auto& f : imperfection_fields()) all += " " + f;
      throw OptionsError("plant option 'imperfections." + k + "' is unknown; expected one of: preset" + all);
    }
  }
  return imp;
}

PlantOptions options_from(const py::dict& d) {
  PlantOptions o;
  py::dict top;
  auto fields = top_fields(o);
  for (auto item : d) {
    const std::string k = py::str(item.first);
    if (k == "integrator") {
      o.integrator = integrator_of(item.second.cast<std::string>());
    } else if (k == "sensors") {
      py::dict sd = need_dict(item.second, k), rest;
      for (auto s : sd) {
        const std::string sk = py::str(s.first);
        if (sk == "noise_std") set_fields(need_dict(s.second, sk), "sensors.noise_std.",
                                          noise_fields(o.sensors.noise_std));
        else if (sk == "quantisation")
          set_fields(need_dict(s.second, sk), "sensors.quantisation.",
                     quant_fields(o.sensors.quantisation));
        else rest[s.first] = s.second;
      }
      auto sf = sensor_fields(o.sensors);
      for (auto item2 : rest) {
        bool found = false;
        for (const Field& f : sf) found = found || item2.first.cast<std::string>() == f.name;
        if (!found) unknown("sensors.", py::str(item2.first), sf, "noise_std quantisation");
      }
      set_fields(rest, "sensors.", sf);
    } else if (k == "fall") {
      set_fields(need_dict(item.second, k), "fall.", fall_fields(o.fall));
    } else if (k == "contact") {
      set_fields(need_dict(item.second, k), "contact.", contact_fields(o.contact));
    } else if (k == "imperfections") {
      o.imperfections = imperfections_from(item.second);
    } else if (k == "mujoco") {
      set_fields(need_dict(item.second, k), "mujoco.", mujoco_fields(o.mujoco));
    } else {
      top[item.first] = item.second;
    }
  }
  for (auto item : top) {
    bool found = false;
    for (const Field& f : fields) found = found || item.first.cast<std::string>() == f.name;
    if (!found)
      unknown("", py::str(item.first), fields, "integrator sensors fall contact imperfections mujoco");
  }
  set_fields(top, "", fields);
  validate(o);
  return o;
}

py::dict options_dict(PlantOptions o) {
  py::dict d = as_dict(top_fields(o));
  d["integrator"] = integrator_name(o.integrator);
  py::dict s = as_dict(sensor_fields(o.sensors));
  s["noise_std"] = as_dict(noise_fields(o.sensors.noise_std));
  s["quantisation"] = as_dict(quant_fields(o.sensors.quantisation));
  d["sensors"] = s;
  d["fall"] = as_dict(fall_fields(o.fall));
  d["contact"] = as_dict(contact_fields(o.contact));
  py::dict imp;
  for (const auto& f : imperfection_fields()) imp[py::str(f)] = get_imperfection(o.imperfections, f);
  d["imperfections"] = imp;
  d["mujoco"] = as_dict(mujoco_fields(o.mujoco));
  return d;
}

// --- frames, truth, logs ------------------------------------------------------------------
py::dict foot_dict(const FootTruth& f) {
  py::dict d;
  d["contact"] = f.contact;
  d["points"] = f.points;
  d["heel"] = f.heel;
  d["toe"] = f.toe;
  d["force"] = Vec(f.force);
  d["cop_x"] = f.cop_x;
  d["sole"] = Vec(f.sole);
  d["pitch"] = f.pitch;
  return d;
}

py::dict truth_dict(const PlantTruth& t) {
  py::dict d;
  d["time"] = t.time;
  d["tick"] = t.tick;
  d["phase"] = phase_name(t.phase);
  d["airborne"] = t.airborne;
  d["left"] = foot_dict(t.left);
  d["right"] = foot_dict(t.right);
  d["cop_x"] = t.cop_x;
  d["cop_in_support"] = t.cop_in_support;
  d["com"] = Vec(t.com);
  d["com_vel"] = Vec(t.com_vel);
  d["upper_body_pos"] = Vec(t.upper_body_pos);
  d["upper_body_pitch"] = t.upper_body_pitch;
  d["volts"] = Vec(t.volts);
  d["fallen"] = t.fallen;
  d["fall_reason"] = fall_reason_name(t.fall_reason);
  d["fall_time"] = t.fall_time;
  return d;
}

py::dict log_dict(const SimulationLog& l) {
  py::dict d;
  d["t"] = l.t;
  d["q"] = l.q;
  d["qdot"] = l.qdot;
  d["theta"] = l.theta;
  d["theta_dot"] = l.theta_dot;
  d["tau"] = l.tau;
  d["ft_left"] = l.ft_left;
  d["ft_right"] = l.ft_right;
  d["volts"] = l.volts;
  d["com"] = l.com;
  d["com_vel"] = l.com_vel;
  d["upper_body"] = l.upper_body;
  d["cop_x"] = l.cop_x;
  d["energy"] = l.energy;
  d["contact_left"] = l.contact_left.cast<bool>().eval();
  d["contact_right"] = l.contact_right.cast<bool>().eval();
  std::vector<std::string> ph;
  ph.reserve(static_cast<std::size_t>(l.rows));
  for (Eigen::Index i = 0; i < l.rows; ++i) ph.emplace_back(phase_name(static_cast<Phase>(l.phase[i])));
  d["phase"] = ph;
  d["fallen"] = l.fallen.cast<bool>().eval();
  d["fall_reason"] = fall_reason_name(static_cast<FallReason>(l.fall_reason));
  return d;
}

// Open-loop source from a numpy array (n x 6 or 6) or a callable f(t) -> 6 volts.
std::unique_ptr<VoltagePolicy> open_loop_source(const py::object& volts) {
  if (PyCallable_Check(volts.ptr())) {
    py::function f = py::reinterpret_borrow<py::function>(volts);
    return std::make_unique<VoltageFunction>([f](double t) {
      const Vec v = f(t).cast<Vec>();
      return to6(v, "volts(t)");
    });
  }
  const Eigen::MatrixXd a = py::cast<Eigen::MatrixXd>(py::module_::import("numpy").attr("atleast_2d")(
      py::module_::import("numpy").attr("asarray")(volts, "float64")));
  if (a.cols() != kNumDrives)
    throw OptionsError("simulate_open_loop: volts must be 6 values or an (n, 6) array, got " +
                       std::to_string(a.rows()) + " x " + std::to_string(a.cols()));
  return std::make_unique<VoltageTable>(VoltageTable::Table(a));
}

// A Python policy: f(sensors_dict, t) -> 6 volts (slow: one Python call per tick).
class PyCallablePolicy final : public VoltagePolicy {
 public:
  explicit PyCallablePolicy(py::function f) : f_(std::move(f)) {}
  void compute(const SensorFrame& s, double t, Vec6& volts) override {
    volts = to6(f_(sensors_dict(s), t).cast<Vec>(), "policy(sensors, t)");
  }

 private:
  py::function f_;
};

std::shared_ptr<const ComanModels> models_from(const std::string& config, const std::string& variant) {
  return load_coman_models(config, variant);
}

InitialState initial_state(const std::string& phase, const py::object& q, const py::object& qdot,
                           const py::object& theta, const py::object& theta_dot,
                           const py::object& base_velocity, double time) {
  InitialState s;
  s.phase = phase_of(phase);
  if (!q.is_none()) s.q = to6(q.cast<Vec>(), "q");
  if (!qdot.is_none()) s.qdot = to6(qdot.cast<Vec>(), "qdot");
  if (!theta.is_none() || !theta_dot.is_none()) {
    s.motors_at_equilibrium = false;
    if (theta.is_none()) throw OptionsError("reset: theta_dot given without theta");
    s.theta = to6(theta.cast<Vec>(), "theta");
    if (!theta_dot.is_none()) s.theta_dot = to6(theta_dot.cast<Vec>(), "theta_dot");
  }
  if (!base_velocity.is_none()) s.base_velocity = to3(base_velocity.cast<Vec>(), "base_velocity");
  s.time = time;
  return s;
}

}  // namespace

void bind_sim(pybind11::module_& parent) {
  py::module_ m = parent.def_submodule(
      "sim", "Simulated SEA plants (coman_sim), by the names of the plant registry: 'reduced' (the "
             "paper's switched DS/LSS/RSS models), 'contact' (floating base on compliant heel/toe "
             "contacts), 'mujoco' (the same drives on MuJoCo); see plants()");
  py::register_exception<OptionsError>(m, "OptionsError", PyExc_ValueError);

  m.def("default_options", []() { return options_dict(PlantOptions{}); },
        "the default plant options as a nested dict");
  m.def("validate_options", [](const py::dict& d) { return options_dict(options_from(d)); },
        py::arg("options"), "validate an options dict; returns it completed with defaults");

  py::class_<PlantState>(m, "PlantState", "The full state of a plant (save/restore); copyable.")
      .def_property_readonly("kind", [](const PlantState& s) { return std::string(s.plant); })
      .def_property_readonly("tick", [](const PlantState& s) { return s.tick; })
      .def_property_readonly("fallen", [](const PlantState& s) { return s.fallen; })
      .def("copy", [](const PlantState& s) { return PlantState(s); })
      .def("__copy__", [](const PlantState& s) { return PlantState(s); })
      .def("__deepcopy__", [](const PlantState& s, py::dict) { return PlantState(s); });

  py::class_<Plant>(m, "Plant", "A simulated SEA robot: six motor voltages in, a sensor frame out.")
      .def_property_readonly("kind", &Plant::name, "the plant's registry name")
      .def_property_readonly("time", &Plant::time)
      .def_property_readonly("io_period", &Plant::io_period)
      .def_property_readonly("internal_step", &Plant::internal_step)
      .def_property_readonly("substeps", &Plant::substeps)
      .def_property_readonly("integrator", [](const Plant& p) { return integrator_name(p.integrator()); })
      .def_property_readonly("fallen", &Plant::fallen)
      .def_property_readonly("phase", [](const Plant& p) { return phase_name(p.phase()); })
      .def_property_readonly("options", [](const Plant& p) { return options_dict(p.options()); })
      .def_property_readonly("total_mass", [](const Plant& p) { return p.models().ds.rigid.total_mass; })
      .def("reset", [](Plant& p, const py::object& q, const py::object& qdot, const std::string& phase,
                       const py::object& theta, const py::object& theta_dot,
                       const py::object& base_velocity, double time) {
             p.reset(initial_state(phase, q, qdot, theta, theta_dot, base_velocity, time));
           },
           py::arg("q") = py::none(), py::arg("qdot") = py::none(), py::arg("phase") = "DS",
           py::arg("theta") = py::none(), py::arg("theta_dot") = py::none(),
           py::arg("base_velocity") = py::none(), py::arg("time") = 0.0,
           "reset to link posture q (drive order); motors at the static equilibrium unless "
           "theta is given; contact plant: the foot of `phase` is placed flat at x = 0")
      .def("step", [](Plant& p, const VecRef& v) { p.step(to6(v, "volts")); }, py::arg("volts"),
           "advance one I/O period with the six voltages held")
      .def("step_n", [](Plant& p, const VecRef& v, int n) {
             const Vec6 V = to6(v, "volts");
             for (int i = 0; i < n; ++i) p.step(V);
           }, py::arg("volts"), py::arg("n"), "n steps with the same voltages (in C++)")
      .def("set_phase", [](Plant& p, const std::string& ph) { p.set_phase(phase_of(ph)); },
           py::arg("phase"))
      .def("perturb_velocity", [](Plant& p, const VecRef& dq, const py::object& db) {
             p.perturb_velocity(to6(dq, "dqdot"), db.is_none() ? Vec3::Zero() : to3(db.cast<Vec>(), "dbase"));
           }, py::arg("dqdot"), py::arg("dbase") = py::none())
      .def("add_push", [](Plant& p, double magnitude, const VecRef& direction, double start,
                          double duration, const VecRef& point) {
             Push s;
             s.magnitude = magnitude;
             s.direction = to2(direction, "direction");
             s.start = start;
             s.duration = duration;
             s.point = to2(point, "point");
             p.add_push(s);
           }, py::arg("magnitude"), py::arg("direction") = Vec2(1.0, 0.0), py::arg("start") = 0.0,
           py::arg("duration") = 0.1, py::arg("point") = Vec2(0.0, 0.14),
           "external force on the upper body: N, world (x, z) direction, s, s, point in the upper-body frame")
      .def("clear_pushes", &Plant::clear_pushes)
      .def("sensors", [](const Plant& p) { return sensors_dict(p.sensors()); })
      .def("truth", [](const Plant& p) { return truth_dict(p.truth()); })
      .def("energy", &Plant::energy)
      .def("save", &Plant::save)
      .def("restore", &Plant::restore, py::arg("state"))
      .def("simulate_open_loop", [](Plant& p, const py::object& volts, double duration,
                                    bool stop_on_fall, bool record_energy) {
             auto src = open_loop_source(volts);
             const bool callable = PyCallable_Check(volts.ptr());
             SimulationLog log;
             if (callable) {
               log = simulate(p, *src, duration, {stop_on_fall, record_energy});
             } else {
               py::gil_scoped_release release;   // pure C++ from here on
               log = simulate(p, *src, duration, {stop_on_fall, record_energy});
             }
             return log_dict(log);
           }, py::arg("volts"), py::arg("duration"), py::arg("stop_on_fall") = true,
           py::arg("record_energy") = false,
           "run open loop in C++: volts is 6 values (held), an (n, 6) array (row per tick, "
           "last held) or a callable f(t) -> 6 values; returns a dict of numpy arrays")
      .def("simulate", [](Plant& p, const py::object& policy, double duration, bool stop_on_fall,
                          bool record_energy) {
             SimulateOptions o{stop_on_fall, record_energy};
             if (py::isinstance<VoltagePolicy>(policy)) {
               VoltagePolicy& vp = policy.cast<VoltagePolicy&>();
               SimulationLog log;
               {
                 py::gil_scoped_release release;   // a C++ policy: no Python in the loop
                 log = simulate(p, vp, duration, o);
               }
               return log_dict(log);
             }
             if (!PyCallable_Check(policy.ptr()))
               throw OptionsError("simulate: policy must be a coman policy object or a callable "
                                  "f(sensors, t) -> 6 volts");
             PyCallablePolicy pp(py::reinterpret_borrow<py::function>(policy));
             return log_dict(simulate(p, pp, duration, o));
           }, py::arg("policy"), py::arg("duration"), py::arg("stop_on_fall") = true,
           py::arg("record_energy") = false,
           "closed loop: sensors -> policy -> step every tick; policy is a C++ policy "
           "(e.g. BaselineMotorPd) or a Python callable f(sensors_dict, t)");

  py::class_<ReducedPlant, Plant>(m, "ReducedPlant")
      .def_property_readonly("q_model", [](const ReducedPlant& p) { return Vec(p.q_model()); })
      .def_property_readonly("v_model", [](const ReducedPlant& p) { return Vec(p.v_model()); })
      .def("accelerations", [](ReducedPlant& p, const VecRef& v) {
             VecN qdd;
             Vec6 thdd;
             p.accelerations(to6(v, "volts"), qdd, thdd);
             return py::make_tuple(Vec(qdd), Vec(thdd));
           }, py::arg("volts"), "link (model coordinates) and motor accelerations of the current state");

  py::class_<ContactPlant, Plant>(m, "ContactPlant")
      .def_property_readonly("q", [](const ContactPlant& p) { return Vec(p.q()); },
                             "[x, z, pitch] of the upper body, then the joints in drive order")
      .def_property_readonly("v", [](const ContactPlant& p) { return Vec(p.v()); })
      .def("set_state", [](ContactPlant& p, const VecRef& q, const VecRef& v, const VecRef& th,
                           const VecRef& thd) {
             if (q.size() != 9 || v.size() != 9) throw OptionsError("set_state: q and v need 9 values");
             p.set_state(Vec9(q), Vec9(v), to6(th, "theta"), to6(thd, "theta_dot"));
           }, py::arg("q"), py::arg("v"), py::arg("theta"), py::arg("theta_dot"))
      .def("accelerations", [](ContactPlant& p, const VecRef& v) {
             Vec9 a;
             Vec6 thdd;
             p.accelerations(to6(v, "volts"), a, thdd);
             return py::make_tuple(Vec(a), Vec(thdd));
           }, py::arg("volts"))
      .def("contact_points", [](const ContactPlant& p) {
             py::list out;
             const char* names[4] = {"left_heel", "left_toe", "right_heel", "right_toe"};
             for (int i = 0; i < ContactPlant::kPoints; ++i) {
               const ContactPoint& c = p.contact_points()[i];
               py::dict d;
               d["name"] = names[i];
               d["pos"] = Vec(c.pos);
               d["vel"] = Vec(c.vel);
               d["force"] = Vec(c.force);
               d["depth"] = c.depth;
               d["loaded"] = c.loaded;
               d["sliding"] = c.sliding;
               d["local"] = Vec(p.point_in_foot(i));
               out.append(d);
             }
             return out;
           })
      .def("mass_matrix", [](ContactPlant& p, const VecRef& q) {
             if (q.size() != 9) throw OptionsError("mass_matrix: q needs 9 values");
             FloatingBaseData d;
             fb_kinematics(p.floating_model(), d, Vec9(q), Vec9::Zero());
             return Eigen::MatrixXd(fb_mass_matrix(p.floating_model(), d));
           }, py::arg("q"), "floating-base M(q) (9 x 9)")
      .def("bias", [](ContactPlant& p, const VecRef& q, const VecRef& v) {
             if (q.size() != 9 || v.size() != 9) throw OptionsError("bias: q and v need 9 values");
             FloatingBaseData d;
             fb_kinematics(p.floating_model(), d, Vec9(q), Vec9(v));
             return Vec(fb_bias(p.floating_model(), d));
           }, py::arg("q"), py::arg("v"), "floating-base C(q, v) v + dU/dq")
      .def("bodies", [](const ContactPlant& p) {
             py::list out;
             for (const FloatingBody& b : p.floating_model().bodies) {
               py::dict d;
               d["link"] = b.link;
               d["parent"] = b.parent;
               d["coord"] = b.coord;
               d["joint_in_parent"] = Vec(b.joint_in_parent);
               d["mass"] = b.mass;
               d["com"] = Vec(b.com);
               d["inertia"] = b.inertia;
               out.append(d);
             }
             return out;
           });

#ifdef COMAN_WITH_MUJOCO
  py::class_<MujocoPlant, Plant>(m, "MujocoPlant")
      .def_property_readonly("q", [](const MujocoPlant& p) { return Vec(p.q()); },
                             "[x, z, pitch] of the upper body, then the joints in drive order")
      .def_property_readonly("v", [](const MujocoPlant& p) { return Vec(p.v()); })
      .def_property_readonly("model_path", &MujocoPlant::model_path, "the MJCF it loaded")
      .def_property_readonly("active_contacts", &MujocoPlant::active_contacts);
#endif

  py::class_<VoltagePolicy>(m, "VoltagePolicy", "a C++ voltage policy (controllers plug in here)")
      .def("compute", [](VoltagePolicy& p, const Plant& plant) {
             Vec6 v;
             p.compute(plant.sensors(), plant.time(), v);
             return Vec(v);
           }, py::arg("plant"), "volts for the plant's current sensor frame and time");

  // The paper's controllers as a plant policy (closed loop entirely in C++).
  py::class_<ControllerPolicy, VoltagePolicy>(
      m, "ControllerPolicy",
      "controller A (PDD), B (PPDD) or C (PD) of coman_core driving a plant; build with "
      "coman.sim.controller_policy(model, type, gains, reference, ...)");
  m.def("controller_policy", [](const coman::py_bind::PyModel& model, const std::string& type,
                                const py::dict& gains, const Eigen::MatrixXd& q,
                                py::object qd, py::object qdd, py::object q3, py::object q4,
                                bool tracking, double voltage_limit, double io_period) {
    const ControllerInfo* ci = find_controller(type);   // any registered controller
    if (!ci) throw OptionsError("controller_policy: type must be " + registered_controller_names() + ", got '" + type + "'");
    PhaseGains g;
    for (auto item : gains) {
      const std::string k = item.first.cast<std::string>();
      const Eigen::VectorXd v = item.second.cast<Eigen::VectorXd>();
      if (v.size() != 6 || !v.allFinite()) throw OptionsError("controller_policy: gains." + k + " must be 6 finite values");
      if (k == "K_m1") g.K_m1 = v;
      else if (k == "K_m2") g.K_m2 = v;
      else if (k == "K_j1") g.K_j1 = v;
      else if (k == "K_j2") g.K_j2 = v;
      else throw OptionsError("controller_policy: unknown gain '" + k + "'");
    }
    // A gain the controller needs and the dict left out would be a silent 0.
    g = used_gains(*ci, g);
    const std::string bad = check_phase_gains(*ci, g);
    if (!bad.empty()) throw OptionsError("controller_policy: gains: " + bad);
    if (q.cols() != 6 || q.rows() < 1) throw OptionsError("controller_policy: reference q must be (n, 6)");
    auto rows = [&](py::object o, const char* name) {
      if (o.is_none()) return Eigen::MatrixXd(Eigen::MatrixXd::Zero(q.rows(), 6));
      Eigen::MatrixXd x = o.cast<Eigen::MatrixXd>();
      if (x.rows() != q.rows() || x.cols() != 6)
        throw OptionsError(std::string("controller_policy: ") + name + " must have the shape of q");
      return x;
    };
    const Eigen::MatrixXd a = rows(qd, "qd"), b = rows(qdd, "qdd"), c = rows(q3, "q3"), d = rows(q4, "q4");
    std::vector<JointReference> ref(static_cast<std::size_t>(q.rows()));
    for (Eigen::Index k = 0; k < q.rows(); ++k) {
      ref[k].q = q.row(k).transpose();
      ref[k].qd = a.row(k).transpose();
      ref[k].qdd = b.row(k).transpose();
      ref[k].q3 = c.row(k).transpose();
      ref[k].q4 = d.row(k).transpose();
    }
    auto fm = model.shared();
    // The controller keeps a reference to the model: hold both in the deleter's capture.
    if (!std::isfinite(voltage_limit) || !(voltage_limit > 0.0))
      throw ConfigError("controller: voltage limit must be finite and > 0 for every drive");
    ControllerParams params{g, tracking ? kFfExact : kFfGravityOnly, Saturation{Vec6::Constant(voltage_limit)}};
    auto ctrl = std::shared_ptr<JointController>(ci->make(*fm, params).release(),
                                                 [fm](JointController* p) { delete p; });
    return std::make_unique<ControllerPolicy>(ctrl, std::move(ref), io_period);
  }, py::arg("model"), py::arg("type"), py::arg("gains"), py::arg("q"), py::arg("qd") = py::none(),
     py::arg("qdd") = py::none(), py::arg("q3") = py::none(), py::arg("q4") = py::none(),
     py::arg("tracking") = false, py::arg("voltage_limit") = 24.0, py::arg("io_period") = 1e-3,
     "one of the paper's controllers as a plant policy; q (n, 6): the reference per tick "
     "(one row: a set-point), drive order");

  py::class_<BaselineMotorPd, VoltagePolicy>(
      m, "BaselineMotorPd",
      "TEST/BASELINE policy (not one of the paper's controllers): motor PD about the static "
      "motor position of the set-point plus its static voltage (gravity from the phase model)")
      .def(py::init([](const Plant& plant, const std::string& phase, const py::object& kp,
                       const py::object& kd) {
             auto gain = [](const py::object& o, const char* what) {
               if (py::isinstance<py::float_>(o) || py::isinstance<py::int_>(o))
                 return Vec6(Vec6::Constant(o.cast<double>()));
               return to6(o.cast<Vec>(), what);
             };
             return std::make_unique<BaselineMotorPd>(plant.models_ptr(), phase_of(phase),
                                                      gain(kp, "kp"), gain(kd, "kd"));
           }),
           py::arg("plant"), py::arg("phase") = "DS", py::arg("kp") = 33.0, py::arg("kd") = 0.5)
      .def("add_setpoint", [](BaselineMotorPd& p, const VecRef& q, double t) {
             p.add_setpoint(t, to6(q, "q"));
           }, py::arg("q"), py::arg("t") = -std::numeric_limits<double>::infinity(),
           "the set-point (drive order) from time t on (default: from the start)")
      .def("clear_setpoints", &BaselineMotorPd::clear_setpoints);

  m.def("make_plant", [](const std::string& kind, const std::string& config,
                         const std::string& variant, const py::dict& options) {
          if (!find_plant(kind))   // before the models are loaded: the name is the error
            throw OptionsError("plant '" + kind + "' is unknown; expected one of: " + plant_names());
          return make_plant(kind, models_from(config, variant), options_from(options));
        },
        py::arg("kind"), py::arg("config"), py::arg("damping_variant") = "",
        py::arg("options") = py::dict(),
        "a plant from a config file (config/coman.yaml) and an options dict");

  m.def("plants", []() {
          py::list out;
          for (const PlantInfo& p : kPlants) {
            py::dict d;
            d["name"] = p.name;
            d["description"] = p.description;
            d["free_feet"] = p.free_feet;
            out.append(d);
          }
          return out;
        },
        "the plant registry: name, description, free_feet (contact-like: the daemon's auto "
        "choices treat it like the robot) of each plant");
  m.def("mujoco_version", &mujoco_version, "MuJoCo's version in this build ('' without MuJoCo)");

  m.def("cop_from_ft", [](const VecRef& ft, const VecRef& sensor, double pitch, double ground_z,
                          double min_fz) {
          if (ft.size() != 6) throw OptionsError("cop_from_ft: ft needs 6 values");
          const FootCop c = cop_from_ft(Wrench(ft), to2(sensor, "sensor"), pitch, ground_z, min_fz);
          return py::make_tuple(c.x, c.fz, c.valid);
        },
        py::arg("ft"), py::arg("sensor"), py::arg("pitch") = 0.0, py::arg("ground_z") = 0.0,
        py::arg("min_fz") = 1.0,
        "world CoP x of one foot from its FT wrench (foot frame) and the sensor's world pose: "
        "(x, fz_world, valid)");
}
