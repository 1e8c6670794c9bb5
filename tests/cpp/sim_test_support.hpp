// Helpers for the coman_sim tests.
#pragma once

#include <cmath>
#include <cstring>
#include <memory>

#include "coman/sim/contact_plant.hpp"
#include "coman/sim/ft.hpp"
#include "coman/sim/plant_registry.hpp"
#include "coman/sim/reduced_plant.hpp"
#include "coman/sim/simulate.hpp"
#include "test_support.hpp"

namespace coman::test {

// The stock models with motor damping and link friction removed (a conservative system).
inline std::shared_ptr<const ComanModels> undamped_models(double gravity = -1.0) {
  ComanConfig cfg = load_coman_config(source_path("config/coman.yaml"));
  cfg.sea.D.setZero();
  cfg.sea.N.setZero();
  if (gravity >= 0.0) cfg.robot.gravity = gravity;
  return build_coman_models(cfg, load_urdf(cfg.robot.urdf_path));
}

// Fall bounds that never trigger (for conservative free motion).
inline sim::FallBounds no_fall() {
  sim::FallBounds b;
  b.pitch_min = -1e6;
  b.pitch_max = 1e6;
  b.height_min = -1e6;
  b.height_max = 1e6;
  return b;
}

// The sec. 5.1 / Fig. 2 set-point: 0.3 rad on every sagittal joint, with the ankle sign
// that keeps the CoM over the feet in our convention (ankle -0.3, knee +0.3, hip +0.3; the
// literal +0.3 on all three leans the upper body back by 0.9 rad, past the 0.8 rad fall
// bound, CoM 137 mm behind the ankle: the contact robot tips over backwards).
inline Vec6 fig2_setpoint() {
  Vec6 q;
  q << -0.3, 0.3, 0.3, 0.3, 0.3, -0.3;
  return q;
}

// CoP from the two FT readings and the feet's true sensor poses.
inline double cop_from_frames(const sim::Plant& p, const Vec2& sensor_l, double pitch_l,
                              const Vec2& sensor_r, double pitch_r) {
  const SensorFrame& s = p.sensors();
  return sim::combined_cop(sim::cop_from_ft(s.ft_left, sensor_l, pitch_l, 0.0, 1e-6),
                           sim::cop_from_ft(s.ft_right, sensor_r, pitch_r, 0.0, 1e-6));
}

inline bool bit_equal(const SensorFrame& a, const SensorFrame& b) {
  auto eq = [](const auto& x, const auto& y) {
    for (int i = 0; i < x.size(); ++i)
      if (std::memcmp(&x[i], &y[i], sizeof(double)) != 0) return false;
    return true;
  };
  return a.utime == b.utime && a.seq == b.seq && eq(a.q, b.q) && eq(a.qdot, b.qdot) &&
         eq(a.theta, b.theta) && eq(a.theta_dot, b.theta_dot) && eq(a.tau, b.tau) &&
         eq(a.ft_left, b.ft_left) && eq(a.ft_right, b.ft_right);
}

}  // namespace coman::test
