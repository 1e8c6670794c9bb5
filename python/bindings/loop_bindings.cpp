// The daemon's ControlLoop from Python (module coman._core.loop, wrapped by coman.loop): the
// same loop object coman_daemon runs (modes, phase FSM, CoP estimate, CoP layer, safety
// chain, bumpless transfer, the registered controllers), its HAL backend the frames a Python
// simulator hands to tick().  Its queues are drained after each tick as the daemon's I/O
// thread drains them, so a run from Python gives the daemon's ticks on the same plant, to
// the bit (tests/python/test_loop.py).
#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>

#include "coman/core/controller_registry.hpp"
#include "coman/core/errors.hpp"
#include "control_loop.hpp"
#include "daemon_config.hpp"
#include "gain_bounds.hpp"
#include "hal_limits.hpp"
#include "py_model.hpp"
#include "sensor_frame_dict.hpp"
#include "trajectory_file.hpp"

namespace py = pybind11;
using namespace coman;
using namespace coman::daemon;
using coman::py_bind::Vec;

namespace {

// The frames come from Python; the commands go back to it.
// A simulator in-process, as the daemon's SimBackend (hal.hpp's SimulatorExtension).
class FrameBackend final : public hal::Backend, public hal::SimulatorExtension {
 public:
  const char* name() const override { return "python"; }
  hal::ReturnType read(std::int64_t, double, SensorFrame& out) override {
    if (!have_) return hal::ReturnType::NoData;
    out = frame;
    return hal::ReturnType::Ok;
  }
  hal::ReturnType write(std::int64_t, double, const Vec6& v) override {
    command = v;
    return hal::ReturnType::Ok;
  }
  bool lockstep() const override { return true; }
  hal::SimulatorExtension* simulator() override { return this; }
  void on_phase(Phase p) override {
    if (!callback || error) return;
    try {
      callback(std::string(phase_name(p)));
    } catch (py::error_already_set& e) {   // re-raised after the tick (never through the loop)
      error = std::make_unique<py::error_already_set>(std::move(e));
    }
  }
  bool phase_switch_remaps_state() const override { return remaps; }
  const char* fallen() const override { return fall.empty() ? nullptr : fall.c_str(); }

