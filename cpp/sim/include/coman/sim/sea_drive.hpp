// The series-elastic drive of every free-footed plant (contact, MuJoCo), eqs. (1)-(2) with
// the config's P, J, D, N, K_VT per drive (drive order LA LK LH RH RK RA):
//
//   link side:   tau_link = P (theta - q) - N q_dot          (spring minus link friction)
//   motor side:  J theta_ddot + D theta_dot + P (theta - q) = K_VT V
//
// One small pure function, so that the plants integrating the drive run the same code (the
// voltages are saturated by Plant::step before they get here), with the drive's
// imperfections (imperfections.hpp: gear backlash in the spring, the torque-constant drop
// near saturation, motor stiction and Coulomb + Stribeck friction; identities when off).
// How a plant integrates it is the plant's own: the contact plant inside its semi-implicit
// Euler / RK4 step (link friction implicit), the MuJoCo plant semi-implicitly beside
// MuJoCo's step.
#pragma once

#include "coman/core/coman_config.hpp"
#include "coman/core/types.hpp"
#include "coman/sim/imperfections.hpp"

namespace coman::sim {

struct SeaDrive {
  Vec6 P = Vec6::Zero();     // spring stiffness, Nm/rad
  Vec6 J = Vec6::Zero();     // motor + gear inertia (link side), kg m^2
  Vec6 D = Vec6::Zero();     // motor damping incl. back-EMF, Nm s/rad
  Vec6 N = Vec6::Zero();     // link friction of the physical joint, Nm s/rad
  Vec6 KVT = Vec6::Zero();   // voltage-to-torque gain, Nm/V
  static SeaDrive from(const SeaParams& s) { return SeaDrive{s.P, s.J, s.D, s.N, s.KVT}; }
};

// The drive's torque on each link joint and the motor accelerations, for link state
// (q, q_dot), motor state (theta, theta_dot), voltages V and the integrator's step h (the
// motor friction's stick test).
inline void sea_drive(const SeaDrive& d, const DriveImperfections& imp, const Vec6& q, const Vec6& qdot,
                      const Vec6& theta, const Vec6& theta_dot, const Vec6& V, double h, Vec6& link_torque,
                      Vec6& motor_acc) {
  const Vec6 spring = d.P.cwiseProduct(backlash_theta(imp, theta, q) - q);
  link_torque = spring - d.N.cwiseProduct(qdot);
  motor_acc = motor_friction(
      imp, (d.KVT.cwiseProduct(effective_volts(imp, V)) - d.D.cwiseProduct(theta_dot) - spring).cwiseQuotient(d.J),
      theta_dot, d.J, h);
}

// What the joint torque sensor reads: the spring torque P (theta - q) (through the backlash).
inline Vec6 sea_joint_torque_sensor(const SeaDrive& d, const DriveImperfections& imp, const Vec6& q,
                                    const Vec6& theta) {
  return d.P.cwiseProduct(backlash_theta(imp, theta, q) - q);
}

}  // namespace coman::sim
