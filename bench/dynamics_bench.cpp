// Model steps per second of the rigid-body truth model (no LCM): the ceiling for attsim-dynamics
// and for the in-process runner. Run: build/bench/dynamics_bench
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "dynamics/rigid_body_model.hpp"

namespace {

using attsim::Quaternion;
using attsim::Vec3;
namespace dyn = attsim::dynamics;

dyn::Params benchParams(int wheels, bool gravity_gradient) {
  dyn::Params p;  // DESIGN.md default body, with products of inertia
  p.disturbances.gravity_gradient = gravity_gradient;
  const double c = 1.0 / std::sqrt(3.0);
  const Vec3 pyramid[4] = {Vec3(c, c, c), Vec3(-c, c, c), Vec3(-c, -c, c), Vec3(c, -c, c)};
  for (int k = 0; k < wheels; ++k) {
    dyn::ReactionWheelParams w;
    w.axis_b = pyramid[k];
    w.viscous_friction = 1e-6;
    p.wheels.push_back(w);
  }
  return p;
}

void runSteps(benchmark::State& state, int wheels, bool gravity_gradient) {
  dyn::RigidBodyModel model(benchParams(wheels, gravity_gradient));
  model.setInitialConditions(Quaternion::fromAxisAngle(Vec3(1, 2, 3), 0.5),
                             Vec3(0.01, -0.02, 0.005),
                             std::vector<double>(static_cast<std::size_t>(wheels), 10.0));
  if (wheels > 0) model.setCommand({Vec3::Zero(), std::vector<double>(wheels, 1e-3)});
  for (auto _ : state) {  // NOLINT(clang-analyzer-deadcode.DeadStores): the library idiom
    model.step();
    benchmark::DoNotOptimize(model.state().omega_b);
  }
  state.SetItemsProcessed(state.iterations());  // items/s = model steps per second
}

void BM_DynamicsStep_NoWheels(benchmark::State& s) {
  runSteps(s, 0, false);
}
void BM_DynamicsStep_FourWheels(benchmark::State& s) {
  runSteps(s, 4, false);
}
void BM_DynamicsStep_FourWheelsGravityGradient(benchmark::State& s) {
  runSteps(s, 4, true);
}

// One truth snapshot (what the adapter does at the publish rate).
void BM_DynamicsTruth_FourWheelsGravityGradient(benchmark::State& state) {
  dyn::RigidBodyModel model(benchParams(4, true));
  for (auto _ : state) {  // NOLINT(clang-analyzer-deadcode.DeadStores): the library idiom
    benchmark::DoNotOptimize(model.truth());
  }
  state.SetItemsProcessed(state.iterations());
}

}  // namespace

BENCHMARK(BM_DynamicsStep_NoWheels);
BENCHMARK(BM_DynamicsStep_FourWheels);
BENCHMARK(BM_DynamicsStep_FourWheelsGravityGradient);
BENCHMARK(BM_DynamicsTruth_FourWheelsGravityGradient);
BENCHMARK_MAIN();
