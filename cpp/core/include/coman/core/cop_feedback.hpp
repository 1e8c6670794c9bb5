// The outer level of the multilevel scheme: CoP / ZMP feedback above the joint controllers
// (docs/daemon.md, "CoP feedback").  Pure functions and plain state, no allocation; the
// daemon holds the state and calls one step per tick.
//
// Sagittal plane, one coordinate x along the ground (the caller chooses the frame: the
// support sole's, docs/daemon.md).  Three parts:
//
//  1. DCM tracking (Englsberger, Ott, Albu-Schaeffer 2015, "Three-dimensional bipedal
//     walking control based on divergent component of motion", IEEE T-RO 31(2), eq. 23;
//     Kajita et al. 2010, "Biped walking stabilization based on linear inverted pendulum
//     tracking", IROS): with the linear inverted pendulum xi' = omega (xi - p), the CoP
//         p_d = p_ref + (1 + k_dcm / omega) (xi - xi_ref)
//     makes the DCM error decay at the rate k_dcm.
//  2. The CoP command p_c = p_d kept inside the support polygon with the margin of the
//     paper's switching condition, eq. (27): a CoP that may move at v_CoP for up to t_s
//     (the switching-time bound, eq. 26) must stay farther than t_s v_CoP / alpha_CoP from
//     the edge for (27) to hold at any switch, and never nearer than `min_margin`.
//  3. Realising p_c through the joint references (position-controlled SEA joints take no
//     torque command): an ankle admittance (Kajita et al. 2010's ankle torque control,
//     Caron et al. 2019 "Stair climbing stabilization of the HRP-4 humanoid robot using
//     whole-body admittance control", ICRA, foot damping), a lean of the legs in contact
//     about their ankles with the trunk kept upright,
//         lean' = -ankle_admittance (p_c - p) - lean / ankle_leak_time   (walking)
//     (leaning forward first moves the CoP back, so a CoP behind its command leans the
//     body back); and a hip strategy (Stephens 2007, "Humanoid push recovery") for the part
//     of p_d the polygon cannot take: the trunk pitches towards the excess,
//         trunk' = hip_gain (p_d - p_c) - trunk / hip_leak_time,
//     whose angular acceleration moves the centroidal moment pivot beyond the CoP.
//  4. Standing, the hip strategy through angular momentum instead (hip_accel_gain > 0):
//     the part of p_d the polygon cannot take is a centroidal moment pivot (CMP) offset
//     (Hofmann, Popovic, Herr 2009, "Exploiting angular momentum to enhance bipedal
//     center-of-mass control", ICRA: x_cmp = x_cop - tau_y / F_z), which the trunk makes with
//     its angular acceleration, tau_y ~ I_trunk trunk'' (Stephens 2007's ankle-hip strategy;
//     Pratt, Carff, Drakunov, Goswami 2006, "Capture point: a step toward humanoid push
//     recovery", Humanoids: the flywheel accelerated and braked bang-bang within its angle
//     bound, which shifts the capture point by at most I_trunk max_trunk / (m z)):
//         trunk'' = hip_accel_gain e - trunk / T^2 - 2 trunk' / T,   |trunk''| <= max_trunk_accel,
//     braking so as to stop at max_trunk, T = hip_return_time, e = p_d - p_c; and, since a
//     rolled foot leaves the flat-foot DCM blind to the excess (the CoP then sits on the edge
//     with p_d inside), e is at least hip_edge_excess towards an edge the measured CoP sits
//     within hip_edge_band of.  The acceleration goes into the reference's q'' (the exact
//     feed-forward then gives the hip torque instead of a tracking lag).
// With a CoP on its command, no DCM error and no excess, nothing changes: zero offsets
// give the joint references back unchanged.
#pragma once

#include "coman/core/planar_model.hpp"
#include "coman/core/reference.hpp"
#include "coman/core/sole.hpp"

