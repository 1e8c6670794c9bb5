// The simulated SEA robot: one abstract plant interface; the plants themselves are listed
// by name in the registry (plant_registry.hpp), e.g.
//
//   ReducedPlant  (reduced_plant.hpp): the paper's own simulation (sec. 5.2), the DS, LSS
//                 and RSS flexible-joint models of coman_core (eqs. 1-4) switched by phase.
//   ContactPlant  (contact_plant.hpp): a planar floating-base robot on flat ground with
//                 compliant heel/toe contacts and Coulomb friction (docs/sim.md).
//   MujocoPlant   (mujoco_plant.hpp): the same drives on MuJoCo's rigid bodies and contacts.
//
// Every plant takes six motor voltages (drive order LA LK LH RH RK RA) per I/O period
// (default 1 ms), advances by a whole number of fixed internal steps and reports a
// coman::SensorFrame and a PlantTruth.  step() allocates nothing; the same inputs give
// bit-identical outputs; save()/restore() copy the full state.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>

#include "coman/core/coman_models.hpp"
#include "coman/core/flexible_joint.hpp"
#include "coman/core/sensor_frame.hpp"
#include "coman/core/sole.hpp"
#include "coman/core/types.hpp"
#include "coman/sim/imperfections.hpp"

namespace coman::sim {

using Vec3 = Eigen::Vector3d;
constexpr int kMaxPushes = 8;
constexpr int kMaxStateDof = 9;    // contact plant: x, z, pitch of the upper body + 6 joints
using VecState = Eigen::Matrix<double, kMaxStateDof, 1>;

// Invalid plant options, initial states, pushes or calls; the message names the field.
class OptionsError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// Fixed-step integrators (docs/sim.md).  Default: the plant's own -- reduced: velocity
// Verlet (second order, symplectic, one dynamics evaluation per step); contact:
// semi-implicit Euler with the contact damping implicit.  RK4: classical, explicit, four
// evaluations per step (the accuracy reference).  Verlet is implemented by the reduced
// plant only; the contact plant rejects it.
enum class Integrator { Default = 0, SemiImplicitEuler = 1, RK4 = 2, Verlet = 3 };
const char* integrator_name(Integrator i);

// --- Sensor model (docs/sim.md): all off by default. --------------------------------------
// Standard deviations of zero-mean Gaussian noise, per channel.  Typical magnitudes, not
// COMAN datasheet values.
struct SensorNoise {
  double q = 2e-4;           // rad, link encoders
  double qdot = 5e-3;        // rad/s
  double theta = 2e-5;       // rad, motor encoders (link side)
  double theta_dot = 5e-3;   // rad/s
  double tau = 0.05;         // Nm, joint torque
  double force = 0.5;        // N, FT forces
  double torque = 0.02;      // Nm, FT torques
};
// Quantisation steps (0 = none for that channel).
struct SensorQuantisation {
  double q = 3.835e-4;       // rad: 14-bit absolute link encoder, 2 pi / 2^14
  double qdot = 0.0;
  double theta = 1.534e-5;   // rad: 4096-count motor encoder through the 100:1 gear
  double theta_dot = 0.0;
  double tau = 0.0;
  double force = 0.01;       // N
  double torque = 0.001;     // Nm
};
struct SensorOptions {
  bool noise = false;
  std::uint64_t seed = 1;    // noise stream: a counter-based generator of (seed, seq, channel)
  SensorNoise noise_std;
  bool quantise = false;
  SensorQuantisation quantisation;
  // The frame reported at tick k holds the values measured at tick k - 1 (utime and seq
  // are those of tick k: a latency the consumer cannot see).
  bool delay_one_tick = false;
};

// A fall: the upper body's pitch or height (its frame origin, the hip axis, above the
// ground) outside these bounds.  The plant then stops advancing.
struct FallBounds {
  double pitch_min = -0.8, pitch_max = 0.8;    // rad
  double height_min = 0.30, height_max = 0.80; // m (upright stance: 0.489 m)
};

// Ground contact of the contact plant (docs/sim.md for the model and the values).
struct ContactOptions {
  double heel_x = kSoleHeelX;     // m, sole contact points from the ankle axis, foot frame
  double toe_x = kSoleToeX;       // (coman/core/sole.hpp)
  double stiffness = 2.0e5;       // N/m per point, normal
  double damping = 44.0;          // s/m, Hunt-Crossley: F_n = k d (1 + damping * d_dot)
  double friction = 0.9;          // Coulomb coefficient
  double tangential_stiffness = 2.0e5;  // N/m per point (stick spring)
  double tangential_damping = 1.9e3;    // N s/m per point
  bool ground = true;             // false: no ground at all (free flight, for checks)
  bool lock_joints = false;       // joints (and motors) held rigid at their reset values
};

// The MuJoCo plant (mujoco_plant.hpp, docs/sim.md).
struct MujocoOptions {
  // MJCF file; empty: the model generated from the config's URDF, <urdf stem>_mujoco.xml
  // beside it (models/coman_sagittal_mujoco.xml, python -m coman.mujoco_model).
  std::string model;
  // A user's MJCF: "drive=joint" pairs, comma separated, naming the model's hinge for each
  // drive (l_ankle_pitch l_knee_pitch l_hip_pitch r_hip_pitch r_knee_pitch r_ankle_pitch);
  // empty: the drives' own URDF names.
  std::string joint_map;
};

struct PlantOptions {
  double io_period = 1e-3;        // s, one step()
  // s, must divide io_period; 0 = the largest step up to the plant's default (reduced
  // 1 ms, contact 0.2 ms) that divides io_period.
  double internal_step = 0.0;
  Integrator integrator = Integrator::Default;
  bool saturate_voltage = true;   // clamp to the config's voltage limit (24 V)
  SensorOptions sensors;
  FallBounds fall;
  ContactOptions contact;         // contact plant only
  MujocoOptions mujoco;           // MuJoCo plant only
  // The robot differing from the controller's model (imperfections.hpp, docs/sim.md):
  // all off by default; paper_like(seed) for the robustness campaigns.
  Imperfections imperfections;
};

// Throws OptionsError naming the field.
void validate(const PlantOptions& o);

// The fastest rates of the models an explicit step must resolve: the largest eigenvalue of
// M^-1 N (link friction over link inertia; D / J on the motor side), 1/s, and the highest
// undamped frequency sqrt(lambda_max(M^-1 P)) (sqrt(P / J) on the motor side), rad/s, at
// the upright posture.  A plant's fixed step h is stable (velocity Verlet, semi-implicit
// Euler on x'' = -c x' - w^2 x) when c h <= kMaxDampingStep and w h <= kMaxOmegaStep
// (docs/sim.md "Step size and stability"); with internal_step 0 the plant takes enough
// substeps, an explicit internal_step outside is refused.
struct StiffRates {
  double damping = 0.0;   // 1/s
  double omega = 0.0;     // rad/s
};
StiffRates stiff_rates(const ComanModels& models);
inline constexpr double kMaxDampingStep = 0.75, kMaxOmegaStep = 0.8;
bool stable_step(const StiffRates& r, double h);

// --- Inputs besides the voltages ---------------------------------------------------------
// An external force on the upper body, fixed in world direction, active for
// start <= t < start + duration.
struct Push {
  double magnitude = 0.0;                 // N
  Vec2 direction = Vec2(1.0, 0.0);        // world (x, z); normalised by add_push
  double start = 0.0;                     // s
  double duration = 0.0;                  // s
  Vec2 point = Vec2(0.0, 0.14);           // application point, upper-body frame (m)
};

struct InitialState {
  // Reduced plant: the model to start in.  Contact plant: which foot is placed flat at the
  // world origin (DS, LSS: left; RSS: right) and which statics set the motors.
  Phase phase = Phase::DS;
  Vec6 q = Vec6::Zero();          // link positions, drive order (DS: left/right averaged)
  Vec6 qdot = Vec6::Zero();       // link velocities (contact: the placed foot stays at rest)
  // true: theta = q minus the spring deflection that holds the posture statically
  // (equal split between the two drives of a DS joint); false: theta, theta_dot below.
  bool motors_at_equilibrium = true;
  Vec6 theta = Vec6::Zero();
  Vec6 theta_dot = Vec6::Zero();
  Vec3 base_velocity = Vec3::Zero();   // contact plant: added upper-body (x, z, pitch) rate
  double time = 0.0;
};

enum class FallReason { None = 0, PitchBelow, PitchAbove, HeightBelow, HeightAbove, NonFinite };
const char* fall_reason_name(FallReason r);

// Reduced plant: a support foot is bolted down (contact, 2 points, heel and toe always true).
struct FootTruth {
  bool contact = false;
  int points = 0;                   // contact points loaded (contact plant: heel, toe)
  bool heel = false, toe = false;
  Vec2 force = Vec2::Zero();        // ground reaction on the foot, world (x, z), N
  double cop_x = std::numeric_limits<double>::quiet_NaN();   // this foot's CoP, world
  Vec2 sole = Vec2::Zero();         // world position of the sole point under the ankle
  double pitch = 0.0;               // foot pitch, world
};

struct PlantTruth {
  double time = 0.0;
  std::int64_t tick = 0;
  Phase phase = Phase::DS;          // reduced: the model; contact: from the contacts
  bool airborne = false;            // contact plant: no foot on the ground
  FootTruth left, right;
  double cop_x = std::numeric_limits<double>::quiet_NaN();   // world, on the ground plane
  bool cop_in_support = false;      // inside [heel, toe] of the loaded feet
  Vec2 com = Vec2::Zero(), com_vel = Vec2::Zero();
  Vec2 upper_body_pos = Vec2::Zero();   // upper-body frame origin (hip axis), world
  double upper_body_pitch = 0.0;
  Vec6 volts = Vec6::Zero();        // applied in the last step (after saturation)
  bool fallen = false;
  FallReason fall_reason = FallReason::None;
  double fall_time = std::numeric_limits<double>::quiet_NaN();
};

// What only one plant has in its state (friction anchors, an integrator's carried
// accelerations, a physics engine's own state): raw doubles the plant writes in save() and
// reads back in restore() in its own order (OwnStateWriter / OwnStateReader), so that
// PlantState stays one plain copyable struct whatever the plant and save() allocates nothing.
struct PlantOwnState {
  static constexpr int kCapacity = 320;
  std::array<double, kCapacity> v{};
  int size = 0;
};

class OwnStateWriter {
 public:
  explicit OwnStateWriter(PlantOwnState& s) : s_(s) { s_.size = 0; }
  void put(double x) {
    if (s_.size >= PlantOwnState::kCapacity) overflow();
    s_.v[static_cast<std::size_t>(s_.size++)] = x;
  }
  void put(bool b) { put(b ? 1.0 : 0.0); }
  template <class Derived>
  void put(const Eigen::MatrixBase<Derived>& m) {
    for (Eigen::Index i = 0; i < m.size(); ++i) put(static_cast<double>(m.derived().data()[i]));
  }
  void put(const double* x, int n) { for (int i = 0; i < n; ++i) put(x[i]); }

