// Timing of the simulated plants (coman_sim): one I/O step (1 ms) and one simulated
// second, for the reduced plant (DS and LSS models) and the contact plant.  Each timed
// tick is a baseline-PD evaluation plus Plant::step() -- what a closed-loop run does; the
// PD (a few ns) keeps the robot standing so that the contacts stay active.
//
// Counters: realtime = simulated seconds per wall second; s_per_internal_step = wall time
// per internal integration step (for the comparison with MuJoCo's mj_step at the same
// timestep, bench/run_plant); allocs: none are made (tests/cpp/test_sim_no_alloc.cpp).
//
//   bench/run_plant            # this plus MuJoCo in the same run, with ratios
#include <benchmark/benchmark.h>

#include <memory>

#include "coman/sim/contact_plant.hpp"
#include "coman/sim/plant_registry.hpp"
#include "coman/sim/reduced_plant.hpp"
#include "coman/sim/simulate.hpp"

using namespace coman;
using namespace coman::sim;

namespace {

std::shared_ptr<const ComanModels> models() {
  static auto m = load_coman_models(std::string(COMAN_SOURCE_DIR) + "/config/coman.yaml");
  return m;
}

struct Rig {
  std::unique_ptr<Plant> plant;
  std::unique_ptr<BaselineMotorPd> pd;
  Vec6 V = Vec6::Zero();
  PlantState start;

  Rig(const char* kind, Phase phase, Integrator integ = Integrator::Default) {
    PlantOptions o;
    o.integrator = integ;
    plant = make_plant(kind, models(), o);
    InitialState s;
    s.phase = phase;
    s.q << -0.1, 0.2, -0.1, -0.1, 0.2, -0.1;
    plant->reset(s);
    pd = std::make_unique<BaselineMotorPd>(models(), phase);
    Vec6 sp = s.q;
    sp[kRK] += 0.1;   // something to do
    pd->add_setpoint(0.0, sp);
    start = plant->save();
  }
  void tick() {
    pd->compute(plant->sensors(), plant->time(), V);
    plant->step(V);
  }
};

void run_ticks(benchmark::State& state, Rig& rig, int ticks) {
  long n = 0;
  for (auto _ : state) {
    for (int k = 0; k < ticks; ++k) rig.tick();
    benchmark::DoNotOptimize(rig.plant->sensors().ft_left[2]);
    n += ticks;
    if (rig.plant->time() > 20.0 || rig.plant->fallen()) {   // keep every tick a real one
      state.PauseTiming();
      rig.plant->restore(rig.start);
      state.ResumeTiming();
    }
  }
  if (rig.plant->fallen()) state.SkipWithError("the plant fell: the timing would be of no-ops");
  (void)n;
  const double per_iter_sim = ticks * rig.plant->io_period();
  state.counters["realtime"] =
      benchmark::Counter(per_iter_sim, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["internal_step_s"] = rig.plant->internal_step();
  state.counters["s_per_internal_step"] = benchmark::Counter(
      static_cast<double>(ticks) * rig.plant->substeps(),
      benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

void BM_Plant(benchmark::State& state, const char* kind, Phase phase, Integrator integ, int ticks) {
  Rig rig(kind, phase, integ);
  run_ticks(state, rig, ticks);
  state.SetLabel(std::string(kind) + " " + phase_name(phase) + ", " +
                 integrator_name(rig.plant->integrator()) + ", h = " +
                 std::to_string(rig.plant->internal_step() * 1e3) + " ms");
}

}  // namespace

BENCHMARK_CAPTURE(BM_Plant, step/reduced/DS, "reduced", Phase::DS, Integrator::Default, 1);
BENCHMARK_CAPTURE(BM_Plant, step/reduced/LSS, "reduced", Phase::LSS, Integrator::Default, 1);
BENCHMARK_CAPTURE(BM_Plant, step/reduced_rk4/DS, "reduced", Phase::DS, Integrator::RK4, 1);
BENCHMARK_CAPTURE(BM_Plant, step/reduced_rk4/LSS, "reduced", Phase::LSS, Integrator::RK4, 1);
BENCHMARK_CAPTURE(BM_Plant, step/contact/DS, "contact", Phase::DS, Integrator::Default, 1);
BENCHMARK_CAPTURE(BM_Plant, step/mujoco/DS, "mujoco", Phase::DS, Integrator::Default, 1);
BENCHMARK_CAPTURE(BM_Plant, second/reduced/DS, "reduced", Phase::DS, Integrator::Default, 1000)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Plant, second/reduced/LSS, "reduced", Phase::LSS, Integrator::Default, 1000)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_Plant, second/contact/DS, "contact", Phase::DS, Integrator::Default, 1000)
    ->Unit(benchmark::kMillisecond);

BENCHMARK_CAPTURE(BM_Plant, second/mujoco/DS, "mujoco", Phase::DS, Integrator::Default, 1000)
    ->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
