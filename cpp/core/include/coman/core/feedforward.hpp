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

// tracking = false uses only q_d (set-point values; velocities and accelerations ignored).
void motor_reference(const FlexibleJointModel& fm, const JointReference& ref, bool tracking,
                     MotorReference& out);

}  // namespace coman
