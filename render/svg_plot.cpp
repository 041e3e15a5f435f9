#include "render/svg_plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iterator>
#include <limits>

#include "core/error.hpp"

namespace btfkit::render {

namespace {

constexpr int kTickTarget = 5;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
const char* const kPalette[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                                "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};

// SVG coordinates: two decimals are a hundredth of a pixel.
std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", v);
  return buf;
}

// 1, 2 or 5 x 10^k, the smallest at or above `raw` (> 0).
double nice_step(double raw) {
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double f = raw / mag;
  return (f <= 1 + 1e-9 ? 1 : f <= 2 + 1e-9 ? 2 : f <= 5 + 1e-9 ? 5 : 10) * mag;
}

// Decades per log-axis tick: 1, 2, 5, 10, 20... so that about 8 or fewer are labelled.
double decade_step(double decades) {
  double step = 1;
  for (int i = 0; decades / step > 8; ++i) step *= (i % 3 == 1) ? 2.5 : 2;  // 1 2 5 10 20 50...
  return step;
}

// Whole steps, with a little slack for values like 0.3 / 0.1 = 2.9999999999999996.
double floor_to(double v, double step) { return std::floor(v / step + 1e-9) * step; }
double ceil_to(double v, double step) { return std::ceil(v / step - 1e-9) * step; }

// The data range [lo, hi] (lo > hi: no data) widened as plot_frame documents.
void widen(double& lo, double& hi, bool log) {
  if (!(lo <= hi)) {
    lo = log ? 1 : 0;
    hi = log ? 10 : 1;
    return;
  }
  if (log) {
    double a = std::floor(std::log10(lo) + 1e-9), b = std::ceil(std::log10(hi) - 1e-9);
    if (a == b) a -= 1, b += 1;
    const double step = decade_step(b - a);
    lo = std::pow(10.0, floor_to(a, step));
    hi = std::pow(10.0, ceil_to(b, step));
    return;
  }
  if (lo == hi) {
    const double d = lo == 0 ? 1 : std::fabs(lo) / 2;
    lo -= d, hi += d;
  }
  // The step of the widened range may be the next larger one: widen the data again with it.
  double step = nice_step((hi - lo) / kTickTarget), a = lo, b = hi;
  for (int i = 0; i < 4; ++i) {
    a = floor_to(lo, step), b = ceil_to(hi, step);
    const double again = nice_step((b - a) / kTickTarget);
    if (again <= step * (1 + 1e-9)) break;
    step = again;
  }
  lo = a, hi = b;
}

bool usable(double v, bool log) { return std::isfinite(v) && (!log || v > 0); }

std::string tick_label(double v, bool log) {
  char buf[32];
  const int k = log ? int(std::lround(std::log10(v))) : 0;
  if (k < -3 || k > 4)
    std::snprintf(buf, sizeof buf, "1e%d", k);
  else
    std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

}  // namespace

void PlotOptions::validate() const {
  if (width < 160 || width > 10000 || height < 160 || height > 10000)
    throw Error("plot \"" + title + "\": width and height must be in [160, 10000] pixels, got " +
                std::to_string(width) + " x " + std::to_string(height));
}

double PlotFrame::px(double x) const {
  if (log_x) {
    if (!(x > 0)) return kNaN;
    return left + (std::log10(x) - std::log10(x_min)) / (std::log10(x_max) - std::log10(x_min)) * (right - left);
  }
  return left + (x - x_min) / (x_max - x_min) * (right - left);
}

double PlotFrame::py(double y) const {
  if (log_y) {
    if (!(y > 0)) return kNaN;
    return bottom - (std::log10(y) - std::log10(y_min)) / (std::log10(y_max) - std::log10(y_min)) * (bottom - top);
  }
  return bottom - (y - y_min) / (y_max - y_min) * (bottom - top);
}

std::vector<double> nice_ticks(double lo, double hi, bool log, int target) {
  std::vector<double> ticks;
  if (!(lo < hi) || !std::isfinite(lo) || !std::isfinite(hi) || (log && !(lo > 0)) || target < 1) return ticks;
  if (log) {
    const double a = std::log10(lo), b = std::log10(hi), step = decade_step(b - a);
    for (double k = ceil_to(a, step); k <= b + 1e-9; k += step) ticks.push_back(std::pow(10.0, k));
    return ticks;
  }
  const double step = nice_step((hi - lo) / target);
  const long first = long(std::ceil(lo / step - 1e-9)), last = long(std::floor(hi / step + 1e-9));
  for (long k = first; k <= last; ++k) ticks.push_back(k == 0 ? 0.0 : double(k) * step);
  return ticks;
}

PlotFrame plot_frame(const std::vector<PlotSeries>& series, const PlotOptions& options) {
  options.validate();
  const double inf = std::numeric_limits<double>::infinity();
  PlotFrame f;
  f.x_min = f.y_min = inf, f.x_max = f.y_max = -inf;
  f.log_x = options.log_x, f.log_y = options.log_y;
  for (const PlotSeries& s : series) {
    if (s.x.size() != s.y.size())
      throw Error("plot \"" + options.title + "\": series \"" + s.name + "\" has " + std::to_string(s.x.size()) +
                  " x values but " + std::to_string(s.y.size()) + " y values");
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (!usable(s.x[i], f.log_x) || !usable(s.y[i], f.log_y)) continue;
      f.x_min = std::min(f.x_min, s.x[i]), f.x_max = std::max(f.x_max, s.x[i]);
      f.y_min = std::min(f.y_min, s.y[i]), f.y_max = std::max(f.y_max, s.y[i]);
    }
  }
  widen(f.x_min, f.x_max, f.log_x);
  widen(f.y_min, f.y_max, f.log_y);
  f.left = options.y_label.empty() ? 60 : 76;
  f.right = options.width - 20;
  f.top = options.title.empty() ? 16 : 36;
  f.bottom = options.height - (options.x_label.empty() ? 30 : 48);
  return f;
}

std::string svg_plot(const std::vector<PlotSeries>& series, const PlotOptions& options) {
  const PlotFrame f = plot_frame(series, options);
  const std::string w = std::to_string(options.width), h = std::to_string(options.height);
  std::string svg = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + w + "\" height=\"" + h +
                    "\" viewBox=\"0 0 " + w + " " + h + "\" font-family=\"sans-serif\" font-size=\"12\">\n";
  svg += "<rect width=\"" + w + "\" height=\"" + h + "\" fill=\"white\"/>\n";
  const double mid_x = (f.left + f.right) / 2, mid_y = (f.top + f.bottom) / 2;
  if (!options.title.empty())
    svg += "<text x=\"" + num(options.width / 2.0) + "\" y=\"22\" text-anchor=\"middle\" font-size=\"14\" "
           "font-weight=\"bold\">" + xml_escape(options.title) + "</text>\n";
  if (!options.x_label.empty())
    svg += "<text x=\"" + num(mid_x) + "\" y=\"" + num(options.height - 10.0) + "\" text-anchor=\"middle\">" +
           xml_escape(options.x_label) + "</text>\n";
  if (!options.y_label.empty())
    svg += "<text transform=\"translate(18 " + num(mid_y) + ") rotate(-90)\" text-anchor=\"middle\">" +
           xml_escape(options.y_label) + "</text>\n";
  const std::string area = "<rect x=\"" + num(f.left) + "\" y=\"" + num(f.top) + "\" width=\"" +
                           num(f.right - f.left) + "\" height=\"" + num(f.bottom - f.top) +
                           "\" fill=\"none\" stroke=\"#333\"/>\n";

  // The usable points of each series, in pixels.
  std::vector<std::vector<std::pair<double, double>>> points(series.size());
  size_t total = 0;
  for (size_t s = 0; s < series.size(); ++s) {
    for (size_t i = 0; i < series[s].x.size(); ++i)
      if (usable(series[s].x[i], f.log_x) && usable(series[s].y[i], f.log_y))
        points[s].emplace_back(f.px(series[s].x[i]), f.py(series[s].y[i]));
    total += points[s].size();
  }
  if (total == 0) {
    svg += area + "<text x=\"" + num(mid_x) + "\" y=\"" + num(mid_y) +
           "\" text-anchor=\"middle\" fill=\"#666\">no data</text>\n</svg>\n";
    return svg;
  }

  // Grid lines and tick labels, then the frame over them.
  std::string grid = "<g stroke=\"#e4e4e4\">\n", labels = "<g fill=\"#333\">\n";
  for (double t : nice_ticks(f.x_min, f.x_max, f.log_x, kTickTarget)) {
    const std::string x = num(f.px(t));
    grid += "<line x1=\"" + x + "\" y1=\"" + num(f.top) + "\" x2=\"" + x + "\" y2=\"" + num(f.bottom) + "\"/>\n";
    labels += "<text x=\"" + x + "\" y=\"" + num(f.bottom + 16) + "\" text-anchor=\"middle\">" +
              xml_escape(tick_label(t, f.log_x)) + "</text>\n";
  }
  for (double t : nice_ticks(f.y_min, f.y_max, f.log_y, kTickTarget)) {
    const std::string y = num(f.py(t));
    grid += "<line x1=\"" + num(f.left) + "\" y1=\"" + y + "\" x2=\"" + num(f.right) + "\" y2=\"" + y + "\"/>\n";
    labels += "<text x=\"" + num(f.left - 6) + "\" y=\"" + num(f.py(t) + 4) + "\" text-anchor=\"end\">" +
              xml_escape(tick_label(t, f.log_y)) + "</text>\n";
  }
  svg += grid + "</g>\n" + labels + "</g>\n" + area;

  std::vector<std::pair<std::string, std::string>> legend;  // name, colour
  for (size_t s = 0; s < series.size(); ++s) {
    const PlotSeries& ser = series[s];
    const std::string colour = xml_escape(ser.colour.empty() ? kPalette[s % std::size(kPalette)] : ser.colour);
    if (!ser.name.empty()) legend.emplace_back(ser.name, colour);
    if (ser.line && points[s].size() > 1) {
      svg += "<polyline fill=\"none\" stroke=\"" + colour + "\" stroke-width=\"1.5\" points=\"";
      for (size_t i = 0; i < points[s].size(); ++i) {
        if (i) svg += ' ';
        svg += num(points[s][i].first);
        svg += ',';
        svg += num(points[s][i].second);
      }
      svg += "\"/>\n";
    }
    if (ser.markers || (points[s].size() == 1)) {
      svg += "<g fill=\"" + colour + "\">\n";
      for (const auto& [x, y] : points[s])
        svg += "<circle cx=\"" + num(x) + "\" cy=\"" + num(y) + "\" r=\"3\"/>\n";
      svg += "</g>\n";
    }
  }

  // The legend, in a corner of the plot area (about 7 pixels per character).
  if (!legend.empty()) {
    size_t chars = 0;
    for (const auto& entry : legend) chars = std::max(chars, entry.first.size());
    const double lw = 36 + 7.0 * double(chars), lh = 8 + 18.0 * double(legend.size());
    using Corner = PlotOptions::Corner;
    const bool left = options.legend == Corner::UpperLeft || options.legend == Corner::LowerLeft;
    const bool lower = options.legend == Corner::LowerRight || options.legend == Corner::LowerLeft;
    const double lx = left ? f.left + 8 : f.right - lw - 8, ly = lower ? f.bottom - lh - 8 : f.top + 8;
    svg += "<g>\n<rect x=\"" + num(lx) + "\" y=\"" + num(ly) + "\" width=\"" + num(lw) + "\" height=\"" + num(lh) +
           "\" fill=\"white\" fill-opacity=\"0.85\" stroke=\"#999\"/>\n";
    for (size_t i = 0; i < legend.size(); ++i) {
      const double y = ly + 13 + 18.0 * double(i);
      svg += "<line x1=\"" + num(lx + 6) + "\" y1=\"" + num(y) + "\" x2=\"" + num(lx + 24) + "\" y2=\"" + num(y) +
             "\" stroke=\"" + legend[i].second + "\" stroke-width=\"2\"/>\n";
      svg += "<text x=\"" + num(lx + 30) + "\" y=\"" + num(y + 4) + "\">" + xml_escape(legend[i].first) + "</text>\n";
    }
    svg += "</g>\n";
  }
  return svg + "</svg>\n";
}

}  // namespace btfkit::render
