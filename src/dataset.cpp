#include "synthreg/dataset.hpp"

#include <cmath>
#include <fstream>

#include "synthreg/error.hpp"
#include "synthreg/image_io.hpp"
#include "synthreg/scan_ply.hpp"

namespace synthreg {

namespace fs = std::filesystem;

namespace {

const nlohmann::json& field(const nlohmann::json& object, const char* name, const std::string& where) {
  if (!object.is_object() || !object.contains(name)) throw Error(where + ": missing field '" + name + "'");
  return object.at(name);
}

double number(const nlohmann::json& object, const char* name, const std::string& where) {
  const nlohmann::json& value = field(object, name, where);
  if (!value.is_number() || !std::isfinite(value.get<double>()))
    throw Error(where + ": field '" + name + "' is not a finite number");
  return value.get<double>();
}

// A pixel count: a whole number that fits an int (the range is PinholeIntrinsics::validate's).
int whole_number(const nlohmann::json& object, const char* name, const std::string& where) {
  const double value = number(object, name, where);
  if (value != std::floor(value) || std::fabs(value) > 1e9) throw Error(where + ": field '" + name + "' is not a whole number");
  return static_cast<int>(value);
}

// An optional string field: absent is "", anything but a string is an error.
std::string optional_string(const nlohmann::json& object, const char* name, const std::string& where) {
  if (!object.contains(name)) return {};
  const nlohmann::json& value = object.at(name);
  if (!value.is_string()) throw Error(where + ": field '" + name + "' is not a string");
  return value.get<std::string>();
}

// A view's 4×4 pose, row-major: 16 finite numbers forming a rigid transform (RᵀR = I to 1e-6, det R > 0).
Mat4d pose(const nlohmann::json& view, const char* name, const std::string& where) {
  const nlohmann::json& values = field(view, name, where);
  if (!values.is_array() || values.size() != 16)
    throw Error(where + ": field '" + name + "' is not 16 numbers" +
                (values.is_array() ? " (it has " + std::to_string(values.size()) + ")" : ""));
  Mat4d T;
  for (std::size_t e = 0; e < 16; ++e) {
    if (!values[e].is_number() || !std::isfinite(values[e].get<double>()))
      throw Error(where + ": " + name + "[" + std::to_string(e) + "] is not a finite number");
    T(static_cast<int>(e / 4), static_cast<int>(e % 4)) = values[e].get<double>();
  }
  const Mat3d R = T.topLeftCorner<3, 3>();
  if ((R.transpose() * R - Mat3d::Identity()).norm() > 1e-6 || R.determinant() < 0 ||
      T.row(3) != Eigen::RowVector4d(0, 0, 0, 1))
    throw Error(where + ": " + name + " is not a rigid transform");
  return T;
}

fs::path optional_file(const fs::path& root, const nlohmann::json& view, const char* name) {
  if (!view.contains(name) || !view.at(name).is_string()) return {};
  return root / view.at(name).get<std::string>();
}

}  // namespace

nlohmann::json intrinsics_to_json(const PinholeIntrinsics& k) {
  nlohmann::json j = {{"width", k.width}, {"height", k.height}, {"fx", k.fx}, {"fy", k.fy}, {"cx", k.cx}, {"cy", k.cy}};
  if (k.distortion.is_none()) return j;
  const std::span<const double> c = k.distortion.coefficients();
  j["distortion"] = {{"model", k.distortion.name()}, {"coefficients", std::vector<double>(c.begin(), c.end())}};
  j["camera_matrix"] = {{k.fx, 0.0, k.cx}, {0.0, k.fy, k.cy}, {0.0, 0.0, 1.0}};
  return j;
}

PinholeIntrinsics intrinsics_from_json(const nlohmann::json& k, const std::string& where) {
  PinholeIntrinsics out;
  out.width = whole_number(k, "width", where);
  out.height = whole_number(k, "height", where);
  out.fx = number(k, "fx", where);
  out.fy = number(k, "fy", where);
  out.cx = number(k, "cx", where);
  out.cy = number(k, "cy", where);
  if (k.contains("distortion")) {
    const std::string dw = where + ": distortion";
    const nlohmann::json& d = k.at("distortion");
    const std::string model = optional_string(d, "model", dw);
    const nlohmann::json& c = field(d, "coefficients", dw);
    if (!c.is_array()) throw Error(dw + ": field 'coefficients' is not an array");
    std::vector<double> coefficients;
    for (std::size_t i = 0; i < c.size(); ++i) {
      if (!c[i].is_number() || !std::isfinite(c[i].get<double>()))
        throw Error(dw + ": coefficients[" + std::to_string(i) + "] is not a finite number");
      coefficients.push_back(c[i].get<double>());
    }
    out.distortion = LensDistortion::from_name(model, coefficients, dw);
  }
  if (k.contains("camera_matrix")) {
    const nlohmann::json expected = {{out.fx, 0.0, out.cx}, {0.0, out.fy, out.cy}, {0.0, 0.0, 1.0}};
    if (k.at("camera_matrix") != expected) throw Error(where + ": field 'camera_matrix' is not [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]");
  }
  out.validate(where);
  return out;
}

const DatasetView& Dataset::view(std::size_t index) const {
  if (index >= views.size())
    throw Error((root / "dataset.json").string() + ": view " + std::to_string(index) + " does not exist (" +
                std::to_string(views.size()) + " views)");
  return views[index];
}

Mat4d Dataset::T_target_source(std::size_t source, std::size_t target) const {
  return rigid_inverse(view(target).T_world_camera) * view(source).T_world_camera;
}

Dataset open_dataset(const fs::path& dir) {
  Dataset d;
  d.root = dir;
  const fs::path file = dir / "dataset.json";
  const std::string where = file.string();
  std::ifstream in(file);
  if (!in) throw Error(where + ": cannot open (not a synthgen dataset?)");
  try {
    d.manifest = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw Error(where + ": not valid JSON: " + e.what());
  }
  const nlohmann::json& m = d.manifest;
  if (!m.is_object() || !m.contains("format") || m.at("format") != "synthreg-dataset")
    throw Error(where + ": field 'format' is not \"synthreg-dataset\"");
  const double version = number(m, "format_version", where);
  if (version != 1.0 && version != 2.0)
    throw Error(where + ": field 'format_version': only versions 1 and 2 are known (this build reads up to " +
                std::to_string(kDatasetFormatVersionMax) + ")");
  if (m.contains("output")) {
    const nlohmann::json& output = m.at("output");
    if (output != "scan") throw Error(where + ": field 'output' is " + output.dump() + ", expected \"scan\" (or absent for images)");
    d.output = DatasetOutput::scan;
  }
  if (m.contains("sensor") && m.at("sensor").is_object()) d.sensor = optional_string(m.at("sensor"), "model", where + ": sensor");
  if (m.contains("scene") && m.at("scene").is_object()) d.scene_sha256 = optional_string(m.at("scene"), "sha256", where + ": scene");

  if (!d.is_scan()) {
    d.intrinsics = intrinsics_from_json(field(m, "intrinsics", where), where + ": intrinsics");
    if (m.contains("depth_png")) d.depth_scale = number(m.at("depth_png"), "scale", where + ": depth_png");
    if (!(d.depth_scale > 0)) throw Error(where + ": depth_png.scale must be positive");
  }

  const nlohmann::json& views = field(m, "views", where);
  if (!views.is_array()) throw Error(where + ": field 'views' is not an array");
  // Images: camera-to-world; scans: sensor-to-world. Either is the frame of the view's points.
  const char* pose_field = d.is_scan() ? "T_world_sensor" : "T_world_camera";
  for (std::size_t i = 0; i < views.size(); ++i) {
    const nlohmann::json& v = views[i];
    const std::string vw = where + ": views[" + std::to_string(i) + "]";
    DatasetView view;
    view.index = i;
    if (number(v, "index", vw) != static_cast<double>(i)) throw Error(vw + ": field 'index' is not " + std::to_string(i));
    view.T_world_camera = pose(v, pose_field, vw);
    view.sensor = d.sensor;
    if (v.contains("sensor")) {
      if (!v.at("sensor").is_string() || v.at("sensor").get<std::string>().empty())
        throw Error(vw + ": field 'sensor' is not a model name");
      view.sensor = v.at("sensor").get<std::string>();
    }
    if (d.is_scan()) {
      const nlohmann::json& scan = field(v, "scan", vw);
      if (!scan.is_string() || scan.get<std::string>().empty()) throw Error(vw + ": field 'scan' is not a file name");
      view.scan = dir / scan.get<std::string>();
    } else {
      view.rgb = optional_file(dir, v, "rgb");
      view.depth = optional_file(dir, v, "depth");
      view.gt_depth = optional_file(dir, v, "gt_depth");
      view.gt_range = optional_file(dir, v, "gt_range");
      view.gt_normal = optional_file(dir, v, "gt_normal");
      view.gt_instance = optional_file(dir, v, "gt_instance");
      view.cloud = optional_file(dir, v, "cloud");
    }
    d.views.push_back(std::move(view));
  }
  return d;
}

std::vector<Problem> read_dataset_problems(const Dataset& dataset) {
  const fs::path file = dataset.root / "problems.csv";
  if (!fs::exists(file)) return {};
  std::vector<Problem> problems = read_problems_csv(file);
  for (const Problem& p : problems)
    if (p.source >= dataset.views.size() || p.target >= dataset.views.size())
      throw Error(file.string() + ": problem " + std::to_string(p.id) + " names a view that does not exist (" +
                  std::to_string(dataset.views.size()) + " views)");
  return problems;
}

std::vector<float> read_depth_image(const fs::path& path, int width, int height, double png_scale) {
  std::vector<float> depth;
  int w = 0, h = 0, c = 0;
  std::string ext = path.extension().string();
  if (ext == ".exr") {
    ImageData<float> image = read_image_float(path);
    w = image.width, h = image.height, c = image.channels;
    depth = std::move(image.pixels);
  } else {
    ImageData<std::uint16_t> image = read_image_u16(path);
    w = image.width, h = image.height, c = image.channels;
    depth.resize(image.pixels.size());
    for (std::size_t i = 0; i < depth.size(); ++i)
      depth[i] = static_cast<float>(static_cast<double>(image.pixels[i]) / png_scale);
  }
  if (w != width || h != height || c != 1)
    throw Error(path.string() + ": depth image is " + std::to_string(w) + "x" + std::to_string(h) + "x" +
                std::to_string(c) + ", expected " + std::to_string(width) + "x" + std::to_string(height) + "x1");
  for (float& z : depth)
    if (!std::isfinite(z) || z < 0) z = 0;  // no measurement
  return depth;
}

std::vector<float> read_measured_depth(const Dataset& dataset, std::size_t view) {
  const DatasetView& v = dataset.view(view);
  if (v.depth.empty()) throw Error((dataset.root / "dataset.json").string() + ": view " + std::to_string(view) + " has no depth image");
  return read_depth_image(v.depth, dataset.intrinsics.width, dataset.intrinsics.height, dataset.depth_scale);
}

std::vector<float> read_exact_depth(const Dataset& dataset, std::size_t view) {
  const DatasetView& v = dataset.view(view);
  if (v.gt_depth.empty()) throw Error((dataset.root / "dataset.json").string() + ": view " + std::to_string(view) + " has no exact depth");
  return read_depth_image(v.gt_depth, dataset.intrinsics.width, dataset.intrinsics.height, 1.0);
}

std::vector<Vec3d> read_exact_scan_points(const Dataset& dataset, std::size_t view) {
  const DatasetView& v = dataset.view(view);
  if (v.scan.empty()) throw Error((dataset.root / "dataset.json").string() + ": view " + std::to_string(view) + " has no scan");
  const Scan scan = read_scan_ply(v.scan);
  std::vector<Vec3d> points;
  points.reserve(scan.points.size());
  for (std::size_t i = 0; i < scan.points.size(); ++i) {
    const ScanPoint& p = scan.points[i];
    // No return (range 0), no exact surface on the beam axis (range_gt 0) or a broken record.
    if (!(std::isfinite(p.range) && p.range > 0.f && std::isfinite(p.range_gt) && p.range_gt > 0.f && p.point.allFinite()))
      continue;
    points.push_back(scan.exact_point(i));
  }
  return points;
}

std::vector<std::uint8_t> read_color(const Dataset& dataset, std::size_t view) {
  const DatasetView& v = dataset.view(view);
  if (v.rgb.empty()) throw Error((dataset.root / "dataset.json").string() + ": view " + std::to_string(view) + " has no colour image");
  ImageData<std::uint8_t> image = read_image_u8(v.rgb);
  if (image.width != dataset.intrinsics.width || image.height != dataset.intrinsics.height || image.channels < 3)
    throw Error(v.rgb.string() + ": colour image does not match the intrinsics' size or has fewer than 3 channels");
  if (image.channels == 3) return std::move(image.pixels);
  std::vector<std::uint8_t> rgb(image.pixels.size() / static_cast<std::size_t>(image.channels) * 3);
  for (std::size_t i = 0, n = rgb.size() / 3; i < n; ++i)
    for (std::size_t c = 0; c < 3; ++c) rgb[3 * i + c] = image.pixels[i * static_cast<std::size_t>(image.channels) + c];
  return rgb;
}

}  // namespace synthreg
