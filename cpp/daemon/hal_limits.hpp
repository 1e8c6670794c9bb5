// The HAL's per-frame limits from the daemon configuration: one conversion, used by the
// daemon and by the tests' rigs so both judge frames alike.
#pragma once

#include "coman/hal/hal.hpp"
#include "daemon_config.hpp"

namespace coman::daemon {

inline hal::HalLimits hal_limits(const DaemonConfig& cfg) {
  hal::HalLimits lim;
  lim.voltage = cfg.voltage;
  lim.max_link_velocity = cfg.max_link_velocity;
  lim.max_link_acceleration = cfg.max_link_acceleration;
  lim.max_velocity_mismatch = cfg.max_velocity_mismatch;
  lim.max_ft_force = cfg.max_ft_force;
  lim.max_ft_torque = cfg.max_ft_torque;
  lim.stale_after_us = static_cast<std::int64_t>(cfg.sensor_timeout * 1e6);
  lim.min_frame_interval = 1.0 / cfg.rate_hz;
  return lim;
}

}  // namespace coman::daemon
