// Double support's feed-forward from the whole-body model (walk.ds_feedforward: whole_body;
// docs/controllers.md "Switching jumps").
//
// The paper's DS model (eqs. 9-12) lumps the legs and splits every joint torque equally
// between the two drives of the joint, (S^T)^+ = S / 2: theta_d - S q_d and V_mff of
// eq. (C1) carry half the robot on each leg for the whole of double support.  The SS models
// (eqs. 13-14) carry it on the support leg.  So at every DS <-> SS switch the exact (C1)-(C2)
// feed-forward steps from the half split to the whole load (the SS -> DS step back likewise):
// a step the robot never makes, because its weight moves from one foot to the other over the
// double support.
//
// The whole-body model of double support is the closed chain with both feet on the ground.
// Its inverse dynamics along the reference is statically indeterminate; with a share lambda
// of the ground reaction on the right foot and 1 - lambda on the left it is exactly
//   tau(lambda) = (1 - lambda) tau_LSS + lambda tau_RSS,
// because the joint torques are affine in the right foot's reaction (tau = tau_LSS - J_R^T F_R)
// and tau_RSS is the one with F_R carrying all of it (each SS model is the same chain rooted
// at its support foot, the other foot's reaction zero).  The motor reference of eq. (C1) is
// linear in tau (theta_d - S q_d = P^-1 tau, V_mff = K_VT^-1 (J thdd_d + D thd_d + P (theta_d
// - S q_d))), so the whole-body reference is the same blend of the two SS models' references,
// on each leg's own angles.  With lambda = 0 at the entry from LSS and 1 at the exit to RSS
// (and mirrored) it is the SS model's own feed-forward at both switches: continuous.  The
// rate of lambda itself is not fed forward (theta_d's rate lacks lambda' (theta_R - theta_L)).
#pragma once

#include "coman/core/controller.hpp"
#include "coman/core/ds_legs.hpp"
#include "coman/core/feedforward.hpp"
#include "coman/core/reference.hpp"

namespace coman {

// The whole-body DS motor reference: (1 - right_share) LSS + right_share RSS on r (drive
// order, both legs' own angles), the feed-forward terms `terms`.  `scratch` holds the RSS
// reference; no allocation.
void whole_body_ds_reference(const FlexibleJointModel& lss, const FlexibleJointModel& rss, double right_share,
                             const JointReference& r, unsigned terms, MotorReference& scratch, MotorReference& out);

// What the DS law gains when its motor reference's load part (spring deflection theta_d -
// S q_d, its rates, V_mff's share of them) comes from `wb` instead of the DS model's own
// `ds_ref` (the DS controller's output, the same terms): the law's K_m1 and K_m2 on the
// deflection's change plus V_mff's.  The legs' own angles (S q_d of each leg against the
// mean) are left to the DS law's leg treatment (ds_legs.hpp), so this is independent of it.
// As a shift of the DS law's motor reference (ds_legs.hpp LawShift; no link terms):
// ds_whole_body_correction = ds_whole_body_shift(...).volts(g).
LawShift ds_whole_body_shift(const FlexibleJointModel& ds, unsigned terms, const MotorReference& ds_ref,
                             const MotorReference& wb, const JointReference& r);
Vec6 ds_whole_body_correction(const FlexibleJointModel& ds, const PhaseGains& g, unsigned terms,
                              const MotorReference& ds_ref, const MotorReference& wb, const JointReference& r);

// The right foot's share of the load along the double support: from `from` at t0 to `to` at
// t1 with a smoothstep (its rate zero at both ends), held outside [t0, t1].
double ds_right_share(double from, double to, double t0, double t1, double t);

}  // namespace coman
