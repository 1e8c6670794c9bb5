// The simulated robot as a HAL backend: the plant of cpp/sim in-process, in lockstep
// (every write advances the plant one I/O period).  Header of the coman_hal_sim target: a
// robot build links coman_hal only and never the simulator.
#pragma once

#include <memory>

#include "coman/hal/hal.hpp"
#include "coman/sim/plant.hpp"

namespace coman::hal {

class SimBackend final : public Backend, public SimulatorExtension {
 public:
  explicit SimBackend(std::unique_ptr<sim::Plant> plant) : plant_(std::move(plant)) {}
  const char* name() const override { return "sim"; }
  ReturnType read(std::int64_t, double, SensorFrame& out) override {
    out = plant_->sensors();
    return ReturnType::Ok;
  }
  ReturnType write(std::int64_t, double, const Vec6& volts) override {
    plant_->step(volts);
    return ReturnType::Ok;
  }
  bool lockstep() const override { return true; }
  // A plant whose state went non-finite cannot be stepped on: the run must end.
  const char* fatal_error() const override {
    return plant_->truth().fall_reason == sim::FallReason::NonFinite
               ? "the simulated plant's state went non-finite (its integrator diverged)"
               : nullptr;
  }
  SimulatorExtension* simulator() override { return this; }
  // SimulatorExtension.
  void on_phase(Phase p) override { plant_->set_phase(p); }
  bool phase_switch_remaps_state() const override { return plant_->phase_switch_remaps_state(); }
  // The plant's fall (a diverged state is fatal_error's, not a fall).
  const char* fallen() const override {
    const sim::PlantTruth& t = plant_->truth();
    return t.fallen && t.fall_reason != sim::FallReason::NonFinite ? sim::fall_reason_name(t.fall_reason)
                                                                   : nullptr;
  }
  sim::Plant& plant() { return *plant_; }
  const sim::Plant& plant() const { return *plant_; }

 private:
  std::unique_ptr<sim::Plant> plant_;
};

}  // namespace coman::hal
