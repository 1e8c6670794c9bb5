// One of the paper's controllers (coman_core JointController: A, B, C) driving a plant: the
// adapter between the controller interface and the plant's VoltagePolicy, with the
// reference as a set-point or a table sampled at the I/O rate.  No allocation per tick.
#pragma once

#include <memory>
#include <vector>

#include "coman/core/controller.hpp"
#include "coman/sim/simulate.hpp"

namespace coman::sim {

class ControllerPolicy final : public VoltagePolicy {
 public:
  // The policy shares ownership of the controller.  reference: one entry (a set-point,
  // held) or one per tick (the last held).
  ControllerPolicy(std::shared_ptr<JointController> controller, std::vector<JointReference> reference,
                   double io_period)
      : c_(std::move(controller)), ref_(std::move(reference)), dt_(io_period) {
    if (ref_.empty()) throw OptionsError("ControllerPolicy: the reference is empty");
  }
  void start(const SensorFrame&, double t) override { t0_ = t; }
  void compute(const SensorFrame& s, double t, Vec6& volts) override {
    std::size_t k = static_cast<std::size_t>((t - t0_) / dt_ + 0.5);
    if (k >= ref_.size()) k = ref_.size() - 1;
    c_->compute(s, ref_[k], out_);
    volts = out_.volts;
  }
  const ControlOutput& last() const { return out_; }

 private:
  std::shared_ptr<JointController> c_;
  std::vector<JointReference> ref_;
  double dt_ = 1e-3, t0_ = 0.0;
  ControlOutput out_;
};

}  // namespace coman::sim
