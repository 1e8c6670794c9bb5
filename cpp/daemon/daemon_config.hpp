// coman_daemon configuration (config/daemon.yaml), parsed once at start and validated key
// by key; command-line overrides are applied on top and validated the same way.
#pragma once

#include "recovery_step.hpp"
#include <cstdint>
#include <string>

#include "coman/core/cop_feedback.hpp"
#include "coman/core/load_split.hpp"
#include "coman/hal/calibration.hpp"
#include "config_choice.hpp"
#include "registry_key.hpp"

namespace coman::daemon {

struct Channels {
  std::string state = "COMAN_STATE", ft = "COMAN_FT", command = "COMAN_VOLTAGE",
              status = "COMAN_STATUS", op = "COMAN_COMMAND", reference = "COMAN_REFERENCE",
              gains = "COMAN_GAINS", gains_ack = "COMAN_GAINS_ACK",
              robot_sensors = "COMAN_ROBOT_SENSORS", robot_ft = "COMAN_ROBOT_FT",
              robot_command = "COMAN_ROBOT_VOLTAGE", walk = "COMAN_WALK";
};

struct DaemonConfig {
  std::string source;              // the YAML file
  std::string robot_config;        // resolved paths
  std::string gains;
  Choice<HalKind> hal = HalKind::Sim;   // sim | robot | idle
  PlantKey plant = "reduced";      // a plant of the registry (sim/plant_names.hpp: an open set)
  bool realtime = false;
  Choice<Phase> initial_phase = Phase::DS;
  // The simulated robot's imperfections: none, paper-like or a YAML file with an
  // `imperfections:` block (docs/sim.md; --imperfections, seed: --imperfections-seed).
  std::string imperfections = "none";
  double rate_hz = 1000.0;
  ControllerKey controller = "A";   // a registered controller (controller_registry.hpp: an open set)
  // The controllers' feed-forward: exact (eqs. C1-C2), gravity (Fig. 7's G_ff at q_d), none,
  // or terms joined by '+' (coman/core/feedforward.hpp).
  FeedforwardChoice feedforward = "exact";
  Choice<Mode> initial_mode = Mode::Hold;   // idle | hold | balance | walk
  std::string lcm_url = "udpm://239.255.76.67:7667?ttl=0";
  std::string auth_key_file;       // lcm.auth_key_file: HMAC-SHA256 key for commands ("" = none)
  double status_rate_hz = 50.0;
  Channels channels;
  double voltage = 24.0, slew_v_per_tick = 1.0, soft_stop_margin = 0.05, soft_stop_gain = 200.0,
         max_link_velocity = 10.0;
  // Faults that stop the robot (safety_policy.hpp): a joint this far past its URDF limit, a
  // velocity jump implying more than this acceleration, foot wrenches beyond the sensor range.
  double joint_limit_tolerance = 0.05;   // rad
  double max_link_acceleration = 8000.0; // rad/s^2 (0: no check)
  double max_velocity_mismatch = 2.5;    // rad/s, velocity readings vs position change (0: off)
  double max_ft_force = 2000.0;          // N, per component
  double max_ft_torque = 200.0;          // Nm, per component
  // Gains accepted from the gains file and over LCM, per gain, [min, max] (V/rad, V s/rad).
  struct Bounds {
    double lo = 0.0, hi = 0.0;
  };
  Bounds bound_K_m1{0.0, 400.0}, bound_K_m2{0.0, 20.0}, bound_K_j1{-400.0, 400.0}, bound_K_j2{-20.0, 20.0};
  double command_timeout = 1.0, damp_after = 2.0, sensor_timeout = 0.005, safe_damping = 0.0;
  int rt_priority = 80, rt_cpu = 1;
  int io_cpu = 0;                  // CPU affinity of the I/O thread (-1: none); kept off rt_cpu
  // Paced runs: the CPU wake-up latency asked of the kernel's PM QoS (/dev/cpu_dma_latency,
  // held while the daemon runs), us; 0 keeps the cores out of deep idle states, as
  // cyclictest does by default; -1 (default): no request (docs/performance.md: on a shared
  // VM the request trades a lower median wake-up for many more deadline misses).
  int max_cpu_latency_us = -1;
  // Paced runs on the loop's own clock: the last wakeup_spin_us before each deadline are spent
  // spinning on CLOCK_MONOTONIC instead of sleeping, so the core is busy, not idle, when the
  // deadline comes (0: clock_nanosleep to the deadline itself).  Costs up to that share of a
  // core; 90 us brings the wake-up p99 to cyclictest's on a VM (docs/performance.md).
  int wakeup_spin_us = 90;
  Choice<RobotPacing> pacing = RobotPacing::Frames;   // robot HAL: frames (tick on each sensor frame) | clock
  // The robot HAL (robot_hal:, docs/robot_contract.md).  lockstep: wait for each sensor frame
  // and answer it once, on simulated time (an outside simulator is the robot; --lockstep);
  // lockstep_timeout: s of wall clock without a frame after which the robot is gone.
  bool lockstep = false;
  double lockstep_timeout = 10.0;
  hal::Calibration calibration;    // robot_hal.calibration: encoder offsets, FT bias
  bool require_rt = false;
  std::string log_path;
  // Size cap of the event log, bytes (a whole number): a run whose plant diverges must not
  // fill the disk.  2 GiB holds over half an hour of a paced 1 kHz run.
  double log_max_bytes = 2147483648.0;
  // Walking: phase switching (FSM of Fig. 6) and the switching condition (eqs. 24-27).
  // auto: forces where there are contacts to sense (free-footed plants: contact, mujoco; the robot), schedule on the
  // reduced plant (its feet are bolted down).
  Choice<SwitchOn> switch_on = SwitchOn::Auto;   // auto | schedule | forces
  double unload_fraction = 0.03;        // DS -> SS when the lifting foot carries less
  double load_fraction = 0.06;          // SS -> DS when the swing foot carries more (hysteresis)
  double early_window = 0.05;           // s before t_d a force-driven switch may happen
  double max_switch_delay = 0.05;       // s after t_d: t_s bound; later switches are forced
  double alpha_cop = 0.5;               // alpha_CoP of eq. (27)
  // Where in the window a switch happens: first (the first tick allowed) or least_jump (the
  // first allowed tick whose raw controller jump is at most switch_jump_target volts, the top
  // of the paper's 0.8-1.2 V stiction band; the window's end forces it as before).
  Choice<SwitchInstant> switch_instant = SwitchInstant::First;
  double switch_jump_target = 1.2;
  // The double-support law (config_choice.hpp): its treatment of the legs and its
  // feed-forward's load split (optional keys: auto and paper when absent).
  Choice<DsLaw> ds_law = DsLaw::Auto;
  Choice<DsFeedforward> ds_feedforward = DsFeedforward::Paper;
  // The DS law's gains blended with the neighbouring single supports' over this many seconds
  // after entering and before leaving double support (gain_blend.hpp), so the gain part of
  // the switch jump is zero; 0 (the default, optional key): off, each phase its own gains.
  double gain_blend = 0.0;
  // Bumpless transfer: the controller-output jump at a switch carried as a decaying offset
  // so the motors see no step; off: the raw jump reaches the motors, as on the paper's
  // robot, which kept it inside the stiction band by its gains (section 5.2).
  bool bumpless_transfer = true;
  // The offset's time constant, s (optional key; `auto`, kept here as 0, the default:
  // bumpless_time_constant() below).  With FT switching 15 ms: with 50 ms the offset held the
  // DS law's output on the new support leg long enough to delay the next touchdown, and the
  // lift-off after a late touchdown found its foot still loaded (3 / 1 / 3 of A / B / C's 10
  // lift-offs forced at the window's end; 15 ms: 10 / 10 / 10 on the FT sensors,
  // docs/daemon.md); on the schedule 50 ms, as before (the instants do not depend on it).
  double bumpless_time_constant = 0.0;
  // CoP / ZMP feedback above the joint controllers (cop_feedback.hpp, docs/daemon.md).
  // auto: on with free feet (contact and mujoco plants, robot), off on the reduced plant (the paper's
  // simulation, feet bolted down); off: the paper's pure joint tracking (--no-cop-feedback).
  Choice<CopFeedback> cop_feedback = CopFeedback::Auto;   // auto | on | off
  bool cop_ds_legs = true;             // DS with the feet apart: each leg through its own drives
  double cop_balance_x = 0.0;          // m, desired CoP in balance, about the ankles (paper: 0)
  CopFeedbackGains cop_gains;
  double cop_balance_admittance = 40.0;   // rad/s per m: the ankle admittance standing
  // Standing: the hip strategy through angular momentum (cop_feedback.hpp part 4); only
  // its hip_* / max_trunk_accel fields are used.
  CopFeedbackGains cop_balance_hip;
  // Balance: one recovery step when the capture point leaves the polygon (recovery_step.hpp;
  // with the CoP layer on only: it gives the capture point).
  RecoveryStepConfig recovery_step;
  double cop_com_offset_time = 0.2;    // s, walking: the CoM-offset calibration before lift-off (0: off)
  // Walking: the swing sole's pitch against the plan's, integral action through the swing
  // ankle's reference, 1/s (0: off), and the offset's bound, rad.
  double cop_swing_foot_gain = 5.0;
  double cop_max_swing_foot_offset = 0.1;
  // Walking, double support: the foot-force difference control (load_split.hpp; gain 0: off).
  LoadSplitGains cop_load_split;
  // Command line only.
  std::int64_t run_id = 0;         // --run-id: this run's id (0: a random one at start)
  double duration = 0.0;           // s of loop time to run, 0 = until SIGINT/SIGTERM
  std::string trajectory;          // trajectory file for walk mode
};

// The feed-forward terms of d.feedforward (coman/core/feedforward.hpp); validate() refuses
// a name this would not read.
unsigned feedforward_terms(const DaemonConfig& d);

// Throws ConfigError (coman/core/errors.hpp) "FILE: KEY: what was expected".
DaemonConfig load_daemon_config(const std::string& path);
// Re-checks every value (after overrides); throws with the key (or --flag) named.
void validate(const DaemonConfig& c);
// Whether the loop runs on the wall clock: the robot HAL (but not in lockstep, which runs on
// the robot's frames and simulated time) or sim.realtime.
bool paced(const DaemonConfig& c);
// The effective choices of the `auto` values (hal and sim.plant decide).
bool switch_on_forces(const DaemonConfig& c);
bool cop_feedback_on(const DaemonConfig& c);
// walk.bumpless_time_constant's effective value, s (auto: 0.015 with FT switching and the
// CoP layer, else 0.05).
double bumpless_time_constant(const DaemonConfig& c);
// walk.ds_law's effective choice: the per-leg DS law (per_leg, or auto with the CoP layer
// and cop_feedback.ds_legs) or the paper's lumped one.
bool ds_per_leg(const DaemonConfig& c);
// YAML of the effective configuration (--print-config).
std::string to_yaml(const DaemonConfig& c);

}  // namespace coman::daemon