  SensorFrame frame;
  bool have_ = false;
  Vec6 command = Vec6::Zero();
  std::function<void(std::string)> callback;
  std::unique_ptr<py::error_already_set> error;
  bool remaps = false;
  std::string fall;
};

Vec6 vec6(const py::handle& o, const char* what) {
  const Eigen::VectorXd v = o.cast<Eigen::VectorXd>();
  if (v.size() != kNumDrives) throw py::value_error(std::string(what) + ": expected 6 values, got " + std::to_string(v.size()));
  return v;
}

Wrench wrench(const py::handle& o, const char* what) {
  const Eigen::VectorXd v = o.cast<Eigen::VectorXd>();
  if (v.size() != 6) throw py::value_error(std::string(what) + ": expected 6 values [fx fy fz tx ty tz]");
  return v;
}

// A frame from a SensorFrame or a dict with its keys (what Plant.sensors() returns).
SensorFrame frame_from(const py::handle& o) {
  if (py::isinstance<SensorFrame>(o)) return o.cast<SensorFrame>();
  if (!py::isinstance<py::dict>(o)) throw py::type_error("frame: expected a SensorFrame or a dict of its fields");
  const py::dict d = o.cast<py::dict>();
  static const char* known[] = {"utime", "seq", "q", "qdot", "theta", "theta_dot", "tau", "ft_left", "ft_right"};
  for (auto item : d) {
    const std::string k = item.first.cast<std::string>();
    if (std::find_if(std::begin(known), std::end(known), [&](const char* n) { return k == n; }) == std::end(known))
      throw py::key_error("frame: unknown field '" + k + "'");
  }
  SensorFrame f;
  auto need = [&](const char* k) -> py::handle {
    if (!d.contains(k)) throw py::key_error(std::string("frame: missing field '") + k + "'");
    return d[k];
  };
  f.utime = need("utime").cast<std::int64_t>();
  f.seq = need("seq").cast<std::int64_t>();
  f.q = vec6(need("q"), "frame.q");
  f.qdot = vec6(need("qdot"), "frame.qdot");
  f.theta = vec6(need("theta"), "frame.theta");
  f.theta_dot = vec6(need("theta_dot"), "frame.theta_dot");
  f.tau = d.contains("tau") ? vec6(d["tau"], "frame.tau") : Vec6(Vec6::Zero());
  f.ft_left = d.contains("ft_left") ? wrench(d["ft_left"], "frame.ft_left") : Wrench(Wrench::Zero());
  f.ft_right = d.contains("ft_right") ? wrench(d["ft_right"], "frame.ft_right") : Wrench(Wrench::Zero());
  return f;
}

Mode mode_of(const std::string& s) {
  for (Mode m : {Mode::Idle, Mode::Hold, Mode::Balance, Mode::Walk, Mode::Safe, Mode::Estop, Mode::Damp})
    if (s == mode_name(m)) return m;
  throw py::value_error("mode: expected idle, hold, balance or walk, got '" + s + "'");
}

class PyLoop {
 public:
  PyLoop(const std::string& config, const py::dict& overrides, const std::string& mode, py::object setpoint,
         py::object on_phase) {
    cfg_ = load_daemon_config(config);
    for (auto item : overrides) apply(item.first.cast<std::string>(), item.second);
    validate(cfg_);
    models_ = load_coman_models(cfg_.robot_config);
    gains_ = load_gains(cfg_.gains);
    if (const std::string why = check_gain_bounds(gains_, cfg_); !why.empty()) throw ConfigError(cfg_.gains + ": " + why);
    if (!cfg_.trajectory.empty()) traj_ = Trajectory::load(cfg_.trajectory);
    const Mode m = mode_of(mode);
    if (m != Mode::Idle && m != Mode::Hold && m != Mode::Balance && m != Mode::Walk)
      throw py::value_error("mode: expected idle, hold, balance or walk, got '" + mode + "'");
    if (m == Mode::Walk && traj_.empty()) throw py::value_error("mode walk needs trajectory=FILE");
    auto b = std::make_unique<FrameBackend>();
    backend_ = b.get();
    backend_->remaps = cfg_.plant == "reduced";   // as the daemon's sim HAL on the reduced plant
    if (!on_phase.is_none()) backend_->callback = on_phase.cast<std::function<void(std::string)>>();
    hal_ = std::make_unique<hal::Hal>(std::move(b), hal_limits(cfg_));
    q_ = std::make_unique<Queues>();
    loop_ = std::make_unique<ControlLoop>(cfg_, models_, gains_, *hal_, *q_);
    if (!setpoint.is_none()) loop_->set_balance_setpoint(vec6(setpoint, "setpoint"));
    if (!traj_.empty()) loop_->set_trajectory(&traj_);
    loop_->set_mode_local(m, 0);   // as coman_daemon does before its first tick
    period_ns_ = static_cast<std::int64_t>(1e9 / cfg_.rate_hz + 0.5);
  }

  // One control period on `frame`: the command the daemon would write.
  Vec tick(const py::handle& frame) {
    backend_->frame = frame_from(frame);
    backend_->have_ = true;
    const std::int64_t now_us = ticks_ * period_ns_ / 1000;   // rt_runner's simulated time
    loop_->tick(now_us);
    loop_->record_timing(1e6 / cfg_.rate_hz, 0.0, 0);
    ++ticks_;
    drain();
    if (backend_->error) {
      auto e = std::move(backend_->error);
      throw std::move(*e);
    }
    return Vec(backend_->command);
  }