 private:
  [[noreturn]] static void overflow();
  PlantOwnState& s_;
};

class OwnStateReader {
 public:
  explicit OwnStateReader(const PlantOwnState& s) : s_(s) {}
  double get() {
    if (i_ >= s_.size) underflow();
    return s_.v[static_cast<std::size_t>(i_++)];
  }
  void get(bool& b) { b = get() != 0.0; }
  void get(double& x) { x = get(); }
  template <class Derived>
  void get(Eigen::MatrixBase<Derived>& m) {
    for (Eigen::Index i = 0; i < m.size(); ++i) m.derived().data()[i] = get();
  }
  void get(double* x, int n) { for (int i = 0; i < n; ++i) x[i] = get(); }
  // Every value read back (a state of another layout is refused).
  bool done() const { return i_ == s_.size; }

 private:
  [[noreturn]] static void underflow();
  const PlantOwnState& s_;
  int i_ = 0;
};

// The full state, copyable; save() then restore() reproduces a trajectory bit for bit.
struct PlantState {
  const char* plant = "";           // the registry name of the plant that saved it
  double t0 = 0.0;                  // time at reset
  std::int64_t tick = 0;            // I/O periods since reset
  Phase phase = Phase::DS;
  // reduced: model coordinates; contact, mujoco: x z pitch of the upper body + drive order
  VecState q = VecState::Zero();
  VecState v = VecState::Zero();
  Vec6 theta = Vec6::Zero(), theta_dot = Vec6::Zero();
  std::array<Push, kMaxPushes> pushes{};
  int num_pushes = 0;
  Vec6 volts = Vec6::Zero();
  SensorFrame measured;             // this tick's measurement (after noise/quantisation)
  SensorFrame reported;             // what sensors() returns (delay applied)
  // Imperfections' sensor delay: the measurement of tick k at delay_line[k % size].
  std::array<SensorFrame, kMaxSensorDelayTicks + 1> delay_line{};
  bool fallen = false;
  FallReason fall_reason = FallReason::None;
  double fall_time = std::numeric_limits<double>::quiet_NaN();
  PlantOwnState own;                // the plant's own part (filled by save())
};

// --- The interface ----------------------------------------------------------------------
class Plant {
 public:
  virtual ~Plant() = default;
  Plant(const Plant&) = delete;
  Plant& operator=(const Plant&) = delete;

