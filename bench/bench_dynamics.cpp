// Placeholder replaced by the Pinocchio comparison benchmark.
#include <benchmark/benchmark.h>

#include "coman/core/coman_models.hpp"
#include "coman/core/planar_dynamics.hpp"

static void BM_MassMatrixSS(benchmark::State& st) {
  auto models = coman::load_coman_models(COMAN_SOURCE_DIR "/config/coman.yaml");
  const auto& m = models->lss.rigid;
  coman::PlanarData d(m);
  coman::VecN q = coman::VecN::Constant(6, 0.2);
  for (auto _ : st) benchmark::DoNotOptimize(coman::mass_matrix(m, d, q).data());
}
BENCHMARK(BM_MassMatrixSS);
BENCHMARK_MAIN();
