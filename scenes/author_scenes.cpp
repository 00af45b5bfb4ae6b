// synthreg_author_scenes: writes the bundled scenes (room, tabletop, street) as glTF 2.0.
//
//   synthreg_author_scenes <output-dir> [--only <scene>] [--expect <file>...]
//
// Output is byte-identical on every run. With --expect, the program fails unless the files
// it wrote are exactly the listed ones, so the build's list of outputs cannot drift from
// what the program writes. A summary (nodes, meshes, triangles per scene) goes to stdout.
#include <algorithm>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <functional>
#include <set>
#include <string>
#include <vector>

#include "scenes.hpp"

namespace {

int usage() {
  std::fprintf(stderr, "usage: synthreg_author_scenes <output-dir> [--only room|tabletop|street] [--expect <file>...]\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    return usage();
  }
  const std::filesystem::path out_dir = argv[1];
  std::string only;
  std::vector<std::string> expected;
  bool expect_given = false;
  for (int i = 2; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--only" && i + 1 < argc) {
      only = argv[++i];
    } else if (arg == "--expect") {
      expect_given = true;
      for (++i; i < argc; ++i) {
        expected.emplace_back(argv[i]);
      }
    } else {
      return usage();
    }
  }

  const std::vector<std::pair<std::string, std::function<author::Document()>>> scenes{
      {"room", author::author_room}, {"tabletop", author::author_tabletop}, {"street", author::author_street}};
  if (!only.empty() && std::none_of(scenes.begin(), scenes.end(), [&](const auto& s) { return s.first == only; })) {
    return usage();
  }
  try {
    std::filesystem::create_directories(out_dir);
    std::vector<std::string> written;
    for (const auto& [name, build] : scenes) {
      if (!only.empty() && only != name) {
        continue;
      }
      const author::Document doc = build();
      const std::vector<std::string> files = doc.write(out_dir);
      written.insert(written.end(), files.begin(), files.end());
      const author::SceneStats s = doc.stats();
      std::printf("%-9s %3zu nodes (%3zu with a mesh), %3zu meshes, %7zu triangles (%zu stored), %zu files\n",
                  name.c_str(), s.nodes, s.mesh_nodes, s.meshes, s.triangles, s.unique_triangles, files.size());
    }
    if (expect_given) {
      const std::set<std::string> want(expected.begin(), expected.end()), got(written.begin(), written.end());
      if (want != got) {
        for (const std::string& f : got) {
          if (want.count(f) == 0) {
            std::fprintf(stderr, "synthreg_author_scenes: error: wrote %s, which the build does not list\n", f.c_str());
          }
        }
        for (const std::string& f : want) {
          if (got.count(f) == 0) {
            std::fprintf(stderr, "synthreg_author_scenes: error: the build expects %s, which was not written\n",
                         f.c_str());
          }
        }
        return 1;
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "synthreg_author_scenes: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