  // The plant's registry name ("reduced", "contact", "mujoco"; plant_registry.hpp).
  const char* name() const { return name_; }
  // true: set_phase() remaps the state between phase models (the reduced plant), so the
  // caller must switch phases on the trajectory's schedule; false: the contacts decide.
  virtual bool phase_switch_remaps_state() const { return false; }

  // Sets the state (time, links, motors); clears pushes and the fall flag.
  virtual void reset(const InitialState& s) = 0;
  // Advances one I/O period with the voltages held (saturated unless disabled); a no-op
  // once the plant has fallen.  Non-finite volts throw OptionsError (an error path: the
  // only one that allocates).
  void step(const Vec6& volts);
  // Reduced plant: switches the model (state map in docs/sim.md).  Contact plant: no-op
  // (its support phase comes out of the contacts), so a runner may call it uniformly.
  virtual void set_phase(Phase p) = 0;
  // Adds to the current link velocities (drive order) and, contact plant only, to the
  // upper-body (x, z, pitch) velocity.  The reduced plant rejects a base perturbation.
  virtual void perturb_velocity(const Vec6& dqdot, const Vec3& dbase = Vec3::Zero()) = 0;

  void add_push(const Push& p);
  void clear_pushes();
  int num_pushes() const { return st_.num_pushes; }