  void set_mode(const std::string& name) {
    InboundMsg m = op(kCmdSetMode);
    m.mode = static_cast<std::int8_t>(mode_of(name));
    push(m);
  }
  void set_controller(const std::string& name, bool tracking) {
    const ControllerInfo& c = controller_or_throw(name, "set_controller");
    InboundMsg m = op(kCmdSetController);
    m.controller = c.code;
    m.tracking = tracking;
    push(m);
  }
  void set_setpoint(const py::handle& q) {
    InboundMsg m = op(kCmdSetSetpoint);
    m.setpoint = vec6(q, "setpoint");
    push(m);
  }
  void command(std::int8_t cmd) { push(op(cmd)); }
  // Checked as the daemon's I/O thread checks gains_update_t; the acknowledgement comes back
  // in acks after the next tick.
  void set_gains(const std::string& phase, const std::string& controller, const PhaseGains& g, std::int64_t seq) {
    Phase p;
    if (!parse_phase(phase, p)) throw py::value_error("phase: expected DS, LSS or RSS, got '" + phase + "'");
    const ControllerInfo& c = controller_or_throw(controller, "set_gains");
    if (const std::string why = check_phase_gains(c, g); !why.empty()) throw py::value_error("gains: " + why);
    if (const std::string why = check_gain_bounds(g, cfg_); !why.empty()) throw py::value_error("gains: " + why);
    InboundMsg m;
    m.kind = InboundMsg::kGains;
    m.seq = seq;
    m.gains_phase = static_cast<std::int8_t>(p);
    m.gains_controller = c.code;
    m.gains = g;
    push(m);
  }
  void report_fall(const std::string& why) { backend_->fall = why; }

  py::dict status() const {
    const ControlLoop& l = *loop_;
    py::dict d;
    d["mode"] = mode_name(l.mode());
    d["phase"] = phase_name(l.phase());
    d["controller"] = l.controller().name;
    d["fault_flags"] = l.faults();
    py::list names;
    for (const auto& f : kFaultNames)
      if (l.faults() & f.bit) names.append(f.name);
    d["faults"] = names;
    d["ticks"] = l.ticks();
    d["time"] = static_cast<double>(ticks_ * period_ns_) * 1e-9;
    d["volts"] = Vec(l.last_volts());
    d["saturated"] = static_cast<int>(last_.saturated);
    d["slew_limited"] = static_cast<int>(last_.slew_limited);
    d["q_d"] = Vec(last_.q_d);
    d["cop_valid"] = l.cop().valid;
    d["cop_x"] = last_.cop_x;
    d["com_x"] = last_.com_x;
    d["switching_margin"] = l.switching_margin();
    d["switch_count"] = l.switch_count();
    d["last_switch_jump"] = l.last_switch_jump();
    d["max_switch_jump"] = l.max_switch_jump();
    d["switch_violations"] = l.switch_violations();
    d["ft_switches"] = l.ft_switches();
    d["forced_switches"] = l.forced_switches();
    // The last switch's raw jump split into its parts (switch_jump.hpp), per drive.
    const SwitchJumpTerms& j = l.last_switch_terms();
    py::dict terms;
    terms["feedforward"] = Vec(j.feedforward);
    terms["ds_averaging"] = Vec(j.averaging);
    terms["gains"] = Vec(j.gains);
    terms["ds_legs"] = Vec(j.ds_legs);
    terms["ds_feedforward"] = Vec(j.ds_feedforward);
    terms["total"] = Vec(j.total);
    terms["decomposed"] = j.decomposed;   // false: a side is not the paper's law, only total is set
    d["last_switch_terms"] = terms;
    d["switch_deferred_ticks"] = l.switch_deferred_ticks();
    d["ds_per_leg"] = l.ds_per_leg();
    d["ds_whole_body"] = l.ds_whole_body();
    d["ds_right_share"] = l.ds_right_share();
    d["walk_finished"] = l.walk_finished();
    d["finished"] = l.finished();
    return d;
  }
  py::list acks() {
    py::list out;
    for (const AckRecord& a : acks_) out.append(py::make_tuple(a.request_seq, a.accepted, std::string(a.reason)));
    acks_.clear();
    return out;
  }
  void request_shutdown() { loop_->request_shutdown(); }
  bool finished() const { return loop_->finished(); }
  double trajectory_duration() const { return traj_.empty() ? 0.0 : traj_.duration(); }
  Vec trajectory_start() const {
    if (traj_.empty()) throw py::value_error("no trajectory");
    return Vec(traj_.at(0.0).ref.q);
  }
  std::string effective_config() const { return to_yaml(cfg_); }
  double rate() const { return cfg_.rate_hz; }

