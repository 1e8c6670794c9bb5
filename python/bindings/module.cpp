// Python bindings of coman_core (module coman._core).  Numpy arrays in and out; C++
// errors become Python exceptions carrying the C++ message.
#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include "coman/core/coman_models.hpp"
#include "coman/core/errors.hpp"
#include "coman/core/gravity_bound.hpp"
#include "coman/core/planar_dynamics.hpp"
#include "coman/core/sole.hpp"
#include "py_model.hpp"

namespace py = pybind11;
using namespace coman;

namespace {

using namespace coman::py_bind;

py::dict sea_dict(const SeaParams& s) {
  py::dict d;
  d["P"] = Vec(s.P);
  d["J"] = Vec(s.J);
  d["D"] = Vec(s.D);
  d["N"] = Vec(s.N);
  d["KVT"] = Vec(s.KVT);
  d["voltage_limit"] = s.voltage_limit;
  d["variant"] = s.variant;
  return d;
}

}  // namespace

void bind_control(pybind11::module_& m);
void bind_logs(pybind11::module_& m);
void bind_sim(pybind11::module_& m);
void bind_loop(pybind11::module_& m);

PYBIND11_MODULE(_core, m) {
  m.doc() = "COMAN sagittal models and algorithms (C++ core)";
  py::register_exception<ConfigError>(m, "ConfigError", PyExc_ValueError);
  py::register_exception<ModelError>(m, "ModelError", PyExc_ValueError);
  m.attr("NUM_DRIVES") = kNumDrives;
  m.attr("SOLE_HEEL_X") = kSoleHeelX;   // m, the sole polygon about the ankle (sole.hpp)
  m.attr("SOLE_TOE_X") = kSoleToeX;

  py::class_<PyModel>(m, "Model", "One phase model (DS, LSS or RSS) with its own workspace.")
      .def_property_readonly("name", [](const PyModel& p) { return p.rigid().name; })
      .def_property_readonly("dof", &PyModel::n)
      .def_property_readonly("joint_names", [](const PyModel& p) { return p.rigid().joint_names; })
      .def_property_readonly("joint_labels", [](const PyModel& p) { return p.rigid().joint_labels; })
      .def_property_readonly("lower", [](const PyModel& p) { return Vec(p.rigid().lower); })
      .def_property_readonly("upper", [](const PyModel& p) { return Vec(p.rigid().upper); })
      .def_property_readonly("total_mass", [](const PyModel& p) { return p.rigid().total_mass; })
      .def_property_readonly("gravity_constant", [](const PyModel& p) { return p.rigid().gravity; })
      .def_property_readonly("base_link", [](const PyModel& p) { return p.rigid().base_link; })
      .def_property_readonly("frame_names", [](const PyModel& p) {
        std::vector<std::string> n;
        for (const auto& f : p.rigid().frames) n.push_back(f.name);
        return n;
      })
      .def_property_readonly("S", [](const PyModel& p) { return Mat(p.flex().S); },
                             "drive assignment (drives x dof); S^T is eq. (5)")
      .def_property_readonly("St_pinv", [](const PyModel& p) { return Mat(p.flex().St_pinv); },
                             "(S^T)^+ of eq. (12)")
      .def_property_readonly("P", [](const PyModel& p) { return Vec(p.flex().P); })
      .def_property_readonly("J", [](const PyModel& p) { return Vec(p.flex().J); })
      .def_property_readonly("D", [](const PyModel& p) { return Vec(p.flex().D); })
      .def_property_readonly("N", [](const PyModel& p) { return Vec(p.flex().N); },
                             "link friction in link coordinates")
      .def_property_readonly("KVT", [](const PyModel& p) { return Vec(p.flex().KVT); })
      .def_property_readonly("voltage_limit", [](const PyModel& p) { return p.flex().voltage_limit; })
      .def("mass_matrix", &PyModel::mass_matrix, py::arg("q"))
      .def("gravity", &PyModel::gravity, py::arg("q"), "tau_g(q) = -dU/dq (paper sign)")
      .def("gravity_jacobian", &PyModel::gravity_jacobian, py::arg("q"))
      .def("coriolis_matrix", &PyModel::coriolis_matrix, py::arg("q"), py::arg("v"))
      .def("coriolis", &PyModel::coriolis, py::arg("q"), py::arg("v"), "C(q, v) v")
      .def("potential_energy", &PyModel::potential, py::arg("q"))
      .def("kinetic_energy", &PyModel::kinetic, py::arg("q"), py::arg("v"))
      .def("com", &PyModel::com, py::arg("q"))
      .def("com_velocity", &PyModel::com_vel, py::arg("q"), py::arg("v"))
      .def("frame_position", &PyModel::frame_pos, py::arg("frame"), py::arg("q"))
      .def("frame_pitch", &PyModel::frame_pitch_, py::arg("frame"), py::arg("q"))
      .def("swing_ankle", [](PyModel& p, const VecRef& q) {
        return p.swing_point(p.flex().swing_ankle_frame, q); }, py::arg("q"))
      .def("swing_sole", [](PyModel& p, const VecRef& q) {
        return p.swing_point(p.flex().swing_sole_frame, q); }, py::arg("q"))
      .def("forward_dynamics", &PyModel::forward_dynamics, py::arg("q"), py::arg("v"),
           py::arg("theta"), py::arg("theta_dot"), py::arg("V"),
           "accelerations (qdd, thetadd) of eqs. (1)-(4)")
      .def("energy", &PyModel::energy, py::arg("q"), py::arg("v"), py::arg("theta"),
           py::arg("theta_dot"))
      .def("flexible_inertia", &PyModel::inertia_F, py::arg("q"), "blkdiag(M_J, J)")
      .def("stiffness_matrix", &PyModel::stiffness, py::arg("K_m1"),
           "T_S (eq. 9) / T_D (eq. 13) for motor position gains K_m1 (V/rad)")
      .def("with_sea", &PyModel::with_sea, py::arg("changes"),
           "copy with actuator parameters replaced, e.g. {'D': zeros, 'N': zeros}")
      .def("gravity_bound", &PyModel::gravity_bound, py::arg("random_starts") = 256,
           py::arg("refine") = 16, py::arg("seed") = 20180301,
           "alpha of eq. (6): sup ||dtau_g/dq|| over the joint-limit box");

  py::class_<ComanModels, std::shared_ptr<ComanModels>>(m, "Models")
      .def_static("load", [](const std::string& path, const std::string& variant) {
        return std::const_pointer_cast<ComanModels>(load_coman_models(path, variant));
      }, py::arg("config"), py::arg("damping_variant") = "")
      .def_property_readonly("config_file", [](const ComanModels& c) { return c.config.source; })
      .def_property_readonly("urdf", [](const ComanModels& c) { return c.config.robot.urdf_path; })
      .def_property_readonly("drive_names", [](const ComanModels& c) {
        return std::vector<std::string>(c.config.robot.joints.begin(), c.config.robot.joints.end());
      })
      .def_property_readonly("sea", [](const ComanModels& c) { return sea_dict(c.config.sea); })
      .def("model", [](std::shared_ptr<ComanModels> self, const std::string& name) {
        Phase p;
        if (name == "DS") p = Phase::DS;
        else if (name == "LSS") p = Phase::LSS;
        else if (name == "RSS") p = Phase::RSS;
        else throw py::value_error("model: expected 'DS', 'LSS' or 'RSS', got '" + name + "'");
        return PyModel(std::shared_ptr<const FlexibleJointModel>(self, &self->model(p)));
      }, py::arg("name"));

  m.def("load_config", [](const std::string& path, const std::string& variant) {
    const ComanConfig c = load_coman_config(path, variant);
    py::dict d;
    d["source"] = c.source;
    d["urdf"] = c.robot.urdf_path;
    d["gravity"] = c.robot.gravity;
    d["joints"] = std::vector<std::string>(c.robot.joints.begin(), c.robot.joints.end());
    d["sea"] = sea_dict(c.sea);
    return d;
  }, py::arg("path"), py::arg("damping_variant") = "", "parse and validate config/coman.yaml");
  m.def("load_urdf_summary", [](const std::string& path) {
    const RobotDescription r = load_urdf(path);
    py::dict d;
    d["name"] = r.name;
    d["root"] = r.root;
    d["total_mass"] = r.total_mass();
    return d;
  }, py::arg("path"), "parse and validate a URDF; returns a short summary");
  bind_control(m);
  bind_logs(m);
  bind_sim(m);
  bind_loop(m);
}
