// A test rig around the daemon's ControlLoop: the reduced plant behind a backend the test
// steers (faults injected on demand), the loop, its queues drained as the I/O thread would.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <memory>

#include "coman/hal/sim_backend.hpp"
#include "coman/sim/plant_registry.hpp"
#include "control_loop.hpp"
#include "daemon_config.hpp"
#include "hal_limits.hpp"
#include "test_support.hpp"

namespace coman::test {

using namespace coman::daemon;

// A backend the test steers: frames from a simulated plant, with faults injected on demand.
class ScriptedBackend final : public hal::Backend, public hal::SimulatorExtension {
 public:
  explicit ScriptedBackend(std::unique_ptr<sim::Plant> p) : plant_(std::move(p)) {}
  const char* name() const override { return "scripted"; }
  hal::ReturnType read(std::int64_t, double, SensorFrame& out) override {
    out = plant_->sensors();
    if (freeze_seq_) out.seq = frozen_seq_;
    else frozen_seq_ = out.seq;
    if (nan_) out.q[2] = std::nan("");
    // Injected readings (a sensor, a robot or a driver gone wrong).
    if (q_override_drive >= 0) out.q[q_override_drive] = q_override;
    if (qdot_override_drive >= 0) out.qdot[qdot_override_drive] = qdot_override;
    if (ft_override != 0.0) out.ft_left[2] = ft_override;
    out.driver_faults = driver_faults;
    return hal::ReturnType::Ok;
  }
  hal::ReturnType write(std::int64_t, double, const Vec6& v) override {
    last_written = v;
    plant_->step(v);
    return write_fails ? hal::ReturnType::Error : hal::ReturnType::Ok;
  }
  hal::SimulatorExtension* simulator() override { return this; }
  bool lockstep() const override { return true; }
  const char* fatal_error() const override { return fatal; }
  const char* fallen() const override { return fall; }
  bool freeze_seq_ = false, nan_ = false, write_fails = false;
  int q_override_drive = -1, qdot_override_drive = -1;
  double q_override = 0.0, qdot_override = 0.0, ft_override = 0.0;
  std::uint32_t driver_faults = 0;   // a driver's named faults, carried in the frame
  const char* fatal = nullptr;
  const char* fall = nullptr;   // a simulated robot's fall, as SimBackend reports it
  std::int64_t frozen_seq_ = 0;
  Vec6 last_written = Vec6::Zero();
  std::unique_ptr<sim::Plant> plant_;
};

struct Rig {
  DaemonConfig cfg;
  std::shared_ptr<const ComanModels> models = coman::test::stock_models();
  GainSet gains = load_gains(coman::test::source_path("config/gains.yaml"));
  ScriptedBackend* backend = nullptr;
  std::unique_ptr<hal::Hal> hal;
  std::unique_ptr<Queues> q = std::make_unique<Queues>();
  std::unique_ptr<ControlLoop> loop;
  std::int64_t now = 0;
  Vec6 prev = Vec6::Zero();
  double max_step = 0.0, max_abs = 0.0;

  // tweak: changes to the stock daemon configuration, applied before anything is built.
  explicit Rig(const std::string& controller = "A", const std::function<void(DaemonConfig&)>& tweak = {}) {
    cfg = load_daemon_config(coman::test::source_path("config/daemon.yaml"));
    cfg.controller = controller;
    if (tweak) tweak(cfg);
    sim::PlantOptions po;
    auto plant = sim::make_plant("reduced", models, po);
    plant->reset(sim::InitialState{});
    auto b = std::make_unique<ScriptedBackend>(std::move(plant));
    backend = b.get();
    hal = std::make_unique<hal::Hal>(std::move(b), hal_limits(cfg));
    loop = std::make_unique<ControlLoop>(cfg, models, gains, *hal, *q);
  }
  // n ticks as rt_runner and the I/O thread drive them (timing recorded, queues drained),
  // with nothing else in the loop: what the allocation tests count.
  void run_as_the_runner(int n) {
    TickRecord t;
    StatusRecord st;
    for (int i = 0; i < n; ++i) {
      loop->tick(now);
      loop->record_timing(1000.0, 10.0, 0);
      now += 1000;
      while (q->ticks.pop(t)) {
      }
      while (q->status.pop(st)) {
      }
    }
  }
  void run(double seconds) {
    const int n = static_cast<int>(seconds * cfg.rate_hz + 0.5);
    for (int i = 0; i < n; ++i) {
      loop->tick(now);
      now += 1000;
      const Vec6& v = loop->last_volts();
      max_step = std::max(max_step, (v - prev).cwiseAbs().maxCoeff());
      max_abs = std::max(max_abs, v.cwiseAbs().maxCoeff());
      prev = v;
      drain();
    }
  }
  void reset_extremes() { max_step = max_abs = 0.0; }
  double max_abs_since_reset() const { return max_abs; }
  void drain() {   // what the I/O thread would do
    TickRecord t;
    while (q->ticks.pop(t)) {
    }
    StatusRecord s;
    while (q->status.pop(s)) last_status = s;
  }
  void send(const InboundMsg& m) { ASSERT_TRUE(q->inbox.push(m)); }
  InboundMsg op(std::int8_t cmd, Mode mode = Mode::Idle) {
    InboundMsg m;
    m.kind = InboundMsg::kOperator;
    m.command = cmd;
    m.mode = static_cast<std::int8_t>(mode);
    return m;
  }
  StatusRecord last_status;
};

}  // namespace coman::test
