// A closed-loop walk as the daemon runs it, without the LCM I/O thread: ControlLoop::tick
// (safety chain, walk FSM, CoP estimate, the paper's controller, bumpless transfer) on the
// HAL wrapper over the simulated robot, for a whole trajectory file, per plant and
// controller.  The trajectory comes from `coman trajectory` (bench/run_plant makes the
// 10 s `long` preset and passes it as COMAN_BENCH_TRAJECTORY).
//
// Counters: realtime = simulated seconds per wall second; s_per_tick = wall time per
// control period.  Each timed run must end with the whole trajectory walked (every phase
// switch made, no sensor fault, not in safe mode): a walk that fell would time no-op plant
// steps, and is reported as an error instead.  (A switching-condition warning, eq. 27, does
// not invalidate the timing: the reduced plant raises it, docs/daemon.md.)
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <memory>
#include <string>

#include "coman/hal/sim_backend.hpp"
#include "coman/sim/plant_registry.hpp"
#include "control_loop.hpp"
#include "daemon_config.hpp"
#include "trajectory_file.hpp"

using namespace coman;
using namespace coman::daemon;

namespace {

std::string source(const std::string& rel) { return std::string(COMAN_SOURCE_DIR) + "/" + rel; }

std::shared_ptr<const ComanModels> models() {
  static auto m = load_coman_models(source("config/coman.yaml"));
  return m;
}

const Trajectory* trajectory() {
  static std::unique_ptr<Trajectory> t = [] {
    const char* path = std::getenv("COMAN_BENCH_TRAJECTORY");
    if (!path || !*path) return std::unique_ptr<Trajectory>();
    return std::make_unique<Trajectory>(Trajectory::load(path));
  }();
  return t.get();
}

struct WalkRig {
  DaemonConfig cfg;
  GainSet gains;
  std::unique_ptr<hal::Hal> hal;
  std::unique_ptr<Queues> q = std::make_unique<Queues>();
  std::unique_ptr<ControlLoop> loop;
  int ticks = 0;

  WalkRig(const char* kind, const std::string& controller, const Trajectory& traj,
          double internal_step, const char* cop_feedback) {
    cfg = load_daemon_config(source("config/daemon.yaml"));
    cfg.controller = controller;
    // As coman_daemon --plant: the `auto` choices (FT switching, CoP layer) follow the plant.
    cfg.plant = kind;
    cfg.cop_feedback = cop_feedback;
    gains = load_gains(source("config/gains.yaml"));
    sim::PlantOptions po;
    po.io_period = 1.0 / cfg.rate_hz;
    po.internal_step = internal_step;   // 0: the plant's default
    auto plant = sim::make_plant(kind, models(), po);
    sim::InitialState s0;
    s0.q = traj.at(0.0).ref.q;   // as coman_daemon --mode walk: start in the first posture
    plant->reset(s0);
    hal::HalLimits lim;
    lim.voltage = cfg.voltage;
    lim.max_link_velocity = cfg.max_link_velocity;
    lim.stale_after_us = static_cast<std::int64_t>(cfg.sensor_timeout * 1e6);
    hal = std::make_unique<hal::Hal>(std::make_unique<hal::SimBackend>(std::move(plant)), lim);
    loop = std::make_unique<ControlLoop>(cfg, models(), gains, *hal, *q);
    loop->set_trajectory(&traj);
    loop->set_mode_local(Mode::Walk, 0);
    ticks = static_cast<int>((traj.duration() + 0.5) * cfg.rate_hz);
  }
  void run() {
    const std::int64_t period_us = static_cast<std::int64_t>(1e6 / cfg.rate_hz + 0.5);
    TickRecord t;
    StatusRecord s;
    AckRecord a;
    for (int k = 0; k < ticks; ++k) {
      loop->tick(k * period_us);
      while (q->ticks.pop(t)) {   // what the I/O thread takes off the loop
      }
      while (q->status.pop(s)) {
      }
      while (q->acks.pop(a)) {
      }
    }
  }
};

void BM_Walk(benchmark::State& state, const char* kind, const char* controller,
             double internal_step, const char* cop_feedback = "auto") {
  const Trajectory* traj = trajectory();
  if (!traj) {
    state.SkipWithError("set COMAN_BENCH_TRAJECTORY to a coman trajectory file (bench/run_plant does)");
    return;
  }
  double sim_s = 0.0;
  int ticks = 0;
  bool rig_cop_on = false;
  for (auto _ : state) {
    state.PauseTiming();
    auto rig = std::make_unique<WalkRig>(kind, controller, *traj, internal_step, cop_feedback);
    state.ResumeTiming();
    rig->run();
    state.PauseTiming();
    ticks = rig->ticks;
    rig_cop_on = rig->loop->cop_layer().on();
    sim_s = rig->ticks / rig->cfg.rate_hz;
    const std::int32_t fell = daemon::kFaultSensorStale | daemon::kFaultSensorNonFinite | daemon::kFaultController;
    const bool walked = rig->loop->walk_finished() && (rig->loop->faults() & fell) == 0 &&
                        rig->loop->mode() != Mode::Safe &&
                        rig->loop->switch_count() == static_cast<std::int64_t>(traj->switches().size());
    if (!walked) {
      state.SkipWithError("the walk did not complete (sensor fault, safe mode or missing switches): "
                          "timing not valid");
      return;
    }
    rig.reset();
    state.ResumeTiming();
  }
  state.counters["realtime"] = benchmark::Counter(sim_s, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["s_per_tick"] = benchmark::Counter(
      ticks, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.SetLabel(std::string(kind) + ", controller " + controller + ", " +
                 std::to_string(sim_s) + " s walk" +
                 (internal_step > 0.0 ? ", internal step " + std::to_string(internal_step * 1e3) + " ms" : "") +
                 ", CoP feedback " + (rig_cop_on ? "on" : "off"));
}

}  // namespace

BENCHMARK_CAPTURE(BM_Walk, contact/A, "contact", "A", 0.0)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Walk, contact/B, "contact", "B", 0.0)->Unit(benchmark::kMillisecond);
// The CoP / ZMP feedback layer off (the paper's pure joint tracking), same run: its cost.
BENCHMARK_CAPTURE(BM_Walk, contact_no_cop/A, "contact", "A", 0.0, "off")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Walk, reduced/A, "reduced", "A", 0.0)->Unit(benchmark::kMillisecond);
// The contact plant at the finer 0.1 ms step: what the 0.2 ms default buys (same run).
BENCHMARK_CAPTURE(BM_Walk, contact_h0.1ms/A, "contact", "A", 1e-4)->Unit(benchmark::kMillisecond);

// The MuJoCo plant (bench/run_plant runs these on the `short` walk, beside contact/A).
BENCHMARK_CAPTURE(BM_Walk, mujoco/A, "mujoco", "A", 0.0)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Walk, mujoco/B, "mujoco", "B", 0.0)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
