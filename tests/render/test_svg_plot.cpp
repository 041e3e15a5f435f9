// The report's SVG charts (render/svg_plot): the data-to-pixel mapping against its closed form,
// 1-2-5 ticks covering the range, escaping, skipped points, log axes with values <= 0, and that
// every document is well-formed XML.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <regex>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "render/svg_plot.hpp"

using namespace btfkit;
using namespace btfkit::render;

namespace {

// A small well-formedness check: tags balance, attribute values are quoted and hold no '<', every
// '&' starts one of the five predefined entities or a character reference, one root element.
// Returns "" when well-formed, else what is wrong.
std::string xml_problem(const std::string& doc) {
  const std::regex entity("&(amp|lt|gt|quot|apos|#[0-9]+|#x[0-9a-fA-F]+);");
  auto check_amps = [&](const std::string& text) -> std::string {
    for (size_t a = text.find('&'); a != std::string::npos; a = text.find('&', a + 1))
      if (!std::regex_search(text.substr(a, 12), entity, std::regex_constants::match_continuous))
        return "a bare '&' in \"" + text + "\"";
    return "";
  };
  std::vector<std::string> open;
  int roots = 0;
  size_t i = 0;
  while (i < doc.size()) {
    if (doc[i] != '<') {
      const size_t next = doc.find('<', i);
      const std::string text = doc.substr(i, next - i);
      if (text.find('>') != std::string::npos) return "a bare '>' in text \"" + text + "\"";
      if (auto p = check_amps(text); !p.empty()) return p;
      if (open.empty() && text.find_first_not_of(" \t\r\n") != std::string::npos) return "text outside the root";
      i = next == std::string::npos ? doc.size() : next;
      continue;
    }
    if (doc.compare(i, 4, "<!--") == 0) {
      const size_t end = doc.find("-->", i);
      if (end == std::string::npos) return "an unclosed comment";
      i = end + 3;
      continue;
    }
    // A tag: find its end outside quoted attribute values.
    size_t j = i + 1;
    char quote = 0;
    for (; j < doc.size(); ++j) {
      if (quote) {
        if (doc[j] == quote) quote = 0;
        else if (doc[j] == '<') return "a '<' inside an attribute value";
      } else if (doc[j] == '"' || doc[j] == '\'') {
        quote = doc[j];
      } else if (doc[j] == '>') {
        break;
      }
    }
    if (j >= doc.size()) return "an unterminated tag";
    const std::string tag = doc.substr(i + 1, j - i - 1);
    if (auto p = check_amps(tag); !p.empty()) return p;
    i = j + 1;
    static const std::regex name_re("^/?([A-Za-z_][A-Za-z0-9_.:-]*)");
    std::smatch m;
    if (!std::regex_search(tag, m, name_re)) return "a tag without a name: <" + tag + ">";
    const std::string name = m[1];
    if (tag[0] == '/') {
      if (open.empty() || open.back() != name) return "</" + name + "> closes " + (open.empty() ? "nothing" : "<" + open.back() + ">");
      open.pop_back();
      continue;
    }
    // Attributes: name="value" pairs only.
    static const std::regex attrs_re(R"(^[A-Za-z_][A-Za-z0-9_.:-]*(\s+[A-Za-z_][A-Za-z0-9_.:-]*\s*=\s*("[^"]*"|'[^']*'))*\s*/?$)");
    if (!std::regex_match(tag, attrs_re)) return "malformed attributes in <" + tag + ">";
    if (open.empty() && ++roots > 1) return "more than one root element";
    if (tag.back() != '/') open.push_back(name);
  }
  if (!open.empty()) return "<" + open.back() + "> is never closed";
  return roots == 1 ? "" : "no root element";
}

// The coordinate pairs of every polyline, in order.
std::vector<std::vector<std::pair<double, double>>> polylines(const std::string& svg) {
  std::vector<std::vector<std::pair<double, double>>> lines;
  const std::regex poly("<polyline[^>]*points=\"([^\"]*)\"");
  for (auto it = std::sregex_iterator(svg.begin(), svg.end(), poly); it != std::sregex_iterator(); ++it) {
    lines.emplace_back();
    const std::string pts = (*it)[1];
    const std::regex pair(R"(([-0-9.e+]+),([-0-9.e+]+))");
    for (auto p = std::sregex_iterator(pts.begin(), pts.end(), pair); p != std::sregex_iterator(); ++p)
      lines.back().emplace_back(std::stod((*p)[1]), std::stod((*p)[2]));
  }
  return lines;
}

size_t count(const std::string& s, const std::string& what) {
  size_t n = 0;
  for (size_t a = s.find(what); a != std::string::npos; a = s.find(what, a + 1)) ++n;
  return n;
}

// A tick step is 1, 2 or 5 x 10^k.
bool is_125(double step) {
  const double mantissa = step / std::pow(10.0, std::floor(std::log10(step) + 1e-9));
  return std::fabs(mantissa - 1) < 1e-9 || std::fabs(mantissa - 2) < 1e-9 || std::fabs(mantissa - 5) < 1e-9;
}

const double kNaN = std::numeric_limits<double>::quiet_NaN();
const double kInf = std::numeric_limits<double>::infinity();

}  // namespace

TEST_CASE("the frame maps data to pixels by the closed form, linear and log", "[svg]") {
  PlotFrame f;
  f.x_min = -2, f.x_max = 6, f.y_min = 10, f.y_max = 30;
  f.left = 60, f.right = 620, f.top = 16, f.bottom = 330;
  for (double x : {-2.0, 0.0, 1.5, 6.0, 9.0})
    CHECK(f.px(x) == Approx(60 + (x + 2) / 8 * 560));
  for (double y : {10.0, 17.0, 30.0})
    CHECK(f.py(y) == Approx(330 - (y - 10) / 20 * 314));
  CHECK(f.px(-2) == Approx(f.left));
  CHECK(f.py(30) == Approx(f.top));

  f.log_x = f.log_y = true;
  f.x_min = 1e-2, f.x_max = 1e3, f.y_min = 1, f.y_max = 1e4;
  for (double x : {1e-2, 0.05, 1.0, 333.0, 1e3})
    CHECK(f.px(x) == Approx(60 + (std::log10(x) + 2) / 5 * 560));
  for (double y : {1.0, 42.0, 1e4})
    CHECK(f.py(y) == Approx(330 - std::log10(y) / 4 * 314));
  CHECK(f.px(std::sqrt(1e-2 * 1e3)) == Approx((f.left + f.right) / 2));  // geometric mean at the middle
  CHECK(std::isnan(f.px(0)));
  CHECK(std::isnan(f.py(-1)));
}

TEST_CASE("ticks are 1-2-5 multiples covering the frame, decades on log axes", "[svg]") {
  const std::vector<std::pair<double, double>> ranges = {
      {0, 1}, {0.3, 0.93}, {-17, 243}, {1e-6, 3.3e-6}, {-0.004, -0.001}, {12345, 12346}, {7, 7}, {0, 0}};
  for (const auto& [lo, hi] : ranges) {
    INFO("data in [" << lo << ", " << hi << "]");
    const PlotFrame f = plot_frame({{"s", {lo, hi}, {lo, hi}, "", true, false}}, {});
    CHECK(f.x_min <= lo);
    CHECK(f.x_max >= hi);
    CHECK(f.x_max > f.x_min);
    const std::vector<double> t = nice_ticks(f.x_min, f.x_max, false);
    REQUIRE(t.size() >= 2);
    CHECK(t.size() <= 7);
    const double step = t[1] - t[0], eps = 1e-9 * step;
    CHECK(is_125(step));
    for (size_t k = 1; k < t.size(); ++k) CHECK(std::fabs(t[k] - t[k - 1] - step) < 1e3 * eps);
    for (double v : t) CHECK(std::fabs(v / step - std::round(v / step)) < 1e-6);  // multiples of the step
    // The frame ends on ticks, so the ticks cover the data.
    CHECK(t.front() == Approx(f.x_min).margin(eps));
    CHECK(t.back() == Approx(f.x_max).margin(eps));
  }
  // Log axes: the frame is whole decades, ticks at each (or every 2nd, 5th... of many).
  PlotOptions log;
  log.log_x = true;
  const PlotFrame f = plot_frame({{"s", {0.03, 470}, {1, 2}, "", true, false}}, log);
  CHECK(f.x_min == Approx(0.01));
  CHECK(f.x_max == Approx(1000));
  const std::vector<double> t = nice_ticks(f.x_min, f.x_max, true);
  REQUIRE(t.size() == 6);
  for (size_t k = 0; k < t.size(); ++k) CHECK(t[k] == Approx(std::pow(10.0, double(k) - 2)));
  const std::vector<double> many = nice_ticks(1e-20, 1e20, true);
  CHECK(many.size() == 9);  // 40 decades: every 5th
  CHECK(many.front() == Approx(1e-20));
  CHECK(many.back() == Approx(1e20));
  CHECK(many[1] / many[0] == Approx(1e5));
}

TEST_CASE("the document is a well-formed standalone SVG with escaped text", "[svg]") {
  PlotOptions o;
  o.title = "Error <vs> size & \"rank\"";
  o.x_label = "texels' share";
  o.y_label = "RMS & max";
  o.width = 800, o.height = 400;
  const std::vector<PlotSeries> s = {{"PCA <baseline>", {1, 2, 3, 4}, {4, 3, 2.5, 2}, "", true, true},
                                     {"TT & \"HOOI\"", {1, 2, 3, 4}, {3, 2, 1.5, 1.2}, "#d62728", true, false}};
  const std::string svg = svg_plot(s, o);
  INFO(svg);
  CHECK(xml_problem(svg) == "");
  CHECK(svg.rfind("<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"800\" height=\"400\" viewBox=\"0 0 800 400\"", 0) == 0);
  CHECK(svg.find("Error &lt;vs&gt; size &amp; &quot;rank&quot;") != std::string::npos);
  CHECK(svg.find("texels&apos; share") != std::string::npos);
  CHECK(svg.find("PCA &lt;baseline&gt;") != std::string::npos);
  CHECK(svg.find("TT &amp; &quot;HOOI&quot;") != std::string::npos);
  CHECK(svg.find("<vs>") == std::string::npos);
  CHECK(count(svg, "<polyline") == 2);
  CHECK(count(svg, "<circle") == 4);  // markers on the first series only
  CHECK(svg.find("stroke=\"#d62728\"") != std::string::npos);

  // The polyline's points are the frame's mapping of the data.
  const PlotFrame f = plot_frame(s, o);
  const auto lines = polylines(svg);
  REQUIRE(lines.size() == 2);
  REQUIRE(lines[1].size() == 4);
  for (size_t i = 0; i < 4; ++i) {
    CHECK(lines[1][i].first == Approx(f.px(s[1].x[i])).margin(0.01));
    CHECK(lines[1][i].second == Approx(f.py(s[1].y[i])).margin(0.01));
  }

  CHECK(xml_escape("a&b<c>d\"e'f") == "a&amp;b&lt;c&gt;d&quot;e&apos;f");
  CHECK(xml_escape(std::string("bell\x07" "end")) == "bell?end");
  CHECK(xml_problem("<a><b></a></b>") != "");  // the checker itself can fail
  CHECK(xml_problem("<a x=\"1 & 2\"/>") != "");
}

TEST_CASE("NaN and infinite points are skipped", "[svg]") {
  const PlotSeries s{"s", {0, 1, 2, kNaN, 4, 5, 6}, {1, kInf, 3, 4, 5, -kInf, 7}, "", true, false};
  const std::string svg = svg_plot({s}, {});
  CHECK(xml_problem(svg) == "");
  const auto lines = polylines(svg);
  REQUIRE(lines.size() == 1);
  CHECK(lines[0].size() == 4);  // x = 0, 2, 4, 6
  const PlotFrame f = plot_frame({s}, {});
  CHECK(f.y_min <= 1);
  CHECK(f.y_max >= 7);
  CHECK(f.y_max < 100);  // the infinities did not widen it
  CHECK(svg.find("nan") == std::string::npos);
  CHECK(svg.find("inf") == std::string::npos);
}

TEST_CASE("a log axis skips values <= 0, and with none left says no data", "[svg]") {
  PlotOptions o;
  o.log_y = true;
  o.title = "log";
  const PlotSeries s{"s", {1, 2, 3, 4, 5}, {-1, 0, 10, 100, 0.5}, "", true, false};
  const std::string svg = svg_plot({s}, o);
  CHECK(xml_problem(svg) == "");
  const auto lines = polylines(svg);
  REQUIRE(lines.size() == 1);
  CHECK(lines[0].size() == 3);
  const PlotFrame f = plot_frame({s}, o);
  CHECK(f.y_min == Approx(0.1));
  CHECK(f.y_max == Approx(100));

  const PlotSeries none{"none", {1, 2}, {0, -3}, "", true, true};
  const std::string empty = svg_plot({none}, o);
  CHECK(xml_problem(empty) == "");
  CHECK(empty.find(">no data</text>") != std::string::npos);
  CHECK(count(empty, "<polyline") == 0);
  CHECK(count(empty, "<circle") == 0);
  CHECK(xml_problem(svg_plot({}, {})) == "");
  CHECK(svg_plot({}, {}).find("no data") != std::string::npos);
}

TEST_CASE("equal minimum and maximum still give a frame with ticks", "[svg]") {
  for (double v : {0.0, 5.0, -3e-7}) {
    INFO("all values " << v);
    const PlotSeries s{"flat", {1, 2, 3}, {v, v, v}, "", true, false};
    const PlotFrame f = plot_frame({s}, {});
    CHECK(f.y_min < v);
    CHECK(f.y_max > v);
    CHECK(std::isfinite(f.py(v)));
    CHECK(nice_ticks(f.y_min, f.y_max, false).size() >= 2);
    CHECK(xml_problem(svg_plot({s}, {})) == "");
  }
  PlotOptions o;
  o.log_x = true;
  const PlotFrame f = plot_frame({{"one", {100}, {2}, "", true, false}}, o);
  CHECK(f.x_min == Approx(10));
  CHECK(f.x_max == Approx(1000));
  const std::string svg = svg_plot({{"one", {100}, {2}, "", true, false}}, o);
  CHECK(count(svg, "<circle") == 1);  // a lone point is drawn as a marker
}

TEST_CASE("series of mismatched lengths and bad sizes are errors", "[svg]") {
  PlotOptions o;
  o.title = "model error";
  const PlotSeries s{"HOOI", {1, 2, 3}, {1, 2}, "", true, false};
  CHECK_THROWS_MATCHES(svg_plot({s}, o), Error,
                       Catch::Message("plot \"model error\": series \"HOOI\" has 3 x values but 2 y values"));
  o.width = 10;
  CHECK_THROWS_WITH(svg_plot({}, o), Catch::Contains("width and height must be in [160, 10000]"));
}

TEST_CASE("the legend goes in the corner asked for, inside the plot area", "[svg]") {
  const std::vector<PlotSeries> s{{"a series", {1, 2, 3}, {1, 4, 9}, "", true, false}};
  PlotOptions o;
  const PlotFrame f = plot_frame(s, o);
  const std::regex box(R"re(<rect x="([0-9.]+)" y="([0-9.]+)" width="([0-9.]+)" height="([0-9.]+)" fill="white" fill-opacity)re");
  for (const auto corner : {PlotOptions::Corner::UpperRight, PlotOptions::Corner::UpperLeft,
                            PlotOptions::Corner::LowerRight, PlotOptions::Corner::LowerLeft}) {
    o.legend = corner;
    const std::string svg = svg_plot(s, o);
    std::smatch m;
    REQUIRE(std::regex_search(svg, m, box));
    const double x = std::stod(m[1]), y = std::stod(m[2]), w = std::stod(m[3]), h = std::stod(m[4]);
    const bool left = corner == PlotOptions::Corner::UpperLeft || corner == PlotOptions::Corner::LowerLeft;
    const bool lower = corner == PlotOptions::Corner::LowerRight || corner == PlotOptions::Corner::LowerLeft;
    CHECK(x == Approx(left ? f.left + 8 : f.right - w - 8).margin(0.01));
    CHECK(y == Approx(lower ? f.bottom - h - 8 : f.top + 8).margin(0.01));
  }
}
