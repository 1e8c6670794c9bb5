// The robot's calibration values (robot_hal.calibration in config/daemon.yaml): what is
// subtracted from a driver's raw readings to give the frame the controllers use.  Applied in
// one place, by the driver side of the HAL (the LCM robot bridge, or any driver fed through
// the mailbox), never by the loop, so a frame is calibrated once whatever reads it.
//
//   q     = q_raw     - link_offset       (link encoder zero, rad, drive order)
//   theta = theta_raw - motor_offset      (motor encoder zero referred to the link side, rad)
//   ft    = ft_raw    - ft_bias           (each foot's wrench with the foot unloaded, N / Nm)
//
// Velocities are not changed (an offset has no rate) and neither is tau: it is the
// driver's torque measurement, which the controllers do not use (docs/robot_contract.md).
// docs/bringup.md measures each value.
#pragma once

#include <string>

#include "coman/core/sensor_frame.hpp"

namespace coman::hal {

struct Calibration {
  Vec6 link_offset = Vec6::Zero();
  Vec6 motor_offset = Vec6::Zero();
  Wrench ft_bias_left = Wrench::Zero();
  Wrench ft_bias_right = Wrench::Zero();

  // In place; no allocation.
  void apply(SensorFrame& f) const {
    f.q -= link_offset;
    f.theta -= motor_offset;
    f.ft_left -= ft_bias_left;
    f.ft_right -= ft_bias_right;
  }
  bool is_zero() const {
    return link_offset.isZero(0.0) && motor_offset.isZero(0.0) && ft_bias_left.isZero(0.0) &&
           ft_bias_right.isZero(0.0);
  }
  // "" when usable; else which value and why (an offset beyond a quarter turn is a wrong
  // sign or unit rather than an encoder zero; a bias beyond the sensor's range is not a bias).
  std::string check(double max_ft_force, double max_ft_torque) const;
};

}  // namespace coman::hal
