// Motor-side reference of a phase model along a desired link trajectory.
//
// Link equation (1)/(3) solved for the motor position that makes q_d(t) an exact motion,
// the minimum-norm solution in double support (eqs. 10, 14 generalised to motion):
//   theta_d = S q_d + P^-1 (S^T)^+ (M(q_d) qdd_d + C(q_d, qd_d) qd_d + N qd_d - tau_g(q_d))
// Motor equation (2)/(4) then gives the feed-forward voltage of eq. (C1):
//   V_mff = K_VT^-1 (J thdd_d + D thd_d + P (theta_d - S q_d))
// theta_d's rate and acceleration come from exact second-order time jets of the inverse
// dynamics (inverse_dynamics.hpp).  With qd_d = qdd_d = 0 this reduces to the set-point
// values: theta_d of eq. (10)/(14) and V_mff = -K_VT^-1 (S^T)^+ tau_g(q_d), the gravity
// part of u_gc in eq. (8)/(12).
#pragma once

#include "coman/core/flexible_joint.hpp"
#include <string>

#include "coman/core/reference.hpp"

namespace coman {

struct MotorReference {
  Vec6 theta = Vec6::Zero();      // theta_d, rad
  Vec6 theta_dot = Vec6::Zero();  // rad/s
  Vec6 theta_ddot = Vec6::Zero(); // rad/s^2
  Vec6 v_ff = Vec6::Zero();       // V_mff of eq. (C1), V
  VecN q_link;                    // q_d in the model's link coordinates
};

// Link-coordinate reference of a phase model from a drive-order reference:
// q_model = (S^T S)^-1 S^T q_drive (a permutation in single support; the mean of the two
// legs in double support).
VecN to_model_coordinates(const FlexibleJointModel& fm, const Vec6& drive_values);

// The feed-forward as a sum of named terms, so a run can use the exact one, the paper's
// Fig. 7 gravity compensation at q_d, none, or any part (docs/controllers.md
// "Feed-forward variants"; docs/experiments.md measures the parts on the contact plant).
// The link-equation terms, evaluated along q_d, set the spring deflection
//   theta_d - S q_d = P^-1 (S^T)^+ f,   f = [inertia] M qdd_d + [coriolis] C qd_d
//                                           + [friction] N qd_d - [gravity] tau_g(q_d)
// and V_mff = K_VT^-1 (P (theta_d - S q_d) + [motor-inertia] J thdd_d + [motor-damping] D thd_d)
// ("motor" is both; D carries the back-EMF, so motor-damping is the voltage that moves the
// motor at thd_d against it).  [rates]: theta_d
// is differentiated along the trajectory (thd_d, thdd_d from the jets) and the feedback
// damps toward qd_d and thd_d; without it every term is taken at the present sample with
// no rates (the controller damps toward rest), as the paper's set-point laws do.
enum FeedForwardTerm : unsigned {
  kFfGravity = 1u << 0,
  kFfCoriolis = 1u << 1,
  kFfInertia = 1u << 2,
  kFfFriction = 1u << 3,
  kFfMotorInertia = 1u << 4,
  kFfMotorDamping = 1u << 5,
  kFfRates = 1u << 6,
};
inline constexpr unsigned kFfMotor = kFfMotorInertia | kFfMotorDamping;
inline constexpr unsigned kFfNone = 0;
inline constexpr unsigned kFfGravityOnly = kFfGravity;   // Fig. 7 G_ff: u_gc at q_d
inline constexpr unsigned kFfExact =                      // eqs. (C1)-(C2)
    kFfGravity | kFfCoriolis | kFfInertia | kFfFriction | kFfMotor | kFfRates;
// "exact", "gravity", "none", or terms joined by '+' (gravity+rates+inertia; "motor" is
// motor-inertia+motor-damping).  False with
// `error` naming the unknown part and the accepted words.
bool parse_feedforward(const std::string& text, unsigned& terms, std::string& error);
// The name parse_feedforward reads back ("exact", "gravity", "none" or the '+' list).
std::string feedforward_name(unsigned terms);

// tracking = false uses only q_d (set-point values; velocities and accelerations ignored):
// kFfGravityOnly; tracking = true is kFfExact.
void motor_reference(const FlexibleJointModel& fm, const JointReference& ref, bool tracking,
                     MotorReference& out);
void motor_reference(const FlexibleJointModel& fm, const JointReference& ref, unsigned terms,
                     MotorReference& out);

}  // namespace coman
