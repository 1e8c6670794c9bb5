// Sagittal wrench helpers: moving a ground-reaction wrench between points, expressing it
// in a foot frame (what an FT sensor reports) and the centre of pressure on the ground.
//
// Planar conventions of coman_core: vectors (x forward, z up), moments about +y,
// (r x F)_y = r_z F_x - r_x F_z, rotate(phi, .) maps a body frame to the world.
// A reported wrench is [fx fy fz tx ty tz] with fy = tx = tz = 0.
//
// (The CoP-from-FT estimate is used by the sim tests; the daemon's estimator is coman_core's
// estimate_cop, cop.hpp, which tests/cpp/test_cop_estimate.cpp checks against the plants.)
#pragma once

#include <cmath>
#include <limits>

#include "coman/core/planar_dynamics.hpp"
#include "coman/core/sensor_frame.hpp"

namespace coman::sim {

// Moment about B of a wrench (F, tau_A) acting at A.
inline double moment_at(const Vec2& F, double tau_A, const Vec2& A, const Vec2& B) {
  const Vec2 r = A - B;
  return tau_A + r[1] * F[0] - r[0] * F[1];
}

// The wrench (F, tau_A at A), world, as a sensor at S on a foot of pitch phi reads it.
inline Wrench wrench_at(const Vec2& F, double tau_A, const Vec2& A, const Vec2& S,
                        double foot_pitch) {
  const Vec2 Ff = rotate(-foot_pitch, F);
  Wrench w;
  w << Ff[0], 0.0, Ff[1], 0.0, moment_at(F, tau_A, A, S), 0.0;
  return w;
}

// x of the point on the ground plane z = ground_z about which the wrench has no moment;
// NaN unless F_z > min_fz.
inline double cop_on_ground(const Vec2& F, double tau_A, const Vec2& A, double ground_z,
                            double min_fz = 1e-6) {
  if (!(F[1] > min_fz)) return std::numeric_limits<double>::quiet_NaN();
  return A[0] - (tau_A + (A[1] - ground_z) * F[0]) / F[1];
}

struct FootCop {
  double x = std::numeric_limits<double>::quiet_NaN();   // world
  double fz = 0.0;                                        // world vertical force, N
  bool valid = false;
};

// CoP of one foot from its FT reading (foot frame) and the sensor's world pose.
inline FootCop cop_from_ft(const Wrench& ft, const Vec2& sensor_world, double foot_pitch,
                           double ground_z = 0.0, double min_fz = 1.0) {
  FootCop c;
  const Vec2 F = rotate(foot_pitch, Vec2(ft[0], ft[2]));
  c.fz = F[1];
  c.valid = F[1] > min_fz;
  if (c.valid) c.x = cop_on_ground(F, ft[4], sensor_world, ground_z, 0.0);
  return c;
}

// CoP of both feet: the vertical-force-weighted mean of the loaded feet (NaN if none).
inline double combined_cop(const FootCop& l, const FootCop& r) {
  double num = 0.0, den = 0.0;
  for (const FootCop* c : {&l, &r})
    if (c->valid) {
      num += c->x * c->fz;
      den += c->fz;
    }
  return den > 0.0 ? num / den : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace coman::sim