 private:
  void apply(const std::string& k, const py::handle& v) {
    auto s = [&] { return v.cast<std::string>(); };
    if (k == "controller") cfg_.controller = s();
    else if (k == "feedforward") cfg_.feedforward = s();
    else if (k == "gains") cfg_.gains = s();
    else if (k == "plant") cfg_.plant = s();
    else if (k == "hal") cfg_.hal = s();
    else if (k == "trajectory") cfg_.trajectory = s();
    else if (k == "switch_on") cfg_.switch_on = s();
    else if (k == "cop_feedback") cfg_.cop_feedback = s();
    else if (k == "switch_instant") cfg_.switch_instant = s();
    else if (k == "switch_jump_target") cfg_.switch_jump_target = v.cast<double>();
    else if (k == "ds_law") cfg_.ds_law = s();
    else if (k == "ds_feedforward") cfg_.ds_feedforward = s();
    else if (k == "gain_blend") cfg_.gain_blend = v.cast<double>();
    else if (k == "bumpless_transfer") cfg_.bumpless_transfer = v.cast<bool>();
    else if (k == "bumpless_time_constant") cfg_.bumpless_time_constant = v.cast<double>();
    else if (k == "rate_hz") cfg_.rate_hz = v.cast<double>();
    else if (k == "initial_phase") cfg_.initial_phase = s();
    else throw py::key_error("ControlLoop: unknown option '" + k + "' (controller, feedforward, gains, plant, hal, "
                             "trajectory, switch_on, cop_feedback, switch_instant, switch_jump_target, "
                             "ds_law, ds_feedforward, gain_blend, bumpless_transfer, bumpless_time_constant, rate_hz, "
                             "initial_phase)");
  }
  InboundMsg op(std::int8_t cmd) const {
    InboundMsg m;
    m.kind = InboundMsg::kOperator;
    m.command = cmd;
    return m;
  }
  void push(const InboundMsg& m) {
    if (!q_->inbox.push(m)) throw py::value_error("the loop's inbox is full (tick first)");
  }
  void drain() {   // as the daemon's I/O thread: records out of the loop's queues
    TickRecord t;
    while (q_->ticks.pop(t)) last_ = t;
    StatusRecord s;
    while (q_->status.pop(s)) {
    }
    AckRecord a;
    while (q_->acks.pop(a)) acks_.push_back(a);
  }

  DaemonConfig cfg_;
  std::shared_ptr<const ComanModels> models_;
  GainSet gains_;
  Trajectory traj_;
  FrameBackend* backend_ = nullptr;
  std::unique_ptr<hal::Hal> hal_;
  std::unique_ptr<Queues> q_;
  std::unique_ptr<ControlLoop> loop_;
  std::int64_t ticks_ = 0, period_ns_ = 1000000;
  TickRecord last_;
  std::vector<AckRecord> acks_;
};

PhaseGains gains_of(const py::dict& d) {
  PhaseGains g;
  for (auto item : d) {
    const std::string k = item.first.cast<std::string>();
    const Vec6 v = vec6(item.second, ("gains." + k).c_str());
    if (k == "K_m1") g.K_m1 = v;
    else if (k == "K_m2") g.K_m2 = v;
    else if (k == "K_j1") g.K_j1 = v;
    else if (k == "K_j2") g.K_j2 = v;
    else throw py::key_error("gains: unknown gain '" + k + "' (K_m1, K_m2, K_j1, K_j2)");
  }
  return g;
}

}  // namespace

