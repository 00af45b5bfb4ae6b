// synthgen: mesh scene -> dataset with exact ground truth (docs/dataset_format.md).
#include <CLI/CLI.hpp>
#include <unistd.h>

#include <charconv>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <optional>

#include "synthreg/cli_numbers.hpp"
#include "synthreg/allocator.hpp"
#include "synthreg/error.hpp"
#include "synthreg/generator/generate.hpp"
#include "synthreg/generator/shard.hpp"
#include "synthreg/interrupt.hpp"
#include "synthreg/shard.hpp"

namespace {


// The recorded command line omits the output folder and the thread count: neither changes the
// dataset's content, and leaving them in would make identical datasets differ by their manifest.
// The shard options are left out altogether, so a merged dataset records the command of the
// one-machine run it equals (docs/cluster.md).
std::vector<std::string> recorded_command_line(int argc, char** argv) {
  std::vector<std::string> out{"synthgen"};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--shard" || a == "--shard-count") {
      ++i;
      continue;
    }
    if (a.rfind("--shard=", 0) == 0 || a.rfind("--shard-count=", 0) == 0) continue;
    for (const char* flag : {"-o", "--output", "--threads", "-j"}) {
      if (a == flag) {
        out.push_back(a);
        out.push_back("<elided>");
        ++i;
        goto next;
      }
      const bool attached_short = flag[1] != '-' && a.size() > 2 && a.rfind(flag, 0) == 0;  // -j1, -o/tmp/ds
      if (attached_short || a.rfind(std::string(flag) + "=", 0) == 0) {
        out.push_back(std::string(flag) + (attached_short ? "<elided>" : "=<elided>"));
        goto next;
      }
    }
    out.push_back(a);
  next:;
  }
  return out;
}

// Repeated `--X key=value` options into `out`; false (the reason on stderr) for one without '='.
bool key_values(const std::vector<std::string>& given, const char* option, synthreg::KeyValues& out) {
  for (const std::string& kv : given) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos || eq == 0) {
      std::cerr << "synthgen: " << option << " expects key=value, got '" << kv << "'\n";
      return false;
    }
    out[kv.substr(0, eq)] = kv.substr(eq + 1);
  }
  return true;
}

// `--distortion` / `--fisheye`: exactly `count` comma-separated decimal numbers (no base
// prefixes, no inf or nan), or "none". Throws synthreg::Error naming the option.
std::optional<std::vector<double>> parse_coefficients(const std::string& text, std::size_t count, const char* option,
                                                      const char* names) {
  if (text == "none") return std::nullopt;
  std::vector<double> out;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t end = std::min(text.find(',', start), text.size());
    double value = 0.0;
    const auto [ptr, ec] = std::from_chars(text.data() + start, text.data() + end, value);
    if (ec != std::errc() || ptr != text.data() + end || start == end || !std::isfinite(value))
      throw synthreg::Error(std::string(option) + ": '" + text.substr(start, end - start) + "' is not a finite decimal number");
    out.push_back(value);
    start = end + 1;
  }
  if (out.size() != count)
    throw synthreg::Error(std::string(option) + " takes " + std::to_string(count) + " numbers " + names + " (or none), got " +
                          std::to_string(out.size()));
  return out;
}

