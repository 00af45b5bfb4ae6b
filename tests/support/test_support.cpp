#include "test_support.hpp"

#include <sys/wait.h>

#include <cstdlib>

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <fstream>
#include <sstream>
#include <iterator>
#include <cmath>
#include <numbers>
#include <unistd.h>

#include "synthreg/error.hpp"

namespace synthreg::test {

TempDir::TempDir(const std::string& tag) {
  static std::atomic<int> counter{0};
  path_ = std::filesystem::temp_directory_path() /
          ("synthreg_" + tag + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
  std::filesystem::remove_all(path_);
  std::filesystem::create_directories(path_);
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

std::string base64(const Bytes& data) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (std::size_t i = 0; i < data.size(); i += 3) {
    std::uint32_t v = static_cast<std::uint32_t>(data[i]) << 16;
    if (i + 1 < data.size()) v |= static_cast<std::uint32_t>(data[i + 1]) << 8;
    if (i + 2 < data.size()) v |= data[i + 2];
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += i + 1 < data.size() ? kAlphabet[(v >> 6) & 63] : '=';
    out += i + 2 < data.size() ? kAlphabet[v & 63] : '=';
  }
  return out;
}

Bytes read_bytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return Bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::string without_runtime(const std::filesystem::path& estimates_csv) {
  std::stringstream in(read_text(estimates_csv)), out;
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#' || line.rfind("id,", 0) == 0) {
      out << line << "\n";
      continue;
    }
    const std::size_t a = line.find(','), b = line.find(',', a + 1), c = line.find(',', b + 1);
    out << line.substr(0, b) << line.substr(c) << "\n";
  }
  return out.str();
}

int run_status(const std::string& command_line) {
  const int status = std::system(command_line.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

RunResult run_command(const std::string& command_line, const std::filesystem::path& log) {
  RunResult r;
  std::string cmd = command_line;  // appended piecewise: GCC 12's -Wrestrict misfires on operator+ chains (bug 105329)
  cmd += " > ";
  cmd += log.string();
  cmd += " 2>&1";
  r.code = run_status(cmd);
  r.out = read_text(log);
  return r;
}

std::vector<std::string> files_under(const std::filesystem::path& root) {
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::recursive_directory_iterator(root))
    if (e.is_regular_file()) out.push_back(std::filesystem::relative(e.path(), root).string());
  std::sort(out.begin(), out.end());
  return out;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

void write_text(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

void expect_load_error(const std::filesystem::path& path, const std::string& fragment, const LoadOptions& options) {
  SCOPED_TRACE(path.string());
  try {
    (void)load_scene(path, options);
    ADD_FAILURE() << "loaded without an error";
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(path.string()), std::string::npos) << message;
    EXPECT_NE(message.find(fragment), std::string::npos) << "expected '" << fragment << "' in: " << message;
  }
}

bool has_warning(const Scene& scene, const std::string& fragment) {
  return std::any_of(scene.warnings.begin(), scene.warnings.end(),
                     [&](const std::string& w) { return w.find(fragment) != std::string::npos; });
}

Scene make_plane_scene(double z, double half) {
  Scene scene;
  Mesh mesh;
  mesh.name = "plane";
  const auto h = static_cast<float>(half);
  const auto zf = static_cast<float>(z);
  mesh.positions = {{-h, -h, zf}, {h, -h, zf}, {h, h, zf}, {-h, h, zf}};
  mesh.uv0 = {{0.f, 0.f}, {1.f, 0.f}, {1.f, 1.f}, {0.f, 1.f}};
  mesh.indices = {0, 2, 1, 0, 3, 2};
  mesh.instance_id = 1;
  scene.meshes.push_back(std::move(mesh));
  scene.instance_names.push_back("plane");
  return scene;
}

Scene make_sphere_scene(const Vec3d& c, double r, int rings, int segments) {
  Scene scene;
  Mesh mesh;
  mesh.name = "sphere";
  for (int i = 0; i <= rings; ++i) {
    const double theta = std::numbers::pi * i / rings;
    for (int j = 0; j <= segments; ++j) {
      const double phi = 2.0 * std::numbers::pi * j / segments;
      const Vec3d n(std::sin(theta) * std::cos(phi), std::cos(theta), std::sin(theta) * std::sin(phi));
      mesh.positions.push_back((c + r * n).cast<float>());
      mesh.normals.push_back(n.cast<float>());
    }
  }
  const auto row = static_cast<std::uint32_t>(segments + 1);
  for (std::uint32_t i = 0; i < static_cast<std::uint32_t>(rings); ++i) {
    for (std::uint32_t j = 0; j < static_cast<std::uint32_t>(segments); ++j) {
      const std::uint32_t a = i * row + j, b = a + row;
      mesh.indices.insert(mesh.indices.end(), {a, a + 1, b, a + 1, b + 1, b});  // CCW seen from outside
    }
  }
  mesh.instance_id = 1;
  scene.meshes.push_back(std::move(mesh));
  scene.instance_names.push_back("sphere");
  return scene;
}

std::vector<CsvRow> read_csv(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::vector<CsvRow> rows;
  std::vector<std::string> header;
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) cells.push_back(c);
    if (line.back() == ',') cells.emplace_back();
    if (header.empty()) {
      header = cells;
      continue;
    }
    CsvRow row;
    for (std::size_t k = 0; k < header.size() && k < cells.size(); ++k) row[header[k]] = cells[k];
    rows.push_back(std::move(row));
  }
  return rows;
}

}  // namespace synthreg::test