namespace coman {

struct CopFeedbackGains {
  double k_dcm = 2.0;               // 1/s, DCM error decay rate
  double ankle_admittance = 4.0;    // rad/s of lean per m of CoP error
  double ankle_leak_time = 1.0;     // s, the lean returns to 0 while walking (0: no leak)
  double max_lean = 0.12;           // rad
  double hip_gain = 20.0;           // rad/s of trunk pitch per m of excess
  double hip_leak_time = 0.5;       // s
  double max_trunk = 0.3;           // rad
  double min_margin = 0.01;         // m, the CoP command never nearer the edge
  // Part 4 (0: part 3's first-order hip law; the daemon sets it for standing only).
  double hip_accel_gain = 0.0;      // rad/s^2 of trunk acceleration per m of CMP offset (~ m g / I_trunk)
  double hip_return_time = 0.3;     // s, the trunk's critically damped return upright
  double max_trunk_accel = 60.0;    // rad/s^2
  double hip_edge_band = 0.005;     // m: the measured CoP this near an edge: the ankle saturated
  double hip_edge_excess = 0.0;     // m of CMP offset wanted at least while it is
};

// eq. (27) turned into a distance: the CoP command keeps max(min_margin, t_s v_cop / alpha)
// from each edge of a polygon of the given length, at most leaving its middle.
double cop_command_margin(double alpha_cop, double t_s, double v_cop, double min_margin,
                          double polygon_length);

// p clamped into [heel + margin, toe - margin] (the middle when the margin leaves nothing).
double clamp_into_polygon(double p, double heel, double toe, double margin);

// Englsberger's DCM tracking law (part 1).
inline double dcm_cop_command(double p_ref, double xi, double xi_ref, double k_dcm, double omega) {
  return p_ref + (1.0 + k_dcm / omega) * (xi - xi_ref);
}

struct CopFeedbackInput {
  double cop = 0.0;            // measured CoP, m
  bool cop_valid = false;      // no feet loaded (or a bad frame): the lean only leaks
  double zmp_ref = 0.0;        // the reference's ZMP, m
  double dcm = 0.0, dcm_ref = 0.0;   // x + xdot / omega, measured and of the reference, m
  double omega = 5.4;          // sqrt(g / z_c), 1/s
  double heel = kSoleHeelX, toe = kSoleToeX;   // support polygon, m (sole.hpp)
  double v_cop = 0.0;          // CoP speed bound of eq. (25), m/s
  double alpha_cop = 0.5, t_s = 0.05;   // eq. (27)
  bool leak = true;            // walking: the offsets return to the plan
};

struct CopFeedbackState {
  double lean = 0.0, lean_rate = 0.0;     // rad, rad/s: legs in contact about their ankles
  double trunk = 0.0, trunk_rate = 0.0;   // rad, rad/s: trunk pitch (hip strategy)
  double trunk_accel = 0.0;               // rad/s^2 (part 4; 0 with part 3)
  void reset() { *this = CopFeedbackState{}; }
};

struct CopFeedbackOutput {
  double cop_desired = 0.0;   // p_d, before the polygon
  double cop_command = 0.0;   // p_c, inside it
  double margin = 0.0;        // the eq. (27) margin used, m
};

// The trunk acceleration of part 4 for a wanted CMP offset e over one period dt, bounded and
// braking so that the trunk stops at +-max_trunk.
double hip_trunk_accel(const CopFeedbackGains& g, double e, double trunk, double trunk_rate, double dt);

// One control period dt: parts 1-4 above, the offsets bounded by max_lean / max_trunk.
void cop_feedback_step(const CopFeedbackGains& g, const CopFeedbackInput& in, double dt,
                       CopFeedbackState& s, CopFeedbackOutput& out);

// Drive-order joint offsets of a unit lean of each leg about its ankle with the trunk kept
// upright, and of a unit trunk pitch with both legs keeping their orientation, from the
// joint signs of the single-support model rooted at the left foot (drive order = its
// model order).  Positive: forward (the top of the body moves forward).
struct PostureOffsets {
  Vec6 lean_left = Vec6::Zero(), lean_right = Vec6::Zero(), trunk = Vec6::Zero();
};
PostureOffsets posture_offsets(const PlanarModel& lss);

// The offsets as applied: each leg's own lean (the daemon blends a leg's lean in and out
// as it lands and lifts, so that no reference jumps) and the trunk pitch, with rates.
struct PostureOffsetValues {
  double lean_left = 0.0, lean_right = 0.0, trunk = 0.0;               // rad
  double lean_left_rate = 0.0, lean_right_rate = 0.0, trunk_rate = 0.0;   // rad/s
  double trunk_accel = 0.0;                                             // rad/s^2, into qdd
};

// r with the offsets added to q, their rates to qd and the trunk's acceleration to qdd (all
// zero: r unchanged).
void apply_posture_offsets(const PostureOffsets& o, const PostureOffsetValues& v, JointReference& r);

}  // namespace coman
