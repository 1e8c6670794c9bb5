// A SensorFrame as the Python dict the bindings give and take (Plant.sensors(),
// coman.loop.SensorFrame.to_dict, a Python policy's argument): one place for its keys.
#pragma once

#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>

#include "coman/core/sensor_frame.hpp"

namespace coman::py_bind {

inline pybind11::dict sensors_dict(const SensorFrame& s) {
  using Vec = Eigen::VectorXd;
  pybind11::dict d;
  d["utime"] = s.utime;
  d["seq"] = s.seq;
  d["q"] = Vec(s.q);
  d["qdot"] = Vec(s.qdot);
  d["theta"] = Vec(s.theta);
  d["theta_dot"] = Vec(s.theta_dot);
  d["tau"] = Vec(s.tau);
  d["ft_left"] = Vec(s.ft_left);
  d["ft_right"] = Vec(s.ft_right);
  return d;
}

}  // namespace coman::py_bind
