#include "synthreg/eval/svg_plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

namespace synthreg::eval {

namespace {

const char* const kColours[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf"};

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  return buf;
}

std::string tick_label(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

// "Nice" ticks covering [lo, hi] (Heckbert 1990).
std::vector<double> nice_ticks(double lo, double hi, int wanted) {
  const double range = hi - lo;
  const double raw = range / std::max(1, wanted);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / mag;
  const double step = (f < 1.5 ? 1 : f < 3 ? 2 : f < 7 ? 5 : 10) * mag;
  std::vector<double> t;
  for (double v = std::ceil(lo / step - 1e-9) * step; v <= hi + 1e-9 * step; v += step) t.push_back(std::fabs(v) < 1e-12 * step ? 0.0 : v);
  return t;
}

}  // namespace

std::string xml_escape(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string svg_plot(const PlotSpec& spec, const std::vector<PlotSeries>& series) {
  const double left = 64, right = 16, top = 34, bottom = 48;
  const double W = spec.width, H = spec.height, pw = W - left - right, ph = H - top - bottom;
  auto tx = [&](double v) { return spec.log_x ? std::log10(v) : v; };
  auto ty = [&](double v) { return spec.log_y ? std::log10(v) : v; };
  auto usable = [&](double x, double y) {
    return std::isfinite(x) && std::isfinite(y) && (!spec.log_x || x > 0) && (!spec.log_y || y > 0);
  };
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  for (const PlotSeries& s : series)
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i)
      if (usable(s.x[i], s.y[i])) {
        x0 = std::min(x0, tx(s.x[i])), x1 = std::max(x1, tx(s.x[i]));
        y0 = std::min(y0, ty(s.y[i])), y1 = std::max(y1, ty(s.y[i]));
      }
  const bool empty = !(x0 <= x1);
  if (empty) x0 = 0, x1 = 1, y0 = 0, y1 = 1;
  if (x1 - x0 < 1e-12) x0 -= 0.5, x1 += 0.5;
  if (y1 - y0 < 1e-12) y0 -= 0.5, y1 += 0.5;
  if (!spec.log_y && y0 > 0 && y0 < 0.5 * y1) y0 = 0;
  const double ypad = 0.04 * (y1 - y0);
  y0 -= spec.log_y ? ypad : (y0 == 0 ? 0 : ypad), y1 += ypad;
  auto px = [&](double v) { return left + (tx(v) - x0) / (x1 - x0) * pw; };
  auto py = [&](double v) { return top + ph - (ty(v) - y0) / (y1 - y0) * ph; };

  std::string s = "<svg xmlns=\"http://www.w3.org/2000/svg\" id=\"" + xml_escape(spec.id) + "\" width=\"" + std::to_string(spec.width) +
                  "\" height=\"" + std::to_string(spec.height) + "\" viewBox=\"0 0 " + std::to_string(spec.width) + " " +
                  std::to_string(spec.height) + "\" font-family=\"sans-serif\" font-size=\"11\">\n";
  s += "<rect x=\"0\" y=\"0\" width=\"" + num(W) + "\" height=\"" + num(H) + "\" fill=\"#ffffff\"/>\n";
  s += "<text x=\"" + num(W / 2) + "\" y=\"18\" text-anchor=\"middle\" font-size=\"13\" font-weight=\"bold\">" + xml_escape(spec.title) + "</text>\n";
  s += "<rect x=\"" + num(left) + "\" y=\"" + num(top) + "\" width=\"" + num(pw) + "\" height=\"" + num(ph) + "\" fill=\"#fafafa\" stroke=\"#333\"/>\n";
  for (double t : nice_ticks(x0, x1, 6)) {
    const double x = left + (t - x0) / (x1 - x0) * pw;
    s += "<line x1=\"" + num(x) + "\" y1=\"" + num(top) + "\" x2=\"" + num(x) + "\" y2=\"" + num(top + ph) + "\" stroke=\"#e0e0e0\"/>";
    s += "<text x=\"" + num(x) + "\" y=\"" + num(top + ph + 14) + "\" text-anchor=\"middle\">" + tick_label(spec.log_x ? std::pow(10, t) : t) + "</text>\n";
  }
  for (double t : nice_ticks(y0, y1, 5)) {
    const double y = top + ph - (t - y0) / (y1 - y0) * ph;
    s += "<line x1=\"" + num(left) + "\" y1=\"" + num(y) + "\" x2=\"" + num(left + pw) + "\" y2=\"" + num(y) + "\" stroke=\"#e0e0e0\"/>";
    s += "<text x=\"" + num(left - 4) + "\" y=\"" + num(y + 4) + "\" text-anchor=\"end\">" + tick_label(spec.log_y ? std::pow(10, t) : t) + "</text>\n";
  }
  s += "<text x=\"" + num(left + pw / 2) + "\" y=\"" + num(H - 10) + "\" text-anchor=\"middle\">" + xml_escape(spec.x_label) + "</text>\n";
  s += "<text transform=\"translate(14," + num(top + ph / 2) + ") rotate(-90)\" text-anchor=\"middle\">" + xml_escape(spec.y_label) + "</text>\n";
  if (empty) s += "<text x=\"" + num(left + pw / 2) + "\" y=\"" + num(top + ph / 2) + "\" text-anchor=\"middle\" fill=\"#888\">no data</text>\n";

  for (std::size_t k = 0; k < series.size(); ++k) {
    const PlotSeries& ser = series[k];
    const std::string colour = kColours[k % (sizeof kColours / sizeof kColours[0])];
    std::string pts;
    double last_y = std::numeric_limits<double>::quiet_NaN();
    for (std::size_t i = 0; i < ser.x.size() && i < ser.y.size(); ++i) {
      if (!usable(ser.x[i], ser.y[i])) continue;
      if (ser.steps && std::isfinite(last_y)) pts += num(px(ser.x[i])) + "," + num(py(last_y)) + " ";
      pts += num(px(ser.x[i])) + "," + num(py(ser.y[i])) + " ";
      last_y = ser.y[i];
    }
    if ((ser.lines || ser.steps) && !pts.empty())
      s += "<polyline fill=\"none\" stroke=\"" + colour + "\" stroke-width=\"1.6\" points=\"" + pts + "\"/>\n";
    if (ser.markers)
      for (std::size_t i = 0; i < ser.x.size() && i < ser.y.size(); ++i)
        if (usable(ser.x[i], ser.y[i]))
          s += "<circle cx=\"" + num(px(ser.x[i])) + "\" cy=\"" + num(py(ser.y[i])) + "\" r=\"2.2\" fill=\"" + colour + "\" fill-opacity=\"0.6\"/>";
    const double ly = top + 14 + 14.0 * static_cast<double>(k);
    s += "<rect x=\"" + num(left + pw - 150) + "\" y=\"" + num(ly - 8) + "\" width=\"10\" height=\"10\" fill=\"" + colour + "\"/>";
    s += "<text x=\"" + num(left + pw - 136) + "\" y=\"" + num(ly + 1) + "\">" + xml_escape(ser.label) + "</text>\n";
  }
  s += "</svg>\n";
  return s;
}

}  // namespace synthreg::eval
