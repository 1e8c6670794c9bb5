// A simulated robot that differs from the controller's model (docs/sim.md "Imperfections").
//
// Every imperfection is a named, seeded option of the plant (PlantOptions::imperfections),
// all off by default; `paper_like(seed)` is the preset the robustness campaigns use.  Three
// groups, each applied by small pure functions the plants call:
//
//   model errors   link masses, CoMs and inertias, and each drive's spring stiffness P,
//                  drawn once per seed: the plant integrates perturbed ComanModels
//                  (perturbed_models), the controller keeps its own;
//   drive          motor-side Coulomb + Stribeck friction with a stiction deadband drawn per
//                  drive in [stiction_min_V, stiction_max_V] (paper sec. 5.2: 0.8-1.2 V),
//                  gear backlash (a dead zone in the spring), the torque constant dropping
//                  near saturation: effective_volts, backlash_theta, motor_friction;
//   sensors        encoder quantisation (link and motor), a delay of whole I/O periods,
//                  FT noise, bias and linear drift: apply_sensor_imperfections and the
//                  plant's delay line.
//
// The same options and seed give the same realisation on any machine (a counter-based
// generator, no global state).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "coman/core/coman_models.hpp"
#include "coman/core/sensor_frame.hpp"
#include "coman/core/types.hpp"

namespace coman::sim {

constexpr int kMaxSensorDelayTicks = 8;

struct Imperfections {
  std::uint64_t seed = 1;   // every draw below comes from (seed, what, index)
  // --- model errors (plant vs controller model), per link unless said otherwise ---------
  double mass_bias = 0.0;      // every link mass and inertia x (1 + mass_bias)  (--plant-model-error)
  double com_bias = 0.0;       // m, every link CoM moved along the link's x axis (--plant-model-error)
  double mass_std = 0.0;       // relative standard deviation of each link's mass (inertia scales with it)
  double com_std = 0.0;        // m, standard deviation of each link CoM's x and z offsets
  double inertia_std = 0.0;    // relative standard deviation of each link's inertia (on top of the mass)
  double stiffness_std = 0.0;  // relative standard deviation of each drive's spring stiffness P
  // --- drive --------------------------------------------------------------------------
  // Static (stiction) friction of each drive, as the voltage K_VT V_s it takes to break it
  // away, drawn uniformly in [min, max]; 0, 0 = no motor-side friction.
  double stiction_min_V = 0.0, stiction_max_V = 0.0;
  double coulomb_ratio = 0.8;       // sliding (Coulomb) friction / static friction
  double stribeck_velocity = 0.02;  // rad/s (link side): the Stribeck curve's decay velocity
  double backlash = 0.0;            // rad, total dead-zone width of the gear (link side)
  double torque_drop = 0.0;         // fraction of K_VT lost at the voltage limit
  double torque_drop_knee = 0.8;    // the drop begins at this fraction of the voltage limit
  // --- sensors --------------------------------------------------------------------------
  bool encoder_quantisation = false;   // link and motor encoders at PlantOptions.sensors.quantisation's q / theta steps
  double delay_min = 0.0, delay_max = 0.0;   // s, sensor delay drawn per seed, whole I/O periods
  double ft_noise_force = 0.0, ft_noise_torque = 0.0;   // N, Nm: white noise on f_x, f_z, t_y
  double ft_bias_force = 0.0, ft_bias_torque = 0.0;     // N, Nm: standard deviation of a constant bias
  double ft_drift_force = 0.0, ft_drift_torque = 0.0;   // N/s, Nm/s: std. dev. of a constant drift rate
};

// The preset of the robustness campaigns (docs/sim.md gives each value's source or reason).
Imperfections paper_like(std::uint64_t seed);
// "none" or "paper-like" (seed kept); OptionsError naming the valid presets otherwise.
Imperfections imperfections_preset(const std::string& name, std::uint64_t seed);
// The numeric fields by name (seed and encoder_quantisation included, as 0/1), for the
// daemon's YAML block and the Python options; set_imperfection returns false for an
// unknown name.
std::vector<std::string> imperfection_fields();
bool set_imperfection(Imperfections& imp, const std::string& name, double value);
double get_imperfection(const Imperfections& imp, const std::string& name);
// OptionsError naming "PlantOptions.imperfections.<field>".
void validate(const Imperfections& imp);
bool has_model_errors(const Imperfections& imp);

// The plant's models: link masses, CoMs, inertias and spring stiffnesses drawn from imp
// (the same pointer when there are no model errors).
std::shared_ptr<const ComanModels> perturbed_models(std::shared_ptr<const ComanModels> models,
                                                    const Imperfections& imp);

// --- drive: realised once per plant ----------------------------------------------------
struct DriveImperfections {
  bool friction = false;
  Vec6 static_friction = Vec6::Zero();   // Nm (link side), K_VT V_s per drive
  Vec6 coulomb = Vec6::Zero();           // Nm
  double stribeck_velocity = 0.02;       // rad/s
  double backlash_half = 0.0;            // rad, half the dead zone
  double drop = 0.0, knee_V = 0.0, limit_V = 24.0;
};
DriveImperfections realise_drives(const Imperfections& imp, const SeaParams& sea);

// The voltage the motor turns into torque: K_VT stays nominal up to knee_V and falls
// linearly to (1 - drop) K_VT at the limit (magnetic saturation, amplifier headroom).
Vec6 effective_volts(const DriveImperfections& d, const Vec6& V);
// The motor position the spring sees through the backlash: q + deadzone(theta - q).
Vec6 backlash_theta(const DriveImperfections& d, const Vec6& theta, const Vec6& q_drive);
// Motor accelerations with stiction and Coulomb + Stribeck friction, given the
// friction-free accelerations a_free, the motor velocities and inertias and the step h:
// a drive whose friction can stop it within this step (|J (-thd / h - a_free)| <= static
// friction) sticks (acceleration -thd / h: from rest it does not move); otherwise it slides
// against tau_c + (tau_s - tau_c) exp(-(v / v_s)^2), which never reverses its motion.
Vec6 motor_friction(const DriveImperfections& d, const Vec6& a_free, const Vec6& thd,
                    const Vec6& J, double h);

// --- sensors: realised once per plant -----------------------------------------------------
struct SensorImperfections {
  int delay_ticks = 0;
  bool quantise = false;
  double q_step = 0.0, theta_step = 0.0;
  std::uint64_t noise_seed = 0;
  double noise_force = 0.0, noise_torque = 0.0;
  Wrench bias_left = Wrench::Zero(), bias_right = Wrench::Zero();
  Wrench drift_left = Wrench::Zero(), drift_right = Wrench::Zero();   // per second
  bool ft = false;
};
SensorImperfections realise_sensors(const Imperfections& imp, double io_period, double q_step,
                                    double theta_step);
// FT noise, bias and drift at time t (s since reset), then encoder quantisation.
void apply_sensor_imperfections(const SensorImperfections& s, double t, SensorFrame& f);

// A standard normal sample of (seed, stream, index): counter-based, stateless.
double imperfection_gauss(std::uint64_t seed, std::uint64_t stream, std::uint64_t index);
double imperfection_uniform(std::uint64_t seed, std::uint64_t stream, std::uint64_t index);

}  // namespace coman::sim
