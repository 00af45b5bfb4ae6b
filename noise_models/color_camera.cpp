// The colour camera's photometric chain (color_camera.hpp, docs/sensors/color_camera.md).
#include "synthreg/noise/color_camera.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "synthreg/color.hpp"
#include "synthreg/error.hpp"
#include "synthreg/jpeg.hpp"
#include "synthreg/poisson.hpp"
#include "synthreg/rng.hpp"

namespace synthreg {

namespace {

constexpr double kPlanck = 6.62607015e-34;       // J s (SI, exact)
constexpr double kLightSpeed = 299792458.0;      // m / s (SI, exact)
constexpr std::uint64_t kPerViewDraws = 1ull << 62;  // the index of per-view draws (AWB error), beyond any pixel's

// Bayer RGGB: the channel pixel (u, v) samples.
int bayer_channel(int u, int v) { return (v & 1) == 0 ? ((u & 1) == 0 ? 0 : 1) : ((u & 1) == 0 ? 1 : 2); }

void require(bool ok, const std::string& key, const std::string& what) {
  if (!ok) throw Error("color camera 'cmos': parameter " + key + " " + what);
}

bool is_flag(double v) { return v == 0.0 || v == 1.0; }

// The least of 1 + k1 s + k2 s² over s = ρ² in [0, s_max]: at an end or at the vertex.
double min_polynomial(double k1, double k2, double s_max) {
  const auto at = [&](double s) { return 1.0 + s * (k1 + s * k2); };
  double least = std::min(at(0.0), at(s_max));
  if (k2 > 0.0) {
    const double vertex = -k1 / (2.0 * k2);
    if (vertex > 0.0 && vertex < s_max) least = std::min(least, at(vertex));
  }
  return least;
}

}  // namespace

ColorCamera::ColorCamera(const std::string& model, const KeyValues& params) : model_(model) {
  if (model != "ideal" && model != "cmos") throw Error("unknown colour camera '" + model + "' (known: ideal, cmos)");
  ParamReader reader("color camera '" + model + "'", params);
  if (model == "ideal") {
    reader.finish();
    return;
  }
  reader.read("radiance_scale", radiance_scale_);
  reader.read("f_number", f_number_);
  reader.read("pixel_pitch_um", pixel_pitch_um_);
  const char* channel_names[3] = {"r", "g", "b"};
  for (int c = 0; c < 3; ++c) {
    reader.read(std::string("wavelength_") + channel_names[c] + "_nm", wavelength_nm_[static_cast<std::size_t>(c)]);
    reader.read(std::string("qe_") + channel_names[c], qe_[static_cast<std::size_t>(c)]);
  }
  reader.read("full_well_e", full_well_e_);
  reader.read("dark_e", dark_e_);
  reader.read("read_noise_e", read_noise_e_);
  reader.read("system_gain_dn_per_e", k_dn_per_e_);
  reader.read("adc_bits", adc_bits_);
  reader.read("black_level_dn", black_level_dn_);
  reader.read("auto_exposure", auto_exposure_);
  reader.read("exposure_s", exposure_s_);
  reader.read("min_exposure_s", min_exposure_s_);
  reader.read("max_exposure_s", max_exposure_s_);
  reader.read("analog_gain", analog_gain_);
  reader.read("max_gain", max_gain_);
  reader.read("ae_target", ae_target_);
  reader.read("vignetting_cos4", vignetting_cos4_);
  reader.read("vignetting_k1", vignetting_k1_);
  reader.read("vignetting_k2", vignetting_k2_);
  reader.read("awb", awb_);
  reader.read("awb_error", awb_error_);
  reader.read("bayer", bayer_);
  reader.read("jpeg", jpeg_);
  reader.read("jpeg_quality", jpeg_quality_);
  reader.finish();

  require(radiance_scale_ > 0, "radiance_scale", "must be positive (W m^-2 sr^-1 per unit of colour)");
  require(f_number_ > 0, "f_number", "must be positive");
  require(pixel_pitch_um_ > 0, "pixel_pitch_um", "must be positive (micrometres)");
  for (int c = 0; c < 3; ++c) {
    const auto i = static_cast<std::size_t>(c);
    require(wavelength_nm_[i] >= 300 && wavelength_nm_[i] <= 1100, std::string("wavelength_") + channel_names[c] + "_nm",
            "must be in 300..1100 nm");
    require(qe_[i] > 0 && qe_[i] <= 1, std::string("qe_") + channel_names[c], "must be in (0, 1]");
  }
  require(full_well_e_ > 0, "full_well_e", "must be positive (electrons)");
  require(dark_e_ >= 0, "dark_e", "must be >= 0 (electrons)");
  require(read_noise_e_ >= 0, "read_noise_e", "must be >= 0 (electrons)");
  require(k_dn_per_e_ > 0, "system_gain_dn_per_e", "must be positive (DN per electron)");
  require(adc_bits_ == std::floor(adc_bits_) && adc_bits_ >= 8 && adc_bits_ <= 16, "adc_bits", "must be a whole number in 8..16");
  require(black_level_dn_ >= 0 && black_level_dn_ < max_dn(), "black_level_dn", "must be in [0, 2^adc_bits - 1)");
  require(is_flag(auto_exposure_), "auto_exposure", "must be 0 or 1");
  require(exposure_s_ > 0, "exposure_s", "must be positive (seconds)");
  require(min_exposure_s_ > 0, "min_exposure_s", "must be positive (seconds)");
  require(max_exposure_s_ >= min_exposure_s_, "max_exposure_s", "must be >= min_exposure_s");
  require(analog_gain_ >= 1, "analog_gain", "must be >= 1");
  require(max_gain_ >= 1, "max_gain", "must be >= 1");
  require(ae_target_ > 0 && ae_target_ < 1, "ae_target", "must be in (0, 1) (fraction of the ADC range)");
  require(is_flag(vignetting_cos4_), "vignetting_cos4", "must be 0 or 1");
  // 1 + k1 ρ² + k2 ρ⁴ must stay positive out to a centred image's corners (ρ = 1); capture()
  // checks the image's own corners, which an off-centre principal point puts beyond ρ = 1.
  require(min_polynomial(vignetting_k1_, vignetting_k2_, 1.0) > 0, "vignetting_k1",
          "and vignetting_k2 make the vignetting factor 1 + k1 r^2 + k2 r^4 reach 0 inside the image");
  require(dark_dn(std::max(analog_gain_, max_gain_)) < max_dn(), "dark_e",
          "and black_level_dn put the dark level at or above the ADC's maximum");
  require(is_flag(awb_), "awb", "must be 0 or 1");
  require(awb_error_ >= 0 && awb_error_ < 1, "awb_error", "must be in [0, 1) (standard deviation of the log gain)");
  require(is_flag(bayer_), "bayer", "must be 0 or 1");
  require(is_flag(jpeg_), "jpeg", "must be 0 or 1");
  require(jpeg_quality_ == std::floor(jpeg_quality_) && jpeg_quality_ >= 1 && jpeg_quality_ <= 100, "jpeg_quality",
          "must be a whole number in 1..100");
}

nlohmann::json ColorCamera::parameters() const {
  if (is_ideal()) return nlohmann::json::object();
  return {{"radiance_scale", radiance_scale_},
          {"f_number", f_number_},
          {"pixel_pitch_um", pixel_pitch_um_},
          {"wavelength_r_nm", wavelength_nm_[0]},
          {"wavelength_g_nm", wavelength_nm_[1]},
          {"wavelength_b_nm", wavelength_nm_[2]},
          {"qe_r", qe_[0]},
          {"qe_g", qe_[1]},
          {"qe_b", qe_[2]},
          {"full_well_e", full_well_e_},
          {"dark_e", dark_e_},
          {"read_noise_e", read_noise_e_},
          {"system_gain_dn_per_e", k_dn_per_e_},
          {"adc_bits", adc_bits_},
          {"black_level_dn", black_level_dn_},
          {"auto_exposure", auto_exposure_},
          {"exposure_s", exposure_s_},
          {"min_exposure_s", min_exposure_s_},
          {"max_exposure_s", max_exposure_s_},
          {"analog_gain", analog_gain_},
          {"max_gain", max_gain_},
          {"ae_target", ae_target_},
          {"vignetting_cos4", vignetting_cos4_},
          {"vignetting_k1", vignetting_k1_},
          {"vignetting_k2", vignetting_k2_},
          {"awb", awb_},
          {"awb_error", awb_error_},
          {"bayer", bayer_},
          {"jpeg", jpeg_},
          {"jpeg_quality", jpeg_quality_}};
}

double ColorCamera::electrons_per_second(int channel) const {
  const auto c = static_cast<std::size_t>(channel);
  const double pitch = pixel_pitch_um_ * 1e-6;
  const double irradiance = radiance_scale_ * std::numbers::pi / (4.0 * f_number_ * f_number_);  // W / m²
  const double photon_energy = kPlanck * kLightSpeed / (wavelength_nm_[c] * 1e-9);                // J
  return qe_[c] * irradiance * pitch * pitch / photon_energy;
}

double ColorCamera::vignetting(const PixelRays& rays, int u, int v) const {
  const PinholeIntrinsics& k = rays.intrinsics();
  double factor = 1.0;
  if (vignetting_cos4_ != 0.0) {
    const double cos2 = 1.0 / rays(u, v).squaredNorm();  // the ray has z = 1
    factor = cos2 * cos2;
  }
  const double du = u - k.cx, dv = v - k.cy;
  const double r2 = (du * du + dv * dv) / (0.25 * (double(k.width) * k.width + double(k.height) * k.height));
  return factor * (1.0 + r2 * (vignetting_k1_ + r2 * vignetting_k2_));
}

double ColorCamera::full_well_dn(double gain) const {
  return std::min(max_dn(), std::round(k_dn_per_e_ * gain * full_well_e_ + black_level_dn_));
}

double ColorCamera::mean_green_dn(const std::vector<double>& green_rate, double t, double gain) const {
  const double k = k_dn_per_e_ * gain, dark = dark_dn(gain);
  double sum = 0.0;
  for (const double rate : green_rate)
    sum += std::min(max_dn(), k * std::min(full_well_e_, dark_e_ + rate * t) + black_level_dn_) - dark;
  return green_rate.empty() ? 0.0 : sum / static_cast<double>(green_rate.size());
}

ColorExposure ColorCamera::choose_exposure(const std::vector<double>& green_rate) const {
  ColorExposure e;
  e.exposure_s = exposure_s_;
  e.analog_gain = analog_gain_;
  if (auto_exposure_ != 0.0) {
    // The mean is monotone in t and in the gain: bisection, in log t first at gain 1, then in
    // the gain at the longest exposure. A fixed rule for when to stop: a pure function of the image.
    const double target = ae_target_ * max_dn();
    const auto solve = [&](double lo, double hi, auto mean_at) {
      if (mean_at(hi) <= target) return hi;
      if (mean_at(lo) >= target) return lo;
      // Until the bracket is 1e-9 wide (relative): about 30 halvings of a 1e-5..1/30 s range.
      for (int i = 0; i < 60 && hi > lo * (1.0 + 1e-9); ++i) {
        const double mid = std::sqrt(lo * hi);
        (mean_at(mid) < target ? lo : hi) = mid;
      }
      return std::sqrt(lo * hi);
    };
    e.analog_gain = 1.0;
    e.exposure_s = solve(min_exposure_s_, max_exposure_s_, [&](double t) { return mean_green_dn(green_rate, t, 1.0); });
    if (e.exposure_s == max_exposure_s_ && max_gain_ > 1.0)
      e.analog_gain = solve(1.0, max_gain_, [&](double g) { return mean_green_dn(green_rate, max_exposure_s_, g); });
  }
  e.mean_green_dn = mean_green_dn(green_rate, e.exposure_s, e.analog_gain);
  return e;
}

ColorImage ColorCamera::capture(const std::vector<Vec3f>& radiance, const PinholeIntrinsics& k, std::uint64_t seed,
                                std::uint32_t view) const {
  ColorImage out;
  if (radiance.size() != k.pixel_count())
    throw Error("color camera: " + std::to_string(radiance.size()) + " colour values for a " + std::to_string(k.width) + "x" +
                std::to_string(k.height) + " image");
  if (is_ideal()) {
    out.color = radiance;
    return out;
  }
  const int w = k.width, h = k.height;
  const std::size_t n = radiance.size();
  const bool mosaic = bayer_ != 0.0;
  const std::array<double, 3> per_second{electrons_per_second(0), electrons_per_second(1), electrons_per_second(2)};

  // Expected photo-electrons per second of every pixel: vignetting once per pixel.
  const std::shared_ptr<const PixelRays> rays = pixel_rays(k);  // through a lens: one solve per pixel, once
  std::vector<double> vignette(n);
  std::vector<double> green_rate(n);
  tbb::parallel_for(0, h, [&](int v) {
    for (int u = 0; u < w; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u);
      vignette[i] = vignetting(*rays, u, v);
      green_rate[i] = per_second[1] * std::max(0.0, double(radiance[i][1])) * vignette[i];
    }
  });
  // The vignetting polynomial out to this image's farthest corner from the principal point.
  double s_max = 0.0;
  for (const double u : {0.0, double(w - 1)})
    for (const double v : {0.0, double(h - 1)})
      s_max = std::max(s_max, ((u - k.cx) * (u - k.cx) + (v - k.cy) * (v - k.cy)) / (0.25 * (double(w) * w + double(h) * h)));
  if (!(min_polynomial(vignetting_k1_, vignetting_k2_, s_max) > 0.0))
    throw Error("color camera 'cmos': parameter vignetting_k1 and vignetting_k2 make the vignetting factor reach 0 in this " +
                std::to_string(w) + "x" + std::to_string(h) + " image (rho^2 up to " + std::to_string(s_max) + ")");
  out.exposure = choose_exposure(green_rate);
  const double t = out.exposure.exposure_s, gain = out.exposure.analog_gain;

