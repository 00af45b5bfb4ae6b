// Ray casting throughput, 640x480 x 8 views of a ring rig, in Mrays/s:
//   depth_only  — raw Embree ceiling: coherent 16-wide packets, float hit distance only
//   full        — synthgen's render path: packets + every Frame buffer (double re-intersection,
//                 normals, uv, texture, shading)
//   single      — the same full buffers through rtcIntersect1, the reference path
//   pbr         — full with --shading pbr: the glTF BRDF and an occlusion ray per light and
//                 pixel (rtcOccluded16 over the primary packets' 4x4 blocks)
// Scenes: the bundled room and assimp's 2CylinderEngine (assimp-testmodels), or any file in
// $SYNTHREG_BENCH_SCENES (colon-separated). Run: build/bench/bench_render --benchmark_counters_tabular=true
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <sstream>

#include "synthreg/generator/rig.hpp"
#include "synthreg/raycaster.hpp"

using namespace synthreg;

namespace {

struct Fixture {
  Scene scene;
  std::unique_ptr<RayCaster> caster;
  std::vector<Mat4d> poses;
};

const PinholeIntrinsics kVga{640, 480, 525.0, 525.0, 319.5, 239.5};

Fixture* load(const std::filesystem::path& path) {
  static std::map<std::string, std::unique_ptr<Fixture>> cache;
  auto& slot = cache[path.string()];
  if (!slot) {
    slot = std::make_unique<Fixture>();
    slot->scene = load_scene(path);
    slot->caster = std::make_unique<RayCaster>(slot->scene, 0);
    RigSpec spec;
    spec.views = 8;
    slot->poses = make_rig(spec, *slot->caster, kVga, 0).T_world_camera;
  }
  return slot.get();
}

enum class Mode { kDepthOnly, kFull, kSingle, kPbr };

void run(benchmark::State& state, std::filesystem::path path, Mode mode) {
  Fixture* f = nullptr;
  try {
    f = load(path);
  } catch (const std::exception& e) {
    state.SkipWithError(e.what());
    return;
  }
  RenderOptions options;
  options.path = mode == Mode::kSingle ? RayPath::kSingle : RayPath::kPacket16;
  if (mode == Mode::kPbr) options.shading = Shading::kPbr;
  std::vector<float> depth;
  Frame frame;  // reused across views, as synthgen does
  std::size_t hits = 0;
  for (auto _ : state) {
    for (const Mat4d& pose : f->poses) {
      if (mode == Mode::kDepthOnly) {
        f->caster->render_depth_only(kVga, pose, depth);
        benchmark::DoNotOptimize(depth.data());
      } else {
        f->caster->render(kVga, pose, options, frame);
        benchmark::DoNotOptimize(frame.depth.data());
        hits += frame.depth[frame.size() / 2] > 0.f;
      }
    }
  }
  const double rays = static_cast<double>(kVga.pixel_count() * f->poses.size());
  state.counters["Mrays/s"] = benchmark::Counter(rays * 1e-6, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["triangles"] = static_cast<double>(f->scene.triangle_count());
  benchmark::DoNotOptimize(hits);
}

std::vector<std::filesystem::path> scenes() {
  if (const char* env = std::getenv("SYNTHREG_BENCH_SCENES")) {
    std::vector<std::filesystem::path> out;
    std::stringstream ss(env);
    for (std::string p; std::getline(ss, p, ':');) out.emplace_back(p);
    return out;
  }
  return {std::filesystem::path(SYNTHREG_BUILD_SCENE_DIR) / "room.gltf",
          "/usr/share/assimp/models/glTF2/2CylinderEngine-glTF-Binary/2CylinderEngine.glb"};
}

const bool registered = [] {
  for (const auto& path : scenes()) {
    const std::string name = path.stem().string();
    for (const auto& [label, mode] : {std::pair{"depth_only", Mode::kDepthOnly}, {"full", Mode::kFull}, {"single", Mode::kSingle}, {"pbr", Mode::kPbr}})
      benchmark::RegisterBenchmark(("render/" + name + "/" + label).c_str(), run, path, mode)
          ->Unit(benchmark::kMillisecond)
          ->UseRealTime()
          ->MinTime(2.0);
  }
  return true;
}();

}  // namespace

BENCHMARK_MAIN();
