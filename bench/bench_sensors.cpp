// Cost of each sensor model relative to `ideal`: 8 ring views at 640x480 of the bundled room,
// render + measure, in one run. Run: build/bench/bench_sensors
#include <benchmark/benchmark.h>

#include <filesystem>
#include <memory>

#include "synthreg/generator/generate.hpp"

using namespace synthreg;

namespace {

struct Fixture {
  Scene scene;
  std::unique_ptr<RayCaster> caster;
  std::vector<Mat4d> poses;
};

const PinholeIntrinsics kVga{640, 480, 525.0, 525.0, 319.5, 239.5};

Fixture& room() {
  static Fixture f = [] {
    Fixture x;
    x.scene = load_scene(std::filesystem::path(SYNTHREG_BUILD_SCENE_DIR) / "room.gltf");
    x.caster = std::make_unique<RayCaster>(x.scene, 0);
    RigSpec spec;
    spec.views = 8;
    x.poses = make_rig(spec, *x.caster, kVga, 0).T_world_camera;
    return x;
  }();
  return f;
}

void run(benchmark::State& state, std::string model, SensorParams params) {
  Fixture& f = room();
  const auto sensor = make_sensor_model(model, params);
  CapturedView view;
  for (auto _ : state)
    for (std::size_t i = 0; i < f.poses.size(); ++i) {
      capture_view(*f.caster, *sensor, kVga, f.poses[i], {}, 0, static_cast<std::uint32_t>(i), view);
      benchmark::DoNotOptimize(view.measured.depth.data());
    }
}

BENCHMARK_CAPTURE(run, ideal, std::string("ideal"), SensorParams{})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(run, kinect_v1, std::string("kinect_v1"), SensorParams{})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(run, kinect_v1_color_from_ir, std::string("kinect_v1"), SensorParams{{"color_from_ir", "1"}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(run, tof_4x4, std::string("tof"), SensorParams{})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(run, tof_4x4_full, std::string("tof"), SensorParams{{"adaptive", "0"}})->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
