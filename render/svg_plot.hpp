#pragma once
// A small, dependency-free SVG chart writer for the report page (report/index.html): line and
// point series on linear or logarithmic axes, with "nice" ticks, labels and a legend. The output
// is one standalone SVG document (no XML declaration, no ids, no scripts, no external files), so
// it can be written as a .svg file or inlined into HTML any number of times.
#include <string>
#include <vector>

#include "core/xml_text.hpp"  // xml_escape, which the plots use

namespace btfkit::render {

struct PlotSeries {
  std::string name;          // legend text; an empty name has no legend entry
  std::vector<double> x, y;  // equal lengths; NaN/inf points (and <= 0 on a log axis) are skipped
  std::string colour;        // any SVG colour ("#1f77b4", "red"); empty: a palette colour by index
  bool line = true, markers = false;  // a polyline, circles at the points (a lone point gets one)
};

struct PlotOptions {
  std::string title, x_label, y_label;  // empty: not drawn
  bool log_x = false, log_y = false;    // base-10 axes, ticks at decades
  int width = 640, height = 360;        // pixels of the whole picture, each in [160, 10000]
  enum class Corner { UpperRight, UpperLeft, LowerRight, LowerLeft };
  Corner legend = Corner::UpperRight;   // where in the plot area the legend goes
  void validate() const;                // throws btfkit::Error naming the bad option
};

// Where data lands in the picture. The data range is [x_min, x_max] x [y_min, y_max] (already
// covering the data and ending on ticks); the plot area spans [left, right] x [top, bottom] in
// SVG pixels (y grows downwards). On a log axis the mapping is linear in log10 and a value <= 0
// maps to NaN.
struct PlotFrame {
  double x_min = 0, x_max = 1, y_min = 0, y_max = 1;
  bool log_x = false, log_y = false;
  double left = 0, right = 1, top = 0, bottom = 1;
  double px(double x) const;  // x_min -> left, x_max -> right
  double py(double y) const;  // y_min -> bottom, y_max -> top
};

// Tick values for an axis over [lo, hi]: on a linear axis multiples of 1, 2 or 5 x 10^k (about
// `target` of them) from the first at or above lo to the last at or below hi; on a log axis the
// decades in [lo, hi] (every 2nd, 5th, 10th... decade when there are many).
std::vector<double> nice_ticks(double lo, double hi, bool log, int target = 5);

// The frame svg_plot draws with: the finite (and, on log axes, positive) points' range widened to
// whole tick steps (whole decades on log axes); a single value v is widened to v +- |v|/2 (+-1 at
// 0; a decade either side on a log axis). With no usable point the range is [0, 1] ([1, 10]).
// Throws btfkit::Error for invalid options or series whose x and y lengths differ.
PlotFrame plot_frame(const std::vector<PlotSeries>& series, const PlotOptions& options);

// The SVG document. With no usable point at all, the axes frame, the title and the words
// "no data". Throws as plot_frame does.
std::string svg_plot(const std::vector<PlotSeries>& series, const PlotOptions& options);


}  // namespace btfkit::render