  // White balance: the gains that make equal radiance in every band equal DN, times the AWB error.
  const KeyedRng rng(seed, view, RngStream::kColorNoise);
  for (int c = 0; c < 3; ++c) {
    const auto ci = static_cast<std::size_t>(c);
    out.exposure.wb_gains_true[ci] = per_second[1] / per_second[ci];
    out.exposure.wb_gains[ci] = out.exposure.wb_gains_true[ci];
  }
  if (awb_ != 0.0) {
    out.exposure.wb_gains[0] *= std::exp(awb_error_ * rng.normal(kPerViewDraws, 0));
    out.exposure.wb_gains[2] *= std::exp(awb_error_ * rng.normal(kPerViewDraws, 1));
  }

  // The sensor: per pixel and sampled channel, shot noise, dark signal, full well, read noise, ADC.
  out.raw_channels = mosaic ? 1 : 3;
  out.raw.assign(n * static_cast<std::size_t>(out.raw_channels), 0);
  const double k_gain = k_dn_per_e_ * gain, dark = dark_dn(gain), span = max_dn() - dark;
  std::vector<float> display(n * static_cast<std::size_t>(out.raw_channels));
  tbb::parallel_for(0, h, [&](int v) {
    for (int u = 0; u < w; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u);
      for (int slot = 0; slot < out.raw_channels; ++slot) {
        const int c = mosaic ? bayer_channel(u, v) : slot;
        const auto ci = static_cast<std::size_t>(c);
        const std::uint64_t draw = 3 * static_cast<std::uint64_t>(i) + ci;
        const double mean_e = per_second[ci] * std::max(0.0, double(radiance[i][c])) * vignette[i] * t;
        // The well holds photo- and dark electrons up to its capacity; read noise joins at readout.
        const double charge = std::min(full_well_e_, poisson(rng, 2 * draw, 0, mean_e) + dark_e_);
        const double signal = charge + read_noise_e_ * rng.normal(2 * draw + 1, 0);
        const double dn = std::clamp(std::round(k_gain * signal + black_level_dn_), 0.0, max_dn());
        const std::size_t r = i * static_cast<std::size_t>(out.raw_channels) + static_cast<std::size_t>(slot);
        out.raw[r] = static_cast<std::uint16_t>(dn);
        display[r] = static_cast<float>(std::clamp(out.exposure.wb_gains[ci] * (dn - dark) / span, 0.0, 1.0));
      }
    }
  });

  // Demosaic (bilinear: each missing channel is the mean of that channel's pixels in the 3x3
  // neighbourhood, which are the 2 or 4 nearest), or the three sampled channels as they are.
  out.color.assign(n, Vec3f::Zero());
  tbb::parallel_for(0, h, [&](int v) {
    for (int u = 0; u < w; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u);
      if (!mosaic) {
        out.color[i] = Vec3f(display[3 * i], display[3 * i + 1], display[3 * i + 2]);
        continue;
      }
      std::array<float, 3> sum{};
      std::array<int, 3> count{};
      const int own = bayer_channel(u, v);
      for (int dv = -1; dv <= 1; ++dv)
        for (int du = -1; du <= 1; ++du) {
          const int uu = u + du, vv = v + dv;
          if (uu < 0 || vv < 0 || uu >= w || vv >= h) continue;
          const int c = bayer_channel(uu, vv);
          if (c == own && (du != 0 || dv != 0)) continue;  // the own channel is the pixel's own sample
          const auto ci = static_cast<std::size_t>(c);
          sum[ci] += display[static_cast<std::size_t>(vv) * static_cast<std::size_t>(w) + static_cast<std::size_t>(uu)];
          ++count[ci];
        }
      for (std::size_t c = 0; c < 3; ++c) out.color[i][static_cast<int>(c)] = count[c] ? sum[c] / static_cast<float>(count[c]) : 0.f;
    }
  });

  if (jpeg_ != 0.0) {
    std::vector<std::uint8_t> srgb(3 * n);
    for (std::size_t i = 0; i < n; ++i)
      for (int c = 0; c < 3; ++c) srgb[3 * i + static_cast<std::size_t>(c)] = linear_to_srgb8(out.color[i][c]);
    const std::vector<std::uint8_t> decoded = jpeg_round_trip(srgb, w, h, static_cast<int>(jpeg_quality_));
    for (std::size_t i = 0; i < n; ++i)
      for (int c = 0; c < 3; ++c) out.color[i][c] = srgb8_to_linear(decoded[3 * i + static_cast<std::size_t>(c)]);
  }
  return out;
}

}  // namespace synthreg