  // Total stored energy of the current state, J (see each plant for what it includes).
  virtual double energy() = 0;

  const SensorFrame& sensors() const { return st_.reported; }
  const PlantTruth& truth() const { return truth_; }
  PlantState save() const;
  void restore(const PlantState& s);

  const PlantOptions& options() const { return opt_; }
  const ComanModels& models() const { return *models_; }
  const std::shared_ptr<const ComanModels>& models_ptr() const { return models_; }
  double time() const { return st_.t0 + static_cast<double>(st_.tick) * opt_.io_period; }
  double io_period() const { return opt_.io_period; }
  double internal_step() const { return h_; }
  int substeps() const { return substeps_; }
  Integrator integrator() const { return integrator_; }
  bool fallen() const { return st_.fallen; }
  Phase phase() const { return truth_.phase; }   // reduced: the model; contact: the contacts'

 protected:
  // name: the plant's registry name (a string literal).
  Plant(std::shared_ptr<const ComanModels> models, const PlantOptions& o, const char* name,
        double default_step, Integrator default_integrator);

  // Advance st_ by one I/O period with voltages V (already saturated).
  virtual void advance(const Vec6& V) = 0;
  // The plant's own part of the state (PlantOwnState): written by save(), read back by
  // restore() before on_restore(); reset() clears it.
  virtual void save_own(OwnStateWriter&) const {}
  virtual void restore_own(OwnStateReader&) {}
  // Called by restore() after st_ is replaced, before synthesise().
  virtual void on_restore() {}
  // Recompute the derived quantities of the current state: truth_ and the ideal
  // measurement (no noise); called after reset, step, restore, set_phase, perturbation.
  virtual void synthesise(SensorFrame& ideal, PlantTruth& truth) = 0;

  // Calls f(force_world, point_in_upper_body_frame) for every push active at time t.
  template <class F>
  void for_each_push(double t, F&& f) const {
    for (int i = 0; i < st_.num_pushes; ++i) {
      const Push& p = st_.pushes[i];
      if (t >= p.start && t < p.start + p.duration) f(Vec2(p.magnitude * p.direction), p.point);
    }
  }
  // Called by the derived reset(): zero time, pushes, fall flag.
  void begin_reset(const InitialState& s);
  // The motors of a reset from drive-order links s.q (contact, MuJoCo): at the statics that
  // hold them (motors_at_equilibrium), else s.theta / s.theta_dot.
  void set_drive_order_motors(const InitialState& s);
  // Fills st_.measured / st_.reported from the ideal frame and truth_ (sensor model,
  // delay, fall check).  new_tick: a new sample (false: the same tick re-synthesised
  // after set_phase / perturbation).
  void finish_tick(bool new_tick);

  std::shared_ptr<const ComanModels> models_;
  PlantOptions opt_;
  PlantState st_;
  PlantTruth truth_;
  double h_ = 1e-3;
  int substeps_ = 1;
  Integrator integrator_ = Integrator::SemiImplicitEuler;
  DriveImperfections drives_;      // realised from opt_.imperfections (friction, backlash, K_VT drop)
  SensorImperfections sensor_imp_; // (delay, FT noise/bias/drift, encoder quantisation)

 private:
  void check_fall();
  const char* name_;
};

// The contact plants' (contact, MuJoCo) truth from their feet: airborne, the support phase
// from which feet touch (none: `previous`), and the CoP num / den (sum of x F_n over sum of
// F_n) with whether it lies within [lo, hi], the extent of the loaded sole points.
void contact_phase_and_cop(PlantTruth& tr, double num, double den, double lo, double hi, Phase previous);

// Static motor positions that hold link posture q_model of model fm against gravity:
// theta = S q - P^-1 (S^T)^+ tau_g(q)  (the DS load split equally between the two drives).
Vec6 static_motor_positions(const FlexibleJointModel& fm, PlanarData& data, const VecN& q_model);
// The same for a drive-order posture q (each leg its own angles), gravity from model fm at
// S^+ q: theta = q - P^-1 (S^T)^+ tau_g(S^+ q).
Vec6 static_motor_positions_of_drives(const FlexibleJointModel& fm, const Vec6& q);

}  // namespace coman::sim
