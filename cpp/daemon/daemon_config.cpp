#include "daemon_config.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iterator>
#include <sstream>
#include <utility>
#include <yaml-cpp/yaml.h>

#include "coman/core/controller_registry.hpp"
#include "coman/core/errors.hpp"
#include "coman/core/feedforward.hpp"
#include "coman/core/input_file.hpp"
#include "coman/core/sole.hpp"
#include "coman/core/yaml_fields.hpp"

namespace coman::daemon {

namespace {

using yaml_fields::boolean;
using yaml_fields::check_known;
using yaml_fields::child;
using yaml_fields::Ctx;
using yaml_fields::number;
using yaml_fields::resolve_path;
using yaml_fields::text;

void range(const std::string& key, double v, double lo, double hi, const std::string& src) {
  if (!(v >= lo && v <= hi))
    throw ConfigError(src + ": " + key + ": expected a value in [" + std::to_string(lo) + ", " +
                             std::to_string(hi) + "], got " + std::to_string(v));
}

template <class E>
void choice(const std::string& key, const Choice<E>& c, const std::string& src) {
  if (!c.invalid().empty())
    throw ConfigError(src + ": " + key + ": expected one of " + Choice<E>::options() + ", got '" + c.invalid() + "'");
}

}  // namespace

DaemonConfig load_daemon_config(const std::string& path) {
  Ctx c{path};
  const YAML::Node r = yaml_fields::load_yaml_file(path, "daemon configuration");
  if (!r.IsMap()) c.fail("<top level>", "expected a mapping");
  check_known(c, r, "", {"robot_config", "gains", "hal", "sim", "rate_hz", "controller", "feedforward",
                         "initial_mode", "lcm", "limits", "gain_bounds", "watchdog", "realtime", "log",
                         "walk", "cop_feedback", "robot_hal"});
  DaemonConfig d;
  d.source = path;
  d.robot_config = resolve_path(path, text(c, child(c, r, "", "robot_config"), "robot_config"));
  d.gains = resolve_path(path, text(c, child(c, r, "", "gains"), "gains"));
  // The files it names are checked here, so the error names the key as well as the path.
  for (const auto& [key, file] : {std::pair{"robot_config", &d.robot_config}, std::pair{"gains", &d.gains}})
    if (const std::string why = unreadable_file_reason(*file); !why.empty()) c.fail(key, *file + ": " + why);
  d.hal = text(c, child(c, r, "", "hal"), "hal");
  const YAML::Node sim = child(c, r, "", "sim");
  check_known(c, sim, "sim", {"plant", "realtime", "initial_phase", "imperfections"});
  d.plant = text(c, child(c, sim, "sim", "plant"), "sim.plant");
  d.realtime = boolean(c, child(c, sim, "sim", "realtime"), "sim.realtime");
  d.initial_phase = text(c, child(c, sim, "sim", "initial_phase"), "sim.initial_phase");
  if (sim["imperfections"]) {   // optional: a preset or a file relative to this one
    d.imperfections = text(c, sim["imperfections"], "sim.imperfections");
    if (d.imperfections != "none" && d.imperfections != "paper-like")
      d.imperfections = resolve_path(path, d.imperfections);
  }
  d.rate_hz = number(c, child(c, r, "", "rate_hz"), "rate_hz");
  d.controller = text(c, child(c, r, "", "controller"), "controller");
  d.feedforward = text(c, child(c, r, "", "feedforward"), "feedforward");
  d.initial_mode = text(c, child(c, r, "", "initial_mode"), "initial_mode");
  const YAML::Node lcm = child(c, r, "", "lcm");
  check_known(c, lcm, "lcm", {"url", "status_rate_hz", "channels", "auth_key_file"});
  d.lcm_url = text(c, child(c, lcm, "lcm", "url"), "lcm.url");
  if (lcm["auth_key_file"]) {
    const std::string k = text(c, lcm["auth_key_file"], "lcm.auth_key_file", true);
    d.auth_key_file = k.empty() ? "" : resolve_path(path, k);
  }
  d.status_rate_hz = number(c, child(c, lcm, "lcm", "status_rate_hz"), "lcm.status_rate_hz");
  const YAML::Node ch = child(c, lcm, "lcm", "channels");
  check_known(c, ch, "lcm.channels", {"state", "ft", "command", "status", "operator", "reference", "gains",
                                      "gains_ack", "robot_sensors", "robot_ft", "robot_command", "walk"});
  auto chan = [&](const char* k, std::string& out) { out = text(c, child(c, ch, "lcm.channels", k), std::string("lcm.channels.") + k); };
  chan("state", d.channels.state);
  chan("ft", d.channels.ft);
  chan("command", d.channels.command);
  chan("status", d.channels.status);
  chan("operator", d.channels.op);
  chan("reference", d.channels.reference);
  chan("gains", d.channels.gains);
  chan("gains_ack", d.channels.gains_ack);
  chan("robot_sensors", d.channels.robot_sensors);
  chan("robot_ft", d.channels.robot_ft);
  chan("robot_command", d.channels.robot_command);
  chan("walk", d.channels.walk);
  const YAML::Node lim = child(c, r, "", "limits");
  check_known(c, lim, "limits", {"voltage", "slew_v_per_tick", "soft_stop_margin", "soft_stop_gain",
                                 "max_link_velocity", "joint_limit_tolerance", "max_link_acceleration", "max_velocity_mismatch",
                                 "max_ft_force", "max_ft_torque"});
  d.voltage = number(c, child(c, lim, "limits", "voltage"), "limits.voltage");
  d.slew_v_per_tick = number(c, child(c, lim, "limits", "slew_v_per_tick"), "limits.slew_v_per_tick");
  d.soft_stop_margin = number(c, child(c, lim, "limits", "soft_stop_margin"), "limits.soft_stop_margin");
  d.soft_stop_gain = number(c, child(c, lim, "limits", "soft_stop_gain"), "limits.soft_stop_gain");
  d.max_link_velocity = number(c, child(c, lim, "limits", "max_link_velocity"), "limits.max_link_velocity");
  d.joint_limit_tolerance = number(c, child(c, lim, "limits", "joint_limit_tolerance"), "limits.joint_limit_tolerance");
  d.max_link_acceleration = number(c, child(c, lim, "limits", "max_link_acceleration"), "limits.max_link_acceleration");
  d.max_velocity_mismatch = number(c, child(c, lim, "limits", "max_velocity_mismatch"), "limits.max_velocity_mismatch");
  d.max_ft_force = number(c, child(c, lim, "limits", "max_ft_force"), "limits.max_ft_force");
  d.max_ft_torque = number(c, child(c, lim, "limits", "max_ft_torque"), "limits.max_ft_torque");
  const YAML::Node gb = child(c, r, "", "gain_bounds");
  check_known(c, gb, "gain_bounds", {"K_m1", "K_m2", "K_j1", "K_j2"});
  auto bounds = [&](const char* k, DaemonConfig::Bounds& out) {
    const std::string key = std::string("gain_bounds.") + k;
    const YAML::Node n = child(c, gb, "gain_bounds", k);
    if (!n.IsSequence() || n.size() != 2) c.fail(key, "expected [min, max]");
    out.lo = number(c, n[0], key + "[0]");
    out.hi = number(c, n[1], key + "[1]");
  };
  bounds("K_m1", d.bound_K_m1);
  bounds("K_m2", d.bound_K_m2);
  bounds("K_j1", d.bound_K_j1);
  bounds("K_j2", d.bound_K_j2);
  const YAML::Node w = child(c, r, "", "watchdog");
  check_known(c, w, "watchdog", {"command_timeout", "damp_after", "sensor_timeout", "safe_damping"});
  d.command_timeout = number(c, child(c, w, "watchdog", "command_timeout"), "watchdog.command_timeout");
  d.damp_after = number(c, child(c, w, "watchdog", "damp_after"), "watchdog.damp_after");
  d.sensor_timeout = number(c, child(c, w, "watchdog", "sensor_timeout"), "watchdog.sensor_timeout");
  d.safe_damping = number(c, child(c, w, "watchdog", "safe_damping"), "watchdog.safe_damping");
  const YAML::Node rt = child(c, r, "", "realtime");
  check_known(c, rt, "realtime", {"priority", "cpu", "io_cpu", "pacing", "require", "max_cpu_latency_us",
                                      "wakeup_spin_us"});
  d.rt_priority = static_cast<int>(number(c, child(c, rt, "realtime", "priority"), "realtime.priority"));
  d.rt_cpu = static_cast<int>(number(c, child(c, rt, "realtime", "cpu"), "realtime.cpu"));
  d.io_cpu = static_cast<int>(number(c, child(c, rt, "realtime", "io_cpu"), "realtime.io_cpu"));
  d.pacing = text(c, child(c, rt, "realtime", "pacing"), "realtime.pacing");
  d.require_rt = boolean(c, child(c, rt, "realtime", "require"), "realtime.require");
  if (rt["max_cpu_latency_us"])   // optional (default -1)
    d.max_cpu_latency_us = static_cast<int>(number(c, rt["max_cpu_latency_us"], "realtime.max_cpu_latency_us"));
  if (rt["wakeup_spin_us"])   // optional (default 0)
    d.wakeup_spin_us = static_cast<int>(number(c, rt["wakeup_spin_us"], "realtime.wakeup_spin_us"));
  const YAML::Node rh = child(c, r, "", "robot_hal");
  check_known(c, rh, "robot_hal", {"lockstep", "lockstep_timeout", "calibration"});
  d.lockstep = boolean(c, child(c, rh, "robot_hal", "lockstep"), "robot_hal.lockstep");
  d.lockstep_timeout = number(c, child(c, rh, "robot_hal", "lockstep_timeout"), "robot_hal.lockstep_timeout");
  const YAML::Node cal = child(c, rh, "robot_hal", "calibration");
  check_known(c, cal, "robot_hal.calibration", {"link_offset", "motor_offset", "ft_bias_left", "ft_bias_right"});
  auto six = [&](const char* k, auto& out) {
    const std::string key = std::string("robot_hal.calibration.") + k;
    const YAML::Node n = child(c, cal, "robot_hal.calibration", k);
    if (!n.IsSequence() || n.size() != 6) c.fail(key, "expected a list of 6 numbers");
    for (int i = 0; i < 6; ++i) out[i] = number(c, n[i], key + "[" + std::to_string(i) + "]");
  };
  six("link_offset", d.calibration.link_offset);
  six("motor_offset", d.calibration.motor_offset);
  six("ft_bias_left", d.calibration.ft_bias_left);
  six("ft_bias_right", d.calibration.ft_bias_right);
  const YAML::Node wk = child(c, r, "", "walk");
  check_known(c, wk, "walk", {"switch_on", "unload_fraction", "load_fraction", "early_window",
                              "max_switch_delay", "alpha_cop", "bumpless_transfer", "switch_instant",
                              "switch_jump_target", "ds_law", "ds_feedforward", "gain_blend",
                              "bumpless_time_constant"});
  d.switch_on = text(c, child(c, wk, "walk", "switch_on"), "walk.switch_on");
  d.unload_fraction = number(c, child(c, wk, "walk", "unload_fraction"), "walk.unload_fraction");
  d.load_fraction = number(c, child(c, wk, "walk", "load_fraction"), "walk.load_fraction");
  d.early_window = number(c, child(c, wk, "walk", "early_window"), "walk.early_window");
  d.max_switch_delay = number(c, child(c, wk, "walk", "max_switch_delay"), "walk.max_switch_delay");
  d.alpha_cop = number(c, child(c, wk, "walk", "alpha_cop"), "walk.alpha_cop");
  d.bumpless_transfer = boolean(c, child(c, wk, "walk", "bumpless_transfer"), "walk.bumpless_transfer");
  d.switch_instant = text(c, child(c, wk, "walk", "switch_instant"), "walk.switch_instant");
  d.switch_jump_target = number(c, child(c, wk, "walk", "switch_jump_target"), "walk.switch_jump_target");
  if (wk["ds_law"]) d.ds_law = text(c, wk["ds_law"], "walk.ds_law");   // optional (auto)
  if (wk["ds_feedforward"]) d.ds_feedforward = text(c, wk["ds_feedforward"], "walk.ds_feedforward");   // optional (paper)
  if (wk["gain_blend"]) d.gain_blend = number(c, wk["gain_blend"], "walk.gain_blend");   // optional (0: off)
  if (wk["bumpless_time_constant"] && !(wk["bumpless_time_constant"].IsScalar() &&
                                        wk["bumpless_time_constant"].Scalar() == "auto"))   // optional (auto)
  {
    d.bumpless_time_constant = number(c, wk["bumpless_time_constant"], "walk.bumpless_time_constant");
    if (d.bumpless_time_constant == 0.0)   // 0 is how auto is kept: a written 0 is no time constant
      c.fail("walk.bumpless_time_constant", "expected auto or seconds (at least a tick), got 0");
  }
  const YAML::Node cf = child(c, r, "", "cop_feedback");
  check_known(c, cf, "cop_feedback", {"enabled", "ds_legs", "balance_cop_x", "balance_ankle_admittance", "k_dcm", "ankle_admittance",
                                      "ankle_leak_time", "max_lean", "hip_gain", "hip_leak_time",
                                      "max_trunk", "min_margin", "balance_hip_accel_gain",
                                      "balance_hip_return_time", "balance_max_trunk_accel",
                                      "balance_hip_edge_excess", "com_offset_time", "recovery_step",
                                      "step_trigger_margin", "step_time", "step_min_length",
                                      "step_max_length", "step_height", "step_pin_time", "step_max_rate", "step_knee_lift",
                                      "step_stance_layer",
                                      "swing_foot_gain",
                                      "max_swing_foot_offset", "load_split_gain", "load_split_leak_time",
                                      "max_load_split_offset"});
  d.cop_feedback = text(c, child(c, cf, "cop_feedback", "enabled"), "cop_feedback.enabled");
  d.cop_ds_legs = boolean(c, child(c, cf, "cop_feedback", "ds_legs"), "cop_feedback.ds_legs");
  auto cfnum = [&](const char* k) {
    return number(c, child(c, cf, "cop_feedback", k), std::string("cop_feedback.") + k);
  };
  d.cop_balance_x = cfnum("balance_cop_x");
  d.cop_balance_admittance = cfnum("balance_ankle_admittance");
  d.cop_gains.k_dcm = cfnum("k_dcm");
  d.cop_gains.ankle_admittance = cfnum("ankle_admittance");
  d.cop_gains.ankle_leak_time = cfnum("ankle_leak_time");
  d.cop_gains.max_lean = cfnum("max_lean");
  d.cop_gains.hip_gain = cfnum("hip_gain");
  d.cop_gains.hip_leak_time = cfnum("hip_leak_time");
  d.cop_gains.max_trunk = cfnum("max_trunk");
  d.cop_gains.min_margin = cfnum("min_margin");
  d.cop_balance_hip.hip_accel_gain = cfnum("balance_hip_accel_gain");
  d.cop_balance_hip.hip_return_time = cfnum("balance_hip_return_time");
  d.cop_balance_hip.max_trunk_accel = cfnum("balance_max_trunk_accel");
  d.cop_balance_hip.hip_edge_excess = cfnum("balance_hip_edge_excess");
  d.cop_com_offset_time = cfnum("com_offset_time");
  d.recovery_step.enabled = boolean(c, child(c, cf, "cop_feedback", "recovery_step"), "cop_feedback.recovery_step");
  d.recovery_step.trigger_margin = cfnum("step_trigger_margin");
  d.recovery_step.time = cfnum("step_time");
  d.recovery_step.min_length = cfnum("step_min_length");
  d.recovery_step.max_length = cfnum("step_max_length");
  d.recovery_step.height = cfnum("step_height");
  d.recovery_step.pin_time = cfnum("step_pin_time");
  d.recovery_step.max_rate = cfnum("step_max_rate");
  d.recovery_step.knee_lift = cfnum("step_knee_lift");
  d.recovery_step.stance_layer =
      boolean(c, child(c, cf, "cop_feedback", "step_stance_layer"), "cop_feedback.step_stance_layer");
  d.cop_swing_foot_gain = cfnum("swing_foot_gain");
  d.cop_max_swing_foot_offset = cfnum("max_swing_foot_offset");
  d.cop_load_split.gain = cfnum("load_split_gain");
  d.cop_load_split.leak_time = cfnum("load_split_leak_time");
  d.cop_load_split.max_offset = cfnum("max_load_split_offset");
  const YAML::Node lg = child(c, r, "", "log");
  check_known(c, lg, "log", {"path", "max_bytes"});
  d.log_path = resolve_path(path, text(c, child(c, lg, "log", "path"), "log.path", true));
  d.log_max_bytes = number(c, child(c, lg, "log", "max_bytes"), "log.max_bytes");
  validate(d);
  return d;
}

bool ds_per_leg(const DaemonConfig& d) {
  if (d.ds_law == DsLaw::Auto) return cop_feedback_on(d) && d.cop_ds_legs;
  return d.ds_law == DsLaw::PerLeg;
}

unsigned feedforward_terms(const DaemonConfig& d) {
  if (!d.feedforward.invalid().empty())
    throw ConfigError(d.source + ": feedforward (--feedforward): " + d.feedforward.invalid());
  return d.feedforward.terms();
}

void validate(const DaemonConfig& d) {
  const std::string& s = d.source;
  choice("hal", d.hal, s);
  if (!d.plant.info())
    throw ConfigError(s + ": sim.plant (--plant): expected one of " + sim::plant_names() + ", got '" +
                      d.plant.name() + "'");
  choice("sim.initial_phase", d.initial_phase, s);
  if (!d.controller.info())   // any registered controller (controller_registry.hpp)
    throw ConfigError(s + ": controller (--controller): expected one of the registered controllers " +
                             registered_controller_names() + ", got '" + d.controller.name() + "'");
  feedforward_terms(d);   // throws naming the key
  choice("initial_mode (--mode)", d.initial_mode, s);
  range("rate_hz", d.rate_hz, 100.0, 5000.0, s);
  range("lcm.status_rate_hz", d.status_rate_hz, 1.0, 500.0, s);
  if (d.status_rate_hz > d.rate_hz) throw ConfigError(s + ": lcm.status_rate_hz: must not exceed rate_hz");
  range("limits.voltage", d.voltage, 0.1, 48.0, s);
  range("limits.slew_v_per_tick", d.slew_v_per_tick, 1e-3, 48.0, s);
  range("limits.soft_stop_margin", d.soft_stop_margin, 0.0, 0.5, s);
  range("limits.soft_stop_gain", d.soft_stop_gain, 0.0, 1e4, s);
  range("limits.max_link_velocity", d.max_link_velocity, 0.1, 100.0, s);
  range("limits.joint_limit_tolerance", d.joint_limit_tolerance, 0.0, 0.5, s);
  range("limits.max_link_acceleration", d.max_link_acceleration, 0.0, 1e6, s);
  range("limits.max_velocity_mismatch", d.max_velocity_mismatch, 0.0, 1e3, s);
  range("limits.max_ft_force", d.max_ft_force, 1.0, 1e5, s);
  range("limits.max_ft_torque", d.max_ft_torque, 0.1, 1e4, s);
  for (const auto& [key, b] : {std::pair<const char*, DaemonConfig::Bounds>{"gain_bounds.K_m1", d.bound_K_m1},
                               {"gain_bounds.K_m2", d.bound_K_m2}, {"gain_bounds.K_j1", d.bound_K_j1},
                               {"gain_bounds.K_j2", d.bound_K_j2}})
    if (!(std::isfinite(b.lo) && std::isfinite(b.hi) && b.lo < b.hi))
      throw ConfigError(s + ": " + key + ": expected finite [min, max] with min < max");
  range("watchdog.command_timeout", d.command_timeout, 1e-3, 3600.0, s);
  range("watchdog.damp_after", d.damp_after, 0.0, 3600.0, s);
  range("watchdog.sensor_timeout", d.sensor_timeout, 1e-4, 10.0, s);
  range("watchdog.safe_damping", d.safe_damping, 0.0, 100.0, s);
  range("realtime.priority", d.rt_priority, 1, 99, s);
  range("realtime.cpu", d.rt_cpu, -1, 1023, s);
  range("realtime.io_cpu", d.io_cpu, -1, 1023, s);
  range("realtime.max_cpu_latency_us", d.max_cpu_latency_us, -1, 100000, s);
  range("realtime.wakeup_spin_us", d.wakeup_spin_us, 0, 1000, s);
  if (d.wakeup_spin_us > 0 && d.wakeup_spin_us * d.rate_hz >= 0.5e6) {
    char why[160];
    std::snprintf(why, sizeof why, ": realtime.wakeup_spin_us: %d us must be under half the period (%g us at rate_hz %g)",
                  d.wakeup_spin_us, 1e6 / d.rate_hz, d.rate_hz);
    throw ConfigError(s + why);
  }
  if (d.io_cpu >= 0 && d.io_cpu == d.rt_cpu)
    throw ConfigError(s + ": realtime.io_cpu: must differ from realtime.cpu (the I/O thread is kept off the loop's core)");
  choice("realtime.pacing", d.pacing, s);
  range("robot_hal.lockstep_timeout", d.lockstep_timeout, 0.01, 3600.0, s);
  if (d.lockstep && d.hal != HalKind::Robot)
    throw ConfigError(s + ": robot_hal.lockstep (--lockstep): needs hal: robot (--hal robot), got hal '" +
                      d.hal.name() + "'");
  if (const std::string why = d.calibration.check(d.max_ft_force, d.max_ft_torque); !why.empty())
    throw ConfigError(s + ": robot_hal.calibration." + why);
  range("duration (--duration)", d.duration, 0.0, 1e6, s);
  choice("walk.switch_on", d.switch_on, s);
  choice("walk.switch_instant", d.switch_instant, s);
  range("walk.switch_jump_target", d.switch_jump_target, 0.0, 48.0, s);
  choice("walk.ds_law (--ds-law)", d.ds_law, s);
  choice("walk.ds_feedforward (--ds-feedforward)", d.ds_feedforward, s);
  // Seconds; a blend over more than a second would be a different gain schedule.
  range("walk.gain_blend (--gain-blend)", d.gain_blend, 0.0, 1.0, s);
  // Seconds; at least a tick (a shorter one is no decay), at most the shortest phase.
  if (d.bumpless_time_constant != 0.0)   // 0: auto
    range("walk.bumpless_time_constant (auto or seconds)", d.bumpless_time_constant, 1.0 / d.rate_hz, 0.2, s);
  choice("cop_feedback.enabled", d.cop_feedback, s);
  range("cop_feedback.balance_cop_x", d.cop_balance_x, kSoleHeelX, kSoleToeX, s);   // inside the sole
  range("cop_feedback.balance_ankle_admittance", d.cop_balance_admittance, 0.0, 200.0, s);
  const CopFeedbackGains& g = d.cop_gains;
  range("cop_feedback.k_dcm", g.k_dcm, 0.0, 50.0, s);
  range("cop_feedback.ankle_admittance", g.ankle_admittance, 0.0, 200.0, s);
  range("cop_feedback.ankle_leak_time", g.ankle_leak_time, 0.0, 100.0, s);
  range("cop_feedback.max_lean", g.max_lean, 0.0, 0.5, s);
  range("cop_feedback.hip_gain", g.hip_gain, 0.0, 1000.0, s);
  range("cop_feedback.hip_leak_time", g.hip_leak_time, 0.0, 100.0, s);
  range("cop_feedback.max_trunk", g.max_trunk, 0.0, 0.8, s);
  range("cop_feedback.min_margin", g.min_margin, 0.0, 0.07, s);
  const CopFeedbackGains& h = d.cop_balance_hip;
  range("cop_feedback.balance_hip_accel_gain", h.hip_accel_gain, 0.0, 1e5, s);
  range("cop_feedback.balance_hip_return_time", h.hip_return_time, 0.01, 100.0, s);
  range("cop_feedback.balance_max_trunk_accel", h.max_trunk_accel, 0.0, 1000.0, s);
  range("cop_feedback.balance_hip_edge_excess", h.hip_edge_excess, 0.0, 0.1, s);
  range("cop_feedback.com_offset_time", d.cop_com_offset_time, 0.0, 100.0, s);
  const RecoveryStepConfig& st = d.recovery_step;
  range("cop_feedback.step_trigger_margin", st.trigger_margin, -0.05, 0.1, s);
  range("cop_feedback.step_time", st.time, 0.1, 2.0, s);
  range("cop_feedback.step_min_length", st.min_length, 0.0, 0.3, s);
  range("cop_feedback.step_max_length", st.max_length, 0.0, 0.3, s);
  if (st.max_length < st.min_length)
    throw ConfigError(s + ": cop_feedback.step_max_length: must not be below cop_feedback.step_min_length");
  range("cop_feedback.step_height", st.height, 0.0, 0.1, s);
  range("cop_feedback.step_pin_time", st.pin_time, 0.0, 1.0, s);
  range("cop_feedback.step_max_rate", st.max_rate, 0.0, 100.0, s);
  range("cop_feedback.step_knee_lift", st.knee_lift, 0.0, 1.0, s);
  range("cop_feedback.swing_foot_gain", d.cop_swing_foot_gain, 0.0, 1000.0, s);
  range("cop_feedback.max_swing_foot_offset", d.cop_max_swing_foot_offset, 0.0, 0.3, s);
  range("cop_feedback.load_split_gain", d.cop_load_split.gain, 0.0, 0.1, s);
  range("cop_feedback.load_split_leak_time", d.cop_load_split.leak_time, 0.0, 100.0, s);
  range("cop_feedback.max_load_split_offset", d.cop_load_split.max_offset, 0.0, 0.03, s);
  range("walk.unload_fraction", d.unload_fraction, 0.0, 1.0, s);
  range("walk.load_fraction", d.load_fraction, 0.0, 1.0, s);
  if (d.load_fraction <= d.unload_fraction)
    throw ConfigError(s + ": walk.load_fraction: must exceed walk.unload_fraction (hysteresis)");
  range("walk.early_window", d.early_window, 0.0, 1.0, s);
  range("walk.max_switch_delay", d.max_switch_delay, 0.0, 1.0, s);
  if (!(d.alpha_cop > 0.0 && d.alpha_cop < 1.0))
    throw ConfigError(s + ": walk.alpha_cop: expected 0 < alpha_CoP < 1 (eq. 27)");
  // Below 64 KiB a log holds a few ticks only: a mistake rather than a cap.
  if (!(d.log_max_bytes >= 65536.0 && d.log_max_bytes <= 9.0e15 && d.log_max_bytes == std::floor(d.log_max_bytes))) {
    std::ostringstream got;
    got.precision(17);
    got << d.log_max_bytes;
    throw ConfigError(s + ": log.max_bytes (--log-max-bytes): expected a whole number of bytes from 65536 "
                             "(64 KiB) to 9e15, got " + got.str());
  }
  if (d.lcm_url.empty()) throw ConfigError(s + ": lcm.url: expected a non-empty LCM URL");
  // Every channel its own name: a name given twice would carry two message types (or the
  // daemon's own output back into one of its inputs).
  const Channels& ch = d.channels;
  const std::pair<const char*, const std::string*> names[] = {
      {"state", &ch.state},     {"ft", &ch.ft},           {"command", &ch.command},
      {"status", &ch.status},   {"operator", &ch.op},     {"reference", &ch.reference},
      {"gains", &ch.gains},     {"gains_ack", &ch.gains_ack},
      {"robot_sensors", &ch.robot_sensors},               {"robot_ft", &ch.robot_ft},
      {"robot_command", &ch.robot_command},               {"walk", &ch.walk}};
  for (std::size_t i = 0; i < std::size(names); ++i)
    for (std::size_t j = i + 1; j < std::size(names); ++j)
      if (*names[i].second == *names[j].second)
        throw ConfigError(s + ": lcm.channels." + names[i].first + " and lcm.channels." +
                                 names[j].first + ": both '" + *names[i].second +
                                 "', expected a channel name of its own for each");
}

bool paced(const DaemonConfig& c) { return (c.hal == HalKind::Robot && !c.lockstep) || c.realtime; }

// The simulated plant's feet are free bodies (contact, mujoco: the registry says).
bool plant_has_free_feet(const DaemonConfig& c) {
  const sim::PlantInfo* p = c.plant.info();
  return c.hal != HalKind::Robot && p && p->free_feet;
}

bool switch_on_forces(const DaemonConfig& c) {
  if (c.switch_on == SwitchOn::Auto) return c.hal == HalKind::Robot || plant_has_free_feet(c);
  return c.switch_on == SwitchOn::Forces;
}

double bumpless_time_constant(const DaemonConfig& c) {
  if (c.bumpless_time_constant != 0.0) return c.bumpless_time_constant;
  // 15 ms only where the lift-offs wait for the load split's unloading (FT switching with the
  // CoP layer); without the layer they are forced anyway and the long walk with the layer off
  // fell with 15 ms (bench_walk contact_no_cop/A).
  return switch_on_forces(c) && cop_feedback_on(c) ? 0.015 : 0.05;
}

bool cop_feedback_on(const DaemonConfig& c) {
  if (c.cop_feedback == CopFeedback::Auto) return c.hal == HalKind::Robot || plant_has_free_feet(c);
  return c.cop_feedback == CopFeedback::On;
}

namespace {
template <class V>
std::string six_yaml(const V& v) {
  std::ostringstream o;
  o.precision(17);
  o << "[";
  for (int i = 0; i < 6; ++i) o << (i ? ", " : "") << v[i];
  o << "]";
  return o.str();
}
}  // namespace

std::string to_yaml(const DaemonConfig& d) {
  std::ostringstream o;
  o << "# effective configuration (from " << d.source << " and the command line)\n"
    << "robot_config: " << d.robot_config << "\n"
    << "gains: " << d.gains << "\n"
    << "hal: " << d.hal.name() << "\n"
    << "sim:\n  plant: " << d.plant.name() << "\n  realtime: " << (d.realtime ? "true" : "false")
    << "\n  initial_phase: " << d.initial_phase.name() << "\n  imperfections: " << d.imperfections << "\n"
    << "rate_hz: " << d.rate_hz << "\n"
    << "controller: " << d.controller.name() << "\n"
    << "feedforward: " << d.feedforward.name() << "\n"
    << "initial_mode: " << d.initial_mode.name() << "\n"
    << "lcm:\n  url: \"" << d.lcm_url << "\"\n  auth_key_file: \"" << d.auth_key_file << "\"\n  status_rate_hz: "
    << d.status_rate_hz << "\n  channels:\n"
    << "    state: " << d.channels.state << "\n    ft: " << d.channels.ft << "\n    command: "
    << d.channels.command << "\n    status: " << d.channels.status << "\n    operator: " << d.channels.op
    << "\n    reference: " << d.channels.reference << "\n    gains: " << d.channels.gains
    << "\n    gains_ack: " << d.channels.gains_ack << "\n    robot_sensors: " << d.channels.robot_sensors
    << "\n    robot_ft: " << d.channels.robot_ft << "\n    robot_command: " << d.channels.robot_command
    << "\n    walk: " << d.channels.walk << "\n"
    << "limits:\n  voltage: " << d.voltage << "\n  slew_v_per_tick: " << d.slew_v_per_tick
    << "\n  soft_stop_margin: " << d.soft_stop_margin << "\n  soft_stop_gain: " << d.soft_stop_gain
    << "\n  max_link_velocity: " << d.max_link_velocity
    << "\n  joint_limit_tolerance: " << d.joint_limit_tolerance
    << "\n  max_link_acceleration: " << d.max_link_acceleration
    << "\n  max_velocity_mismatch: " << d.max_velocity_mismatch << "\n  max_ft_force: " << d.max_ft_force
    << "\n  max_ft_torque: " << d.max_ft_torque << "\n"
    << "gain_bounds:\n  K_m1: [" << d.bound_K_m1.lo << ", " << d.bound_K_m1.hi << "]\n  K_m2: ["
    << d.bound_K_m2.lo << ", " << d.bound_K_m2.hi << "]\n  K_j1: [" << d.bound_K_j1.lo << ", "
    << d.bound_K_j1.hi << "]\n  K_j2: [" << d.bound_K_j2.lo << ", " << d.bound_K_j2.hi << "]\n"
    << "watchdog:\n  command_timeout: " << d.command_timeout << "\n  damp_after: " << d.damp_after
    << "\n  sensor_timeout: " << d.sensor_timeout << "\n  safe_damping: " << d.safe_damping << "\n"
    << "realtime:\n  priority: " << d.rt_priority << "\n  cpu: " << d.rt_cpu << "\n  io_cpu: " << d.io_cpu
    << "\n  pacing: " << d.pacing.name() << "\n  max_cpu_latency_us: " << d.max_cpu_latency_us
    << "\n  wakeup_spin_us: " << d.wakeup_spin_us
    << "\n  require: " << (d.require_rt ? "true" : "false") << "\n"
    << "robot_hal:\n  lockstep: " << (d.lockstep ? "true" : "false") << "\n  lockstep_timeout: " << d.lockstep_timeout
    << "\n  calibration:\n    link_offset: " << six_yaml(d.calibration.link_offset)
    << "\n    motor_offset: " << six_yaml(d.calibration.motor_offset)
    << "\n    ft_bias_left: " << six_yaml(d.calibration.ft_bias_left)
    << "\n    ft_bias_right: " << six_yaml(d.calibration.ft_bias_right) << "\n"
    << "walk:\n  switch_on: " << d.switch_on.name() << "   # " << (switch_on_forces(d) ? "forces" : "schedule")
    << "\n  unload_fraction: " << d.unload_fraction
    << "\n  load_fraction: " << d.load_fraction << "\n  early_window: " << d.early_window
    << "\n  max_switch_delay: " << d.max_switch_delay << "\n  alpha_cop: " << d.alpha_cop
    << "\n  bumpless_transfer: " << (d.bumpless_transfer ? "true" : "false")
    << "\n  bumpless_time_constant: "
    << (d.bumpless_time_constant == 0.0 ? "auto   # " : "") << bumpless_time_constant(d)
    << "\n  switch_instant: " << d.switch_instant.name() << "\n  switch_jump_target: " << d.switch_jump_target
    << "\n  ds_law: " << d.ds_law.name() << "   # " << (ds_per_leg(d) ? "per_leg" : "paper")
    << "\n  ds_feedforward: " << d.ds_feedforward.name() << "\n  gain_blend: " << d.gain_blend << "\n"
    << "cop_feedback:\n  enabled: " << d.cop_feedback.name() << "   # " << (cop_feedback_on(d) ? "on" : "off")
    << "\n  ds_legs: " << (d.cop_ds_legs ? "true" : "false") << "\n  balance_cop_x: " << d.cop_balance_x
    << "\n  balance_ankle_admittance: " << d.cop_balance_admittance
    << "\n  k_dcm: " << d.cop_gains.k_dcm << "\n  ankle_admittance: " << d.cop_gains.ankle_admittance
    << "\n  ankle_leak_time: " << d.cop_gains.ankle_leak_time << "\n  max_lean: " << d.cop_gains.max_lean
    << "\n  hip_gain: " << d.cop_gains.hip_gain << "\n  hip_leak_time: " << d.cop_gains.hip_leak_time
    << "\n  max_trunk: " << d.cop_gains.max_trunk << "\n  min_margin: " << d.cop_gains.min_margin
    << "\n  balance_hip_accel_gain: " << d.cop_balance_hip.hip_accel_gain
    << "\n  balance_hip_return_time: " << d.cop_balance_hip.hip_return_time
    << "\n  balance_max_trunk_accel: " << d.cop_balance_hip.max_trunk_accel
    << "\n  balance_hip_edge_excess: " << d.cop_balance_hip.hip_edge_excess
    << "\n  com_offset_time: " << d.cop_com_offset_time
    << "\n  recovery_step: " << (d.recovery_step.enabled ? "true" : "false")
    << "\n  step_trigger_margin: " << d.recovery_step.trigger_margin << "\n  step_time: " << d.recovery_step.time
    << "\n  step_min_length: " << d.recovery_step.min_length << "\n  step_max_length: " << d.recovery_step.max_length
    << "\n  step_height: " << d.recovery_step.height << "\n  step_pin_time: " << d.recovery_step.pin_time
    << "\n  step_max_rate: " << d.recovery_step.max_rate << "\n  step_knee_lift: " << d.recovery_step.knee_lift
    << "\n  step_stance_layer: " << (d.recovery_step.stance_layer ? "true" : "false")
    << "\n  swing_foot_gain: " << d.cop_swing_foot_gain
    << "\n  max_swing_foot_offset: " << d.cop_max_swing_foot_offset
    << "\n  load_split_gain: " << d.cop_load_split.gain
    << "\n  load_split_leak_time: " << d.cop_load_split.leak_time
    << "\n  max_load_split_offset: " << d.cop_load_split.max_offset << "\n"
    << "log:\n  path: \"" << d.log_path << "\"\n  max_bytes: " << static_cast<long long>(d.log_max_bytes) << "\n"
    << "# command line only\nduration: " << d.duration << "\ntrajectory: \"" << d.trajectory << "\"\n";
  return o.str();
}

}  // namespace coman::daemon