// synthgen merge SHARD_DIR... -o DATASET
int merge_main(int argc, char** argv) {
  CLI::App app{"synthgen merge: assemble the shard folders of one `synthgen --shard I/N` run into the dataset a one-machine\n"
               "run of the same command writes, byte for byte (docs/cluster.md).", "synthgen merge"};
  app.get_formatter()->column_width(38);
  app.footer("Refused (exit 1, nothing written): a folder without shard.json, shards of other settings, seeds or shard counts,\n"
             "a shard given twice, a missing shard, an output --overwrite may not replace. Exit codes: 0 ok, 1 error, 2 bad usage,\n"
             "130 / 143 interrupted.");
  std::vector<std::string> shards;
  std::string output;
  synthreg::MergeOptions opt;
  bool quiet = false;
  app.add_option("shards", shards, "The N shard folders (any order)")->required();
  app.add_option("-o,--output", output, "Output dataset folder (refused if it exists, unless --overwrite)")->required();
  app.add_option("-j,--threads", opt.threads, "Threads for the overlap pass (0 = all cores); never changes the output")->capture_default_str();
  app.add_flag("--overwrite", opt.overwrite,
               "Replace an existing output folder, atomically once the new one is complete: only an empty folder or a dataset or "
               "shard synthgen wrote, holding nothing but synthgen's files (docs/dataset_format.md)");
  app.add_flag("-q,--quiet", quiet, "Print nothing but errors");
  synthreg::decimal_numbers(app, synthreg::NumberKind::kUnsigned, {"--threads"});

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "synthgen merge: " << e.what() << "\n" << app.help() << std::flush;
    return 2;
  }
  try {
    opt.output = output;
    std::vector<std::filesystem::path> dirs(shards.begin(), shards.end());
    const synthreg::GenerateSummary s = synthreg::merge_shards(dirs, opt);
    if (!quiet) std::printf("dataset: %s\nviews:   %d from %zu shards\nproblems: %zu\n", s.output.c_str(), s.views, dirs.size(), s.problems);
    return 0;
  } catch (const synthreg::Interrupted& e) {
    std::fprintf(stderr, "synthgen: %s: no dataset written\n", e.what().c_str());
    return e.exit_code();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "synthgen: error: merge: %s\n", e.what());
    return 1;
  }
}


}  // namespace

