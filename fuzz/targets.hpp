#pragma once
// The fuzz targets: one entry function per parser we own (docs/fuzzing.md). The libFuzzer
// programs (fuzz/fuzz_main.cpp) and tests/test_fuzz_regressions.cpp call the same functions, so a
// crash the fuzzer found stays fixed once its input is in fuzz/regressions/<target>/.
//
// Contract of every entry function: the bytes are handed to the parser as the contents of a file
// (written to a per-process temporary folder, since our readers take paths). It returns 0 if the
// parser accepted the input and 1 if it rejected it with synthreg::Error; any other exception
// propagates, and a crash, hang, leak or undefined behaviour is a bug in the parser.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace synthreg::fuzz {

using Entry = int (*)(const std::uint8_t* data, std::size_t size);

struct Target {
  const char* name;  ///< also the folder name under fuzz/corpus/ and fuzz/regressions/
  Entry entry;
};

int fuzz_dataset_json(const std::uint8_t* data, std::size_t size);     ///< open_dataset: DIR/dataset.json
int fuzz_pose_tum(const std::uint8_t* data, std::size_t size);         ///< read_tum
int fuzz_pose_log(const std::uint8_t* data, std::size_t size);         ///< read_log (Redwood trajectory)
int fuzz_trajectory(const std::uint8_t* data, std::size_t size);       ///< eval::read_trajectory: TUM / KITTI
int fuzz_estimates_csv(const std::uint8_t* data, std::size_t size);    ///< read_estimates_csv
int fuzz_pairwise_log(const std::uint8_t* data, std::size_t size);     ///< eval::read_pairwise_log (3DMatch)
int fuzz_fontana_results(const std::uint8_t* data, std::size_t size);  ///< eval::read_fontana_results
int fuzz_problems_csv(const std::uint8_t* data, std::size_t size);     ///< read_problems_csv
int fuzz_pairs_csv(const std::uint8_t* data, std::size_t size);        ///< eval::read_pair_overlaps
int fuzz_ply(const std::uint8_t* data, std::size_t size);              ///< read_ply
int fuzz_scan_ply(const std::uint8_t* data, std::size_t size);         ///< read_scan_ply
/// make_rig with kind "file": the first byte's low bit picks the extension (.log or TUM .txt).
int fuzz_rig_file(const std::uint8_t* data, std::size_t size);
/// load_scene of a .glb (input starts with the GLB magic "glTF") or .gltf: our checks, tinygltf, Scene::validate.
int fuzz_scene_gltf(const std::uint8_t* data, std::size_t size);
/// load_scene of an .obj: assimp, then our conversion and Scene::validate.
int fuzz_scene_obj(const std::uint8_t* data, std::size_t size);
int fuzz_scene_ply(const std::uint8_t* data, std::size_t size);        ///< load_scene: .ply meshes (src/scene_ply.cpp)

/// Every target, in the order scripts/fuzz runs them.
[[nodiscard]] const std::vector<Target>& targets();

}  // namespace synthreg::fuzz
