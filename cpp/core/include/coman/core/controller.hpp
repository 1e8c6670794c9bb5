// The paper's joint controllers (Table 5) behind one interface, computing the six motor
// voltages from a sensor frame and a reference without heap allocation.
//
//   A  PDD  + gravity compensation, eqs. (7)-(8) (SS) and (11)-(12) (DS)
//   B  PPDD + gravity compensation, eq. (17), G_ff = K_j1 + K_m1
//   C  PD   + desired gravity compensation (Tomei 1991): motor PD, no link feedback
//
// All three are the one law (per drive; S maps link quantities to drives)
//   V = K_m1 (theta_d - theta) + K_j1 (S q_d - S q) + K_m2 (thd_d - thd) + K_j2 (S qd_d - S qd) + V_mff
// with K_j1 = 0 for A and K_j1 = K_j2 = 0 for C.  Without tracking feed-forward
// (theta_d of eq. 10/14, thd_d = qd_d = 0, V_mff = -K_VT^-1 (S^T)^+ tau_g(q_d)) it is
// exactly eq. (7)/(11)/(17): K_m1 (theta_d - theta) + V_mff = K_m1 (S q_d - theta) + u_gc.
// With tracking it is eq. (C2) with V_mff of eq. (C1) (feedforward.hpp).
//
// Every output passes one saturation stage; a non-finite sensor frame or reference gives
// zero volts (the motors' back-EMF damping stays, no net drive) and an error flag.
#pragma once

#include <cstdint>

#include "coman/core/feedforward.hpp"
#include "coman/core/sensor_frame.hpp"

namespace coman {

// The paper's law in its three variants (the gains it drops); registered as controllers
// "A", "B", "C" with these codes (controller_registry.hpp), where any other controller
// is registered beside them.
enum class ControllerType { A = 0, B = 1, C = 2 };
const char* controller_name(ControllerType t);   // "A", "B", "C"
const char* controller_description(ControllerType t);

// Per-drive gains (drive order).  K_m1 V/rad, K_m2 V s/rad, K_j1 V/rad, K_j2 V s/rad.
struct PhaseGains {
  Vec6 K_m1 = Vec6::Zero();
  Vec6 K_m2 = Vec6::Zero();
  Vec6 K_j1 = Vec6::Zero();
  Vec6 K_j2 = Vec6::Zero();
};

// Symmetric per-drive voltage limit; reports which drives it clipped.
struct Saturation {
  Vec6 limit = Vec6::Constant(24.0);   // V
  // Clips v in place; bit i of the result set when drive i was clipped.  Non-finite
  // entries become 0 and count as clipped.
  std::uint8_t apply(Vec6& v) const;
};

enum ControlFault : std::uint8_t {
  kFaultNone = 0,
  kFaultSensorNonFinite = 1u << 0,
  kFaultReferenceNonFinite = 1u << 1,
  kFaultOutputNonFinite = 1u << 2,
};

struct ControlOutput {
  Vec6 volts = Vec6::Zero();      // after saturation
  Vec6 unsaturated = Vec6::Zero();
  std::uint8_t saturated = 0;     // bit per drive
  std::uint8_t fault = kFaultNone;
  MotorReference motor;           // theta_d, rates, V_mff used
};

// The gains a controller type actually uses (K_j1 = 0 for A; K_j1 = K_j2 = 0 for C).
PhaseGains effective_gains(ControllerType type, const PhaseGains& g);

// The parameters a controller is built with (validated before, off the real-time thread:
// the registry's check, controller_registry.hpp).
struct ControllerParams {
  PhaseGains gains;
  unsigned feedforward = kFfGravityOnly;   // feedforward.hpp terms
  Saturation saturation;
};

// The interface the daemon and the simulator use (the shape of ros2_control's controller
// interface).  Construction, the registry's gains check and set_gains' caller run off the
// real-time thread; activate and update run on it and never allocate.
class JointController {
 public:
  virtual ~JointController() = default;
  // Bumpless start: called when this controller takes over (a phase switch or a controller
  // switch) with the command the one before it was giving.  A controller with state starts
  // from it; the stateless paper laws ignore it and the loop's transfer offset carries the
  // difference (docs/daemon.md).
  virtual void activate(const Vec6& last_command) { (void)last_command; }
  // The motor voltages for a sensor frame and a reference.
  virtual void update(const SensorFrame& s, const JointReference& r, ControlOutput& out) = 0;
  // Runtime changes (the daemon's gains update and tracking switch): gains already checked.
  virtual void set_gains(const PhaseGains& g) = 0;
  virtual const PhaseGains& gains() const = 0;
  virtual void set_feedforward(unsigned terms) = 0;
  virtual unsigned feedforward() const = 0;
  void set_tracking(bool on) { set_feedforward(on ? kFfExact : kFfGravityOnly); }
  bool tracking() const { return feedforward() == kFfExact; }
  // The name update had before the interface (kept for its many callers).
  void compute(const SensorFrame& s, const JointReference& r, ControlOutput& out) { update(s, r, out); }
};

class GravityCompensationController final : public JointController {
 public:
  // Gains not used by `type` are forced to zero (K_j1 for A; K_j1, K_j2 for C).
  GravityCompensationController(const FlexibleJointModel& model, ControllerType type,
                                const PhaseGains& gains, bool tracking_feedforward,
                                const Saturation& saturation);
  void update(const SensorFrame& s, const JointReference& r, ControlOutput& out) override;

  // Runtime changes (the daemon's gains update and controller switch): no allocation.
  void set_gains(const PhaseGains& g) override { gains_ = effective_gains(type_, g); }
  // The feed-forward's terms (feedforward.hpp: kFfExact, kFfGravityOnly, kFfNone, or parts).
  void set_feedforward(unsigned terms) override { terms_ = terms; }
  unsigned feedforward() const override { return terms_; }
  void set_saturation(const Saturation& s) { sat_ = s; }

  ControllerType type() const { return type_; }
  const PhaseGains& gains() const override { return gains_; }
  const FlexibleJointModel& model() const { return model_; }
  // u_gc of eq. (8)/(12) at q_d (for checks and tools).
  Vec6 gravity_compensation(const Vec6& q_d_drive) const;

 private:
  const FlexibleJointModel& model_;
  ControllerType type_;
  PhaseGains gains_;
  unsigned terms_;
  Saturation sat_;
};


}  // namespace coman
