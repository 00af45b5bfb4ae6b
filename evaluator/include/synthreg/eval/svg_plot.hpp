#pragma once
// A small self-contained SVG line/scatter plotter for report.html (no JavaScript, no fonts
// beyond the generic sans-serif). Non-finite points are skipped.
#include <string>
#include <vector>

namespace synthreg::eval {

struct PlotSeries {
  std::string label;
  std::vector<double> x, y;
  bool lines = true;     ///< polyline through the points in order
  bool markers = false;  ///< a dot per point
  bool steps = false;    ///< post-step polyline (ECDF)
};

struct PlotSpec {
  std::string id;        ///< the <svg id="...">, for tests and anchors
  std::string title, x_label, y_label;
  bool log_x = false, log_y = false;
  int width = 560, height = 340;
};

/// An <svg> element with axes, ticks, a legend and the series.
[[nodiscard]] std::string svg_plot(const PlotSpec& spec, const std::vector<PlotSeries>& series);

/// Escapes &, <, >, " for XML text and attributes.
[[nodiscard]] std::string xml_escape(const std::string& text);

}  // namespace synthreg::eval
