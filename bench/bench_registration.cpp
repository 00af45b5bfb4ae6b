// Registration runtime: icp_p2p, icp_p2l, gicp and color_icp at 50k and 300k points, 1 and 2
// threads, on the analytic corner scene (tests/test_reg_shapes.hpp) with source and target
// sampled independently (different jitter), a 2° / 2 cm start, max distance 0.05 m and exactly 30
// iterations (tolerances 0). GICP covariances come from the normals before timing (Open3D does the
// same from the PLY's normals; the python side sets them before timing as well). The target
// KD-tree and colored ICP's gradients are built inside align(), as Open3D does.
//
//   bench_registration --write-clouds DIR   writes DIR/{50000,300000}_{source,target}.ply + init.txt
//   bench_registration [benchmark flags]    runs the benchmarks
// bench/open3d_registration.py does both and runs Open3D on the same files.
#include <benchmark/benchmark.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include "synthreg/ply.hpp"
#include "synthreg/registration/preprocess.hpp"
#include "synthreg/registration/registration.hpp"
#include "synthreg/registration/solver.hpp"
#include "test_reg_shapes.hpp"

using namespace synthreg;
using namespace synthreg::reg;

namespace {

/// Spacing that gives about n points in corner_scene.
double spacing_for(std::size_t n) { return 0.02 * std::sqrt(7260.0 / static_cast<double>(n)); }

const Mat4d& T_gt() {
  static const Mat4d T = test_shapes::pose(20.0, Vec3d(0.3, -1.0, 0.4), Vec3d(0.3, -0.2, 0.5));
  return T;
}

Mat4d guess(const Cloud& target) {
  const Mat4d C = test_shapes::translation(centroid(target.points));
  return C * test_shapes::pose(2.0, Vec3d(1, 2, 3), Vec3d(0.02, -0.01, 0.01)) * C.inverse() * T_gt();
}

/// Float-rounded like the PLY files, so both sides see identical clouds.
Cloud rounded(const Cloud& c) {
  Cloud r = c;
  for (auto& p : r.points) p = p.cast<float>().cast<double>();
  for (auto& n : r.normals) n = n.cast<float>().cast<double>();
  return r;
}

struct Pair {
  Cloud source, target;
  Mat4d T_guess;
};

const Pair& pair(std::size_t n) {
  static std::map<std::size_t, Pair> cache;
  auto it = cache.find(n);
  if (it != cache.end()) return it->second;
  Pair p;
  p.target = rounded(test_shapes::corner_scene(spacing_for(n), 1));
  p.source = rounded(transformed(test_shapes::corner_scene(spacing_for(n), 2), T_gt().inverse()));
  covariances_from_normals(p.target, 1e-3);
  covariances_from_normals(p.source, 1e-3);
  p.T_guess = guess(p.target);
  return cache.emplace(n, std::move(p)).first->second;
}

void write_clouds(const std::filesystem::path& dir) {
  std::filesystem::create_directories(dir);
  for (std::size_t n : {50000u, 300000u}) {
    const Pair& p = pair(n);
    for (const auto& [name, c] : {std::pair<const char*, const Cloud*>{"source", &p.source}, {"target", &p.target}}) {
      PointCloud ply;
      for (std::size_t i = 0; i < c->size(); ++i) {
        ply.points.push_back(c->points[i].cast<float>());
        ply.normals.push_back(c->normals[i].cast<float>());
        const Vec3f col = c->colors[i] * 255.0f;
        ply.colors.push_back({static_cast<std::uint8_t>(std::lround(col.x())),
                              static_cast<std::uint8_t>(std::lround(col.y())),
                              static_cast<std::uint8_t>(std::lround(col.z()))});
      }
      write_ply(dir / (std::to_string(n) + "_" + name + ".ply"), ply);
    }
    std::ofstream f(dir / (std::to_string(n) + "_init.txt"));
    f.precision(17);
    for (int r = 0; r < 4; ++r)
      f << p.T_guess(r, 0) << " " << p.T_guess(r, 1) << " " << p.T_guess(r, 2) << " " << p.T_guess(r, 3) << "\n";
  }
}

void BM_Registration(benchmark::State& state, const std::string& method) {
  const auto n = static_cast<std::size_t>(state.range(0));
  const int threads = static_cast<int>(state.range(1));
  const Pair& p = pair(n);
  // One fixed gate, no coarse-to-fine schedule: the same work as Open3D's single-stage ICP.
  const auto reg = make_registration(method, {{"max_correspondence_distance", "0.05"},
                                              {"coarse_correspondence_distance", "0"},
                                              {"max_iterations", "30"},
                                              {"translation_tolerance", "0"},
                                              {"rotation_tolerance", "0"},
                                              {"threads", std::to_string(threads)}});
  RegistrationResult r;
  for (auto _ : state) {
    r = reg->align(p.source, p.target, p.T_guess);
    benchmark::DoNotOptimize(r);
  }
  if (r.status != Status::ok) state.SkipWithError(r.reason.c_str());
  state.counters["points"] = static_cast<double>(p.source.size());
  state.counters["iterations"] = r.iterations;
  state.counters["fitness"] = r.fitness;
}

void register_all() {
  for (const char* m : {"icp_p2p", "icp_p2l", "gicp", "color_icp"})
    benchmark::RegisterBenchmark((std::string("BM_Registration/") + m).c_str(), BM_Registration, std::string(m))
        ->ArgsProduct({{50000, 300000}, {1, 2}})
        ->ArgNames({"n", "threads"})
        ->Unit(benchmark::kMillisecond)
        ->UseRealTime()
        ->MinTime(0.5);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc == 3 && std::strcmp(argv[1], "--write-clouds") == 0) {
    write_clouds(argv[2]);
    return 0;
  }
  register_all();
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