int main(int argc, char** argv) {
  synthreg::keep_freed_memory();
  synthreg::install_interrupt_handlers();
  if (argc > 1 && std::string(argv[1]) == "merge") return merge_main(argc - 1, argv + 1);
  CLI::App app{"synthgen: render a mesh scene into an RGB-D dataset with exact ground truth (format v1; v2 with a lens).\n"
               "With no scene it renders the bundled default scene (room.gltf)."};
  app.set_version_flag("--version", std::string("synthgen ") + SYNTHREG_VERSION);
  app.get_formatter()->column_width(38);
  app.footer("Exit codes: 0 ok, 1 error, 2 bad usage, 130 / 143 interrupted by SIGINT / SIGTERM. An interrupted or failed\n"
             "run leaves no dataset and no temporary folder (the dataset is written into a hidden sibling and renamed at the end).\n"
             "--overwrite refuses (exit 1, nothing written or deleted) a folder synthgen did not write, or one holding a file it did\n"
             "not write, and names that file.\n"
             "Many machines: synthgen ... --shard I/N -o shardI, then synthgen merge shard0 ... -o DATASET (docs/cluster.md).");

  synthreg::GenerateOptions opt;
  std::string scene, output = "dataset", camera = "kinect_v1", shading = "lambert";
  std::vector<std::string> sensor_params;
  double fx = 0, fy = 0, cx = -1, cy = -1;
  int width = 0, height = 0;
  bool quiet = false, list_cameras = false;

  app.add_option("scene", scene, "Scene file: .gltf/.glb (tinygltf) or OBJ, PLY, STL, DAE, FBX... (assimp)");
  app.add_option("-o,--output", output, "Output dataset folder (refused if it exists, unless --overwrite)")->capture_default_str();
  app.add_option("--views", opt.rig.views, "Number of views (ring, sphere, path)")->capture_default_str();
  app.add_option("--rig", opt.rig.kind, "Camera rig: ring | sphere | path | file")
      ->check(CLI::IsMember({"ring", "sphere", "path", "file"}))
      ->capture_default_str();
  app.add_option("--poses", opt.rig.file, "Pose file for --rig file: TUM (.txt) or Redwood/Open3D (.log), camera-to-world")
      ->check(CLI::ExistingFile);
  app.add_option("--rig-radius", opt.rig.radius, "Ring/sphere/path radius in metres (0 = fit the scene in view)")->capture_default_str();
  auto* rig_height = app.add_option("--rig-height", opt.rig.height,
                                    "Ring/path camera height above the scene's box centre, metres (default: a quarter of the scene's height)");
  app.add_option("--arc", opt.rig.arc_deg, "Path rig: arc of the trajectory in degrees")->capture_default_str();
  app.add_option("--fps", opt.rig.fps,
                 "Path rig in time: views per second, view i at t = i/fps, timestamps in seconds (0 = timestamps are the view "
                 "index; docs/sensors.md \"Time\")");
  app.add_option("--speed", opt.rig.speed, "Path rig in time: mean speed along the arc in m/s instead of --fps");
  app.add_option("--line-delay", opt.timing.line_delay_s,
                 "Colour rolling shutter: row v starts its exposure v x this many seconds after row 0 (needs --fps or --speed, or "
                 "a TUM --poses file, timed by its stamps)");
  app.add_option("--exposure-time", opt.timing.exposure_s,
                 "Colour motion blur: each row integrates over this many seconds; a cmos camera then exposes for exactly "
                 "this long (auto_exposure=0, exposure_s)");
  app.add_option("--blur-samples", opt.timing.blur_samples, "Colour motion blur: instants averaged per row inside --exposure-time")
      ->capture_default_str();
  app.add_option("--color-time-offset", opt.timing.color_offset_s,
                 "Colour frame start minus depth instant, seconds (Kinect v1 is not synchronised); rgb.txt gets the colour times");
  app.add_option("--color-time-jitter", opt.timing.color_jitter_s,
                 "Per-view uniform jitter of the colour time in +-this many seconds (seeded)");
  app.add_option("--camera", camera, "Intrinsics preset (see --list-cameras)")->capture_default_str();
  app.add_option("--width", width, "Image width in pixels (0 = preset); without --fx the focal length scales with it; alone, the height keeps the preset's aspect");
  app.add_option("--height", height, "Image height in pixels (0 = preset); without --fy the focal length scales with it; alone, the width keeps the preset's aspect");
  app.add_option("--fx", fx, "Focal length x in pixels (0 = preset)");
  app.add_option("--fy", fy, "Focal length y in pixels (0 = preset)");
  app.add_option("--cx", cx, "Principal point x (default: preset, or (width-1)/2 if the size changed)");
  app.add_option("--cy", cy, "Principal point y (default: preset, or (height-1)/2 if the size changed)");
  app.add_flag("--list-cameras", list_cameras, "List the intrinsics presets and exit");
  std::string distortion, fisheye;
  app.add_option("--distortion", distortion,
                 "Lens distortion k1,k2,p1,p2,k3: OpenCV's Brown-Conrady coefficients in OpenCV's order, for colour and depth "
                 "(default: the preset's; none = a pinhole; docs/sensors.md)");
  app.add_option("--fisheye", fisheye, "Fisheye lens k1,k2,k3,k4: OpenCV's fisheye (Kannala-Brandt) model instead of --distortion");
  app.add_flag("--undistort", opt.undistort,
               "Also write rectified colour and depth (undistorted/, same K, no distortion) as drivers and OpenCV's "
               "initUndistortRectifyMap + remap make them");
  app.add_option("--sensor", opt.sensor,
                 "Sensor model: ideal | gaussian | kinect_v1 | tof (images), vlp16 | hdl64 | tls (scans: scan/*.ply "
                 "instead of images; docs/sensors.md)")
      ->capture_default_str();
  app.add_option("--sensor-param", sensor_params, "Sensor parameter override key=value (repeatable)");
  std::vector<std::string> cross_params;
  app.add_option("--cross-sensor", opt.cross_sensor,
                 "Cross-source scans: a second scan model (vlp16 | hdl64 | tls); 2 x --views stations, views 0..n-1 --sensor, "
                 "n..2n-1 this one, problems only across sensors");
  app.add_option("--cross-sensor-param", cross_params, "Parameter override key=value of the --cross-sensor (repeatable)");
  app.add_option("--platform-speed", opt.platform_speed,
                 "Spinning LiDAR on a moving platform: drive forward at this speed (m/s) during each revolution (0 = static)")
      ->capture_default_str();
  std::vector<std::string> color_params;
  app.add_option("--color-camera", opt.color_camera,
                 "Colour camera: ideal (the exact colour) | cmos (exposure, shot/read noise, full well, ADC, vignetting, white "
                 "balance, Bayer, JPEG; docs/sensors/color_camera.md)")
      ->check(CLI::IsMember({"ideal", "cmos"}))
      ->capture_default_str();
  app.add_option("--color-param", color_params, "Colour camera parameter override key=value (repeatable)");
  app.add_flag("--color-raw", opt.color_raw, "Also write raw/NNNNNN.png: the colour camera's 16-bit DN before white balance and demosaic");
  app.add_option("--shading", shading,
                 "Colour model: lambert (fixed world lights + ambient) | albedo | pbr (glTF metallic-roughness BRDF, "
                 "the scene's KHR_lights_punctual lights else the lambert lights, shadows; docs/sensors/color_camera.md)")
      ->check(CLI::IsMember({"lambert", "albedo", "pbr"}))
      ->capture_default_str();
  std::vector<double> rot_range, trans_range;
  app.add_option("--protocol", opt.problems.protocol, "Registration problems: thesis (the Comparative Evaluation thesis) | fontana | grid")
      ->check(CLI::IsMember({"thesis", "fontana", "grid"}))
      ->capture_default_str();
  app.add_option("--min-overlap", opt.problems.min_overlap, "Problems only for pairs with at least this overlap")->capture_default_str();
  app.add_option("--max-overlap", opt.problems.max_overlap, "... and at most this overlap")->capture_default_str();
  app.add_option("--perturbations", opt.problems.perturbations, "Problems per pair (thesis, fontana)")->capture_default_str();
  app.add_option("--rot-range", rot_range, "Misplacement angle range lo,hi in degrees (thesis 0,60; fontana 0,30)")->delimiter(',')->expected(2);
  app.add_option("--trans-range", trans_range, "Translation range lo,hi in metres (thesis: per axis up to hi, 0.5; fontana |t| 0,1)")
      ->delimiter(',')
      ->expected(2);
  app.add_option("--grid-rot", opt.problems.grid_rot_deg, "Grid protocol rotation magnitudes, degrees")->delimiter(',')->capture_default_str();
  app.add_option("--grid-trans", opt.problems.grid_trans_m, "Grid protocol translation magnitudes, metres")->delimiter(',')->capture_default_str();
  app.add_option("--problems-from", opt.problems.from, "Re-use the problems of this problems.csv (overlap re-computed)")->check(CLI::ExistingFile);
  app.add_option("--seed", opt.seed, "Random seed (noise, path rig)")->capture_default_str();
  app.add_option("-j,--threads", opt.threads, "Threads (0 = all cores); never changes the output")->capture_default_str();
  app.add_flag("--allow-missing-textures", opt.load.allow_missing_textures,
               "Render a material whose texture is missing with its base colour (warns) instead of failing");
  app.add_flag("--allow-outside-references", opt.load.allow_outside_references,
               "Let the scene name files outside its folder (absolute paths, '..', symbolic links that lead out); "
               "refused by default, so a contributed scene cannot make synthgen read arbitrary files");
  app.add_flag("--overwrite", opt.overwrite,
               "Replace an existing output folder, atomically once the new one is complete: only an empty folder or a dataset or "
               "shard synthgen wrote, holding nothing but synthgen's files (docs/dataset_format.md)");
  std::string shard_text;
  std::size_t shard_count = 0;
  app.add_option("--shard", shard_text,
                 "Render only shard I/N (views i with i % N == I) into a shard folder for `synthgen merge`; auto: from Slurm "
                 "(SLURM_ARRAY_TASK_ID/_COUNT) or Kubernetes (JOB_COMPLETION_INDEX); images and scans (docs/cluster.md)");
  app.add_option("--shard-count", shard_count,
                 "The shard count N for --shard auto: Kubernetes; Slurm re-runs of single tasks, the task id then being the "
                 "shard index (else $SYNTHREG_SHARD_COUNT)")
      ->check(CLI::Range(std::size_t{1}, synthreg::kMaxShardCount));
  app.add_flag("-q,--quiet", quiet, "Print nothing but errors");

  synthreg::decimal_numbers(app, synthreg::NumberKind::kUnsigned,
                  {"--views", "--seed", "--threads", "--blur-samples", "--perturbations", "--shard-count", "--width", "--height"});
  synthreg::decimal_numbers(app, synthreg::NumberKind::kReal,
                  {"--rig-radius", "--rig-height", "--arc", "--fps", "--speed", "--line-delay", "--exposure-time", "--color-time-offset",
                   "--color-time-jitter", "--fx", "--fy", "--cx", "--cy", "--platform-speed", "--min-overlap", "--max-overlap",
                   "--rot-range", "--trans-range", "--grid-rot", "--grid-trans"});
  app.get_option("--views")->check(CLI::Range(1, 100000));
  for (const char* name : {"--fx", "--fy", "--cx", "--cy", "--rig-radius"})
    app.get_option(name)->check(synthreg::at_least(0));
  app.get_option("--arc")->check(synthreg::at_least(0, true));
  for (const char* name : {"--min-overlap", "--max-overlap"}) app.get_option(name)->check(CLI::Range(0.0, 1.0));

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "synthgen: " << e.what() << "\n" << app.help() << std::flush;
    return 2;
  }

  if (list_cameras) {
    for (const auto& p : synthreg::camera_presets()) {
      std::printf("%-20s %5dx%-5d fx=%.1f fy=%.1f cx=%.1f cy=%.1f  %s\n", p.name.c_str(), p.intrinsics.width,
                  p.intrinsics.height, p.intrinsics.fx, p.intrinsics.fy, p.intrinsics.cx, p.intrinsics.cy, p.description.c_str());
      if (p.intrinsics.distortion.is_none()) continue;
      std::string coefficients;
      for (const double c : p.intrinsics.distortion.coefficients()) coefficients += (coefficients.empty() ? "" : ",") + std::to_string(c);
      std::printf("%-20s %s %s\n", "", p.intrinsics.distortion.name().c_str(), coefficients.c_str());
    }
    return 0;
  }

  if (!shard_text.empty() || shard_count > 0) {
    try {
      if (shard_text.empty()) throw synthreg::Error("--shard-count needs --shard auto");
      const synthreg::Shard shard = synthreg::parse_shard(shard_text, shard_count);
      opt.shard_index = static_cast<int>(shard.index);
      opt.shard_count = static_cast<int>(shard.count);
    } catch (const synthreg::Error& e) {
      std::fprintf(stderr, "synthgen: %s\n", e.what());
      return 2;
    }
  }

  try {
    synthreg::PinholeIntrinsics k = synthreg::camera_preset(camera);
    // One side alone keeps the preset's aspect: --width 320 on a 640x480 preset is 320x240, both
    // focal lengths halved. A side the aspect does not give in whole pixels is refused.
    if ((width > 0) != (height > 0)) {
      const bool w = width > 0;
      const long long given = w ? width : height, a = w ? k.height : k.width, b = w ? k.width : k.height;
      if ((given * a) % b != 0) {
        std::fprintf(stderr, "synthgen: %s %lld alone: the %s preset's %dx%d aspect gives no whole %s; give %s too\n",
                     w ? "--width" : "--height", given, camera.c_str(), k.width, k.height, w ? "height" : "width",
                     w ? "--height" : "--width");
        return 2;
      }
      (w ? height : width) = static_cast<int>(given * a / b);
    }
    const bool resized = (width > 0 && width != k.width) || (height > 0 && height != k.height);
    // A new size alone means the same camera at another resolution: focal lengths scale with it.
    if (width > 0) {
      if (fx <= 0) k.fx *= static_cast<double>(width) / k.width;
      k.width = width;
    }
    if (height > 0) {
      if (fy <= 0) k.fy *= static_cast<double>(height) / k.height;
      k.height = height;
    }
    if (fx > 0) k.fx = fx;
    if (fy > 0) k.fy = fy;
    k.cx = cx >= 0 ? cx : (resized ? 0.5 * (k.width - 1) : k.cx);
    k.cy = cy >= 0 ? cy : (resized ? 0.5 * (k.height - 1) : k.cy);
    try {
      if (!distortion.empty() && !fisheye.empty()) throw synthreg::Error("--distortion and --fisheye: give one lens model");
      if (!distortion.empty()) {
        const auto c = parse_coefficients(distortion, 5, "--distortion", "k1,k2,p1,p2,k3");
        k.distortion = c ? synthreg::LensDistortion::brown_conrady({(*c)[0], (*c)[1], (*c)[2], (*c)[3], (*c)[4]}, "--distortion")
                         : synthreg::LensDistortion{};
      }
      if (!fisheye.empty()) {
        const auto c = parse_coefficients(fisheye, 4, "--fisheye", "k1,k2,k3,k4");
        k.distortion = c ? synthreg::LensDistortion::kannala_brandt({(*c)[0], (*c)[1], (*c)[2], (*c)[3]}, "--fisheye")
                         : synthreg::LensDistortion{};
      }
      if (!distortion.empty() || !fisheye.empty()) k.validate(distortion.empty() ? "--fisheye" : "--distortion");
      if (opt.undistort && k.distortion.is_none())
        throw synthreg::Error("--undistort needs a camera with distortion (--distortion, --fisheye or a preset that has it)");
    } catch (const synthreg::Error& e) {
      std::fprintf(stderr, "synthgen: %s\n", e.what());
      return 2;
    }
    const bool lens_changed = !distortion.empty() || !fisheye.empty();
    opt.intrinsics = k;
    opt.camera = (resized || fx > 0 || fy > 0 || cx >= 0 || cy >= 0 || lens_changed) ? camera + "+custom" : camera;
    opt.rig.height_given = rig_height->count() > 0;
    if (!key_values(sensor_params, "--sensor-param", opt.sensor_params)) {
      std::cerr << app.help() << std::flush;
      return 2;
    }
    if (!key_values(color_params, "--color-param", opt.color_params)) {
      std::cerr << app.help() << std::flush;
      return 2;
    }
    try {  // the rig's time and the colour camera's: bad values fail before the scene is loaded
      synthreg::RigSpec rig = opt.rig;
      rig.file_times = opt.timing.active() && rig.kind == "file";
      synthreg::check_rig_time(rig);
      // --speed and a file's stamps: fps needs the scene or the file
      if (opt.rig.fps > 0) opt.timing.validate(opt.intrinsics.height, opt.rig.fps);
      else opt.timing.check_values(synthreg::rig_has_time(rig));
      const synthreg::ColorCamera color_camera(opt.color_camera, opt.color_params);
      (void)synthreg::ColorCamera(opt.color_camera, synthreg::color_params_for_exposure(opt.timing, opt.color_camera,
                                                                                        opt.color_params));
      if (opt.color_raw && color_camera.is_ideal())
        throw synthreg::Error("--color-raw needs a colour camera other than ideal (--color-camera cmos)");
    } catch (const synthreg::Error& e) {
      std::fprintf(stderr, "synthgen: %s\n", e.what());
      return 2;
    }
    if (!key_values(cross_params, "--cross-sensor-param", opt.cross_sensor_params)) {
      std::cerr << app.help() << std::flush;
      return 2;
    }
    opt.render.shading = synthreg::shading_from_string(shading);
    opt.problems.apply_protocol_defaults();
    if (rot_range.size() == 2) {
      opt.problems.rot_lo_deg = rot_range[0];
      opt.problems.rot_hi_deg = rot_range[1];
    }
    if (trans_range.size() == 2) {
      opt.problems.t_lo = trans_range[0];
      opt.problems.t_hi = trans_range[1];
    }
    opt.scene = scene;
    opt.output = output;
    opt.command_line = recorded_command_line(argc, argv);
    const bool bar = !quiet && ::isatty(STDERR_FILENO);
    if (bar)
      opt.progress = [](int done, int total) {
        const int width_bar = 30, filled = total ? width_bar * done / total : width_bar;
        std::fprintf(stderr, "\r[%s%s] %d/%d views", std::string(static_cast<std::size_t>(filled), '#').c_str(),
                     std::string(static_cast<std::size_t>(width_bar - filled), ' ').c_str(), done, total);
        if (done == total) std::fprintf(stderr, "\n");
        std::fflush(stderr);
      };
    const synthreg::GenerateSummary s = synthreg::generate_dataset(opt);
    if (!quiet && s.shard) {
      std::printf("shard:   %d/%d -> %s (%d views; assemble with synthgen merge)\n", opt.shard_index, opt.shard_count, s.output.c_str(), s.views);
    } else if (!quiet) {
      for (const std::string& w : s.warnings) std::fprintf(stderr, "synthgen: warning: %s\n", w.c_str());
      std::printf("dataset: %s\n", s.output.c_str());
      std::printf("scene:   %s (%zu triangles)\n", s.scene.c_str(), s.triangles);
      if (s.scan)
        std::printf("scans:   %d, sensor %s%s%s, %zu points (%.1f %% of beams returned), range %.3f-%.3f m\n", s.views,
                    opt.sensor.c_str(), opt.cross_sensor.empty() ? "" : " + ", opt.cross_sensor.c_str(), s.scan_points,
                    100.0 * s.scan_return_fraction, s.min_depth, s.max_depth);
      else
        std::printf("views:   %d at %dx%d, sensor %s, valid pixels %.1f %%, depth %.3f-%.3f m\n", s.views, opt.intrinsics.width,
                    opt.intrinsics.height, opt.sensor.c_str(), 100.0 * s.mean_valid_fraction, s.min_depth, s.max_depth);
      std::printf("problems: %zu (%s)\n", s.problems, opt.problems.from.empty() ? opt.problems.protocol.c_str() : "from file");
      if (s.problems == 0 && opt.problems.from.empty())
        std::fprintf(stderr,
                     "synthgen: warning: no registration problems: no pair of the %d views has an overlap in [%g, %g]; "
                     "regrun needs some (give more --views, or lower --min-overlap)\n",
                     s.views, opt.problems.min_overlap, opt.problems.max_overlap);
      std::printf("time:    %.3f s (load %.3f, BVH %.3f, render %.3f, encode+write+overlap %.3f)\n", s.seconds_total, s.seconds_load,
                  s.seconds_bvh, s.seconds_render, s.seconds_write);
    }
    return 0;
  } catch (const synthreg::Interrupted& e) {
    std::fprintf(stderr, "synthgen: %s: no dataset written\n", e.what().c_str());
    return e.exit_code();
  } catch (const synthreg::Error& e) {
    std::fprintf(stderr, "synthgen: error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "synthgen: error: %s\n", e.what());
    return 1;
  }
}