void bind_loop(py::module_& root) {
  py::module_ m = root.def_submodule("loop", "the daemon's ControlLoop (coman.loop)");
  py::class_<SensorFrame>(m, "SensorFrame", "one sample of the sensors, drive order LA LK LH RH RK RA")
      .def(py::init<>())
      .def(py::init(&frame_from), py::arg("fields"), "from a dict of the fields (Plant.sensors())")
      .def_static("from_dict", &frame_from, py::arg("fields"), "from a dict of the fields (Plant.sensors())")
      .def("to_dict", &coman::py_bind::sensors_dict, "the fields as a dict (what from_dict and Plant.sensors() take and give)")
      .def_readwrite("utime", &SensorFrame::utime)
      .def_readwrite("seq", &SensorFrame::seq)
      .def_property("q", [](SensorFrame& f) -> Vec6& { return f.q; }, [](SensorFrame& f, const py::handle& v) { f.q = vec6(v, "q"); },
                    py::return_value_policy::reference_internal)
      .def_property("qdot", [](SensorFrame& f) -> Vec6& { return f.qdot; }, [](SensorFrame& f, const py::handle& v) { f.qdot = vec6(v, "qdot"); },
                    py::return_value_policy::reference_internal)
      .def_property("theta", [](SensorFrame& f) -> Vec6& { return f.theta; }, [](SensorFrame& f, const py::handle& v) { f.theta = vec6(v, "theta"); },
                    py::return_value_policy::reference_internal)
      .def_property("theta_dot", [](SensorFrame& f) -> Vec6& { return f.theta_dot; },
                    [](SensorFrame& f, const py::handle& v) { f.theta_dot = vec6(v, "theta_dot"); },
                    py::return_value_policy::reference_internal)
      .def_property("tau", [](SensorFrame& f) -> Vec6& { return f.tau; }, [](SensorFrame& f, const py::handle& v) { f.tau = vec6(v, "tau"); },
                    py::return_value_policy::reference_internal)
      .def_property("ft_left", [](SensorFrame& f) -> Wrench& { return f.ft_left; },
                    [](SensorFrame& f, const py::handle& v) { f.ft_left = wrench(v, "ft_left"); },
                    py::return_value_policy::reference_internal)
      .def_property("ft_right", [](SensorFrame& f) -> Wrench& { return f.ft_right; },
                    [](SensorFrame& f, const py::handle& v) { f.ft_right = wrench(v, "ft_right"); },
                    py::return_value_policy::reference_internal);

  py::class_<PyLoop>(m, "ControlLoop")
      .def(py::init<const std::string&, const py::dict&, const std::string&, py::object, py::object>(),
           py::arg("config"), py::arg("overrides"), py::arg("mode") = "hold", py::arg("setpoint") = py::none(),
           py::arg("on_phase") = py::none())
      .def("tick", &PyLoop::tick, py::arg("frame"), "one control period: the 6 volts to apply")
      .def("status", &PyLoop::status)
      .def("acks", &PyLoop::acks, "gains acknowledgements since the last call: (seq, accepted, reason)")
      .def("set_mode", &PyLoop::set_mode, py::arg("mode"))
      .def("set_controller", &PyLoop::set_controller, py::arg("controller"), py::arg("tracking") = true)
      .def("set_setpoint", &PyLoop::set_setpoint, py::arg("q"))
      .def("estop", [](PyLoop& l) { l.command(kCmdEstop); })
      .def("reset", [](PyLoop& l) { l.command(kCmdReset); })
      .def("heartbeat", [](PyLoop& l) { l.command(kCmdHeartbeat); })
      .def("set_gains", [](PyLoop& l, const std::string& phase, const std::string& c, const py::dict& g, std::int64_t seq) {
        l.set_gains(phase, c, gains_of(g), seq);
      }, py::arg("phase"), py::arg("controller"), py::arg("gains"), py::arg("seq") = 0)
      .def("report_fall", &PyLoop::report_fall, py::arg("why"), "the simulator's own fall (FAULT_FALL)")
      .def("request_shutdown", &PyLoop::request_shutdown)
      .def_property_readonly("finished", &PyLoop::finished)
      .def_property_readonly("rate_hz", &PyLoop::rate)
      .def_property_readonly("trajectory_duration", &PyLoop::trajectory_duration)
      .def("trajectory_start", &PyLoop::trajectory_start, "the trajectory's first posture (drive order)")
      .def("effective_config", &PyLoop::effective_config, "the configuration as coman_daemon --print-config");
}
