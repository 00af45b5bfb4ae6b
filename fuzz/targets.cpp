#include "targets.hpp"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>

#include "synthreg/dataset.hpp"
#include "synthreg/error.hpp"
#include "synthreg/eval/readers.hpp"
#include "synthreg/generator/rig.hpp"
#include "synthreg/pose_io.hpp"
#include "synthreg/ply.hpp"
#include "synthreg/problems_io.hpp"
#include "synthreg/raycaster.hpp"
#include "synthreg/results_io.hpp"
#include "synthreg/scan_ply.hpp"
#include "synthreg/scene.hpp"

namespace synthreg::fuzz {

namespace fs = std::filesystem;

namespace {

// One folder per process, removed at exit: libFuzzer runs one input at a time, so a fixed file
// name per target is enough, and two fuzzers running side by side never share a folder.
class Scratch {
 public:
  Scratch() : dir_(fs::temp_directory_path() / ("synthreg-fuzz-" + std::to_string(::getpid()))) {
    fs::create_directories(dir_);
  }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  Scratch(const Scratch&) = delete;
  Scratch& operator=(const Scratch&) = delete;

  [[nodiscard]] fs::path write(const std::string& name, const std::uint8_t* data, std::size_t size) const {
    const fs::path path = dir_ / name;
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
    if (!out) throw std::runtime_error(path.string() + ": the fuzz harness cannot write its input file");
    return path;
  }
  [[nodiscard]] const fs::path& dir() const { return dir_; }

 private:
  fs::path dir_;
};

const Scratch& scratch() {
  static const Scratch instance;
  return instance;
}

// Runs `parse`; synthreg::Error is the documented rejection, anything else escapes.
template <class F>
int run(F&& parse) {
  try {
    parse();
    return 0;
  } catch (const Error&) {
    return 1;
  }
}

// make_rig needs a ray caster even for the file rig, which never casts a ray: one triangle.
const RayCaster& tiny_caster() {
  static const std::unique_ptr<const Scene> scene = [] {
    auto s = std::make_unique<Scene>();
    Mesh mesh;
    mesh.name = "triangle";
    mesh.positions = {Vec3f(0.f, 0.f, 0.f), Vec3f(1.f, 0.f, 0.f), Vec3f(0.f, 1.f, 0.f)};
    mesh.indices = {0, 1, 2};
    mesh.instance_id = 1;
    s->meshes.push_back(mesh);
    s->instance_names.push_back("triangle");
    return s;
  }();
  static const RayCaster caster(*scene, 1);
  return caster;
}

}  // namespace

int fuzz_dataset_json(const std::uint8_t* data, std::size_t size) {
  const fs::path dir = scratch().dir() / "dataset";
  fs::create_directories(dir);
  (void)scratch().write("dataset/dataset.json", data, size);
  return run([&] {
    const Dataset d = open_dataset(dir);
    for (std::size_t i = 0; i < d.views.size(); ++i) (void)d.T_target_source(i, 0);
  });
}

int fuzz_pose_tum(const std::uint8_t* data, std::size_t size) {
  const fs::path path = scratch().write("poses.txt", data, size);
  return run([&] { (void)read_tum(path); });
}

int fuzz_pose_log(const std::uint8_t* data, std::size_t size) {
  const fs::path path = scratch().write("poses.log", data, size);
  return run([&] { (void)read_log(path); });
}

int fuzz_trajectory(const std::uint8_t* data, std::size_t size) {
  const fs::path path = scratch().write("trajectory.txt", data, size);
  return run([&] { (void)eval::read_trajectory(path, 64); });
}

int fuzz_estimates_csv(const std::uint8_t* data, std::size_t size) {
  const fs::path path = scratch().write("estimates.csv", data, size);
  return run([&] {
    const EstimatesFile file = read_estimates_csv(path);
    if (file.rows.size() != file.lines.size()) throw std::logic_error("estimates.csv: rows and lines differ in length");
  });
}

int fuzz_pairwise_log(const std::uint8_t* data, std::size_t size) {
  const fs::path path = scratch().write("registration.log", data, size);
  return run([&] { (void)eval::read_pairwise_log(path); });
}

int fuzz_fontana_results(const std::uint8_t* data, std::size_t size) {
  const fs::path path = scratch().write("method_result.txt", data, size);
  return run([&] { (void)eval::read_fontana_results(path); });
}

int fuzz_problems_csv(const std::uint8_t* data, std::size_t size) {
  const fs::path path = scratch().write("problems.csv", data, size);
  return run([&] { (void)read_problems_csv(path); });
}

int fuzz_pairs_csv(const std::uint8_t* data, std::size_t size) {
  const fs::path path = scratch().write("pairs.csv", data, size);
  return run([&] { (void)eval::read_pair_overlaps(path); });
}

int fuzz_ply(const std::uint8_t* data, std::size_t size) {
  const fs::path path = scratch().write("cloud.ply", data, size);
  return run([&] { (void)read_ply(path); });
}

int fuzz_scan_ply(const std::uint8_t* data, std::size_t size) {
  const fs::path path = scratch().write("scan.ply", data, size);
  return run([&] { (void)read_scan_ply(path); });
}

int fuzz_rig_file(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  RigSpec spec;
  spec.kind = "file";
  spec.file = scratch().write((data[0] & 1) ? "rig.log" : "rig.txt", data + 1, size - 1);
  PinholeIntrinsics k;
  k.width = 64, k.height = 48, k.fx = k.fy = 50.0, k.cx = 32.0, k.cy = 24.0;
  return run([&] { (void)make_rig(spec, tiny_caster(), k, 1); });
}

int fuzz_scene_gltf(const std::uint8_t* data, std::size_t size) {
  const bool glb = size >= 4 && data[0] == 'g' && data[1] == 'l' && data[2] == 'T' && data[3] == 'F';
  const fs::path path = scratch().write(glb ? "scene.glb" : "scene.gltf", data, size);
  return run([&] { (void)load_scene(path); });
}

int fuzz_scene_ply(const std::uint8_t* data, std::size_t size) {
  const fs::path path = scratch().write("scene.ply", data, size);
  return run([&] { (void)load_scene(path); });
}

int fuzz_scene_obj(const std::uint8_t* data, std::size_t size) {
  const fs::path path = scratch().write("scene.obj", data, size);
  return run([&] { (void)load_scene(path); });
}

const std::vector<Target>& targets() {
  static const std::vector<Target> all = {
      {"dataset_json", fuzz_dataset_json},   {"pose_tum", fuzz_pose_tum},
      {"pose_log", fuzz_pose_log},           {"trajectory", fuzz_trajectory},
      {"estimates_csv", fuzz_estimates_csv}, {"pairwise_log", fuzz_pairwise_log},
      {"fontana_results", fuzz_fontana_results}, {"problems_csv", fuzz_problems_csv},
      {"pairs_csv", fuzz_pairs_csv},         {"ply", fuzz_ply},
      {"scan_ply", fuzz_scan_ply},           {"rig_file", fuzz_rig_file},
      {"scene_gltf", fuzz_scene_gltf},       {"scene_obj", fuzz_scene_obj},
      {"scene_ply", fuzz_scene_ply},
  };
  return all;
}

}  // namespace synthreg::fuzz
