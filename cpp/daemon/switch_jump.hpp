// The raw controller jump at a phase switch, split into what it is made of (issue 13;
// docs/controllers.md, "Switching jumps").  Both controllers run the one law
//   V = K_m1 (theta_d - theta) + K_j1 (S q_d - S q) + K_m2 (thd_d - thd) + K_j2 (S qd_d - S qd) + V_mff
// on the same frame and reference, each side's inputs as its options leave them (the DS
// law's per-leg shift, walk.ds_law, and whole-body feed-forward shift, walk.ds_feedforward:
// a LawShift, ds_legs.hpp).  With e the four errors of the outgoing controller and
// D = incoming - outgoing, the jump splits exactly into
//   feedforward:  D V_mff + K_to (D (theta_d - S q_d), D (thd_d - S qd_d))   the motor
//                 references' load part: spring deflection and V_mff of eqs. (C1)-(C2) / (10),
//                 (14) (the DS model's equal split, or the whole-body one's load share)
//   ds_averaging: K_to (D S q_d, D S qd_d, D (S q_d - S q), D (S qd_d - S qd))   the paper's DS
//                 law feeds back and references the mean of the two legs, SS each leg's own
//                 (zero between the per-leg DS law and an SS law)
//   gains:        D K * e                                                    the gain sets differ
// and total = after - before = their sum (tested).  Beside them, not part of the sum: ds_legs
// and ds_feedforward, the options' own voltage terms' differences (what the per-leg and the
// whole-body terms add to the paper's DS law at the switch).  Nothing here allocates.
#pragma once

#include "coman/core/controller.hpp"
#include "coman/core/ds_legs.hpp"
#include "coman/core/flexible_joint.hpp"
#include "coman/core/reference.hpp"
#include "coman/core/sensor_frame.hpp"

namespace coman::daemon {

struct SwitchJumpTerms {
  Vec6 feedforward = Vec6::Zero(), averaging = Vec6::Zero(), gains = Vec6::Zero(), total = Vec6::Zero();
  Vec6 ds_legs = Vec6::Zero(), ds_feedforward = Vec6::Zero();   // the options' terms (in the parts above)
  // false when a side is not the paper's law (a registered controller that fills no motor
  // reference of its model): then only ds_legs, ds_feedforward and total are set, the
  // other parts are zero.
  bool decomposed = true;
};

// One controller's side of a switch: its model, gains, output (motor reference), the shift
// of its inputs by the per-leg DS law (legs) and by the whole-body DS feed-forward (ff), both
// zero outside DS or with the option off.
struct SwitchSide {
  const FlexibleJointModel* model = nullptr;
  const PhaseGains* gains = nullptr;
  const ControlOutput* out = nullptr;
  LawShift legs, ff;
};

// rates: the feed-forward's `rates` term is on (the K_j2 term then damps toward q_d's rate).
SwitchJumpTerms decompose_switch_jump(const SwitchSide& from, const SwitchSide& to, const SensorFrame& s,
                                      const JointReference& r, bool rates);

}  // namespace coman::daemon
