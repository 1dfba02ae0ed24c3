#include "jobs/svg_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

namespace wheelsight::jobs {
namespace {

bool Finite(double v) { return std::isfinite(v); }

// Data range of the finite values, or [0, 1] when there are none.
void Range(const std::vector<PlotSeries>& series, bool use_x, double* lo, double* hi) {
  *lo = std::numeric_limits<double>::infinity();
  *hi = -std::numeric_limits<double>::infinity();
  for (const auto& s : series) {
    const size_t n = std::min(s.x.size(), s.y.size());
    for (size_t i = 0; i < n; ++i) {
      if (!Finite(s.x[i]) || !Finite(s.y[i])) continue;
      const double v = use_x ? s.x[i] : s.y[i];
      *lo = std::min(*lo, v);
      *hi = std::max(*hi, v);
    }
  }
  if (!Finite(*lo)) {
    *lo = 0.0;
    *hi = 1.0;
  }
}

}  // namespace

const std::vector<std::string>& PlotPalette() {
  static const std::vector<std::string> palette = {"#0072B2", "#D55E00", "#009E73", "#CC79A7",
                                                   "#E69F00", "#56B4E9", "#000000", "#F0E442"};
  return palette;
}

std::string HtmlEscape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string FormatNumber(double value, int significant) {
  if (!std::isfinite(value)) return std::isnan(value) ? "nan" : (value > 0 ? "inf" : "-inf");
  if (value == 0.0) return "0";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*g", significant, value);
  return buffer;
}

std::vector<double> NiceTicks(double lo, double hi, int target) {
  if (!(hi > lo)) {
    const double pad = std::max(1e-9, std::abs(lo) * 0.5 + (lo == 0.0 ? 0.5 : 0.0));
    lo -= pad;
    hi += pad;
  }
  target = std::max(2, target);
  const double raw = (hi - lo) / target;
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  double step = magnitude;
  for (const double m : {1.0, 2.0, 5.0, 10.0}) {
    step = m * magnitude;
    if (step >= raw) break;
  }
  // Ticks as k * m * 10^e computed so that 0.6 is 6 / 10, not 3 * 0.2 (exact decimal spelling).
  const double m = step / magnitude;
  const double exponent = std::round(std::log10(magnitude));
  const double scale = std::pow(10.0, std::abs(exponent));
  auto tick = [&](long long k) {
    return exponent < 0 ? static_cast<double>(k) * m / scale : static_cast<double>(k) * m * scale;
  };
  std::vector<double> ticks;
  const long long first = static_cast<long long>(std::floor(lo / step + 1e-9));
  for (long long k = first; tick(k) <= hi + step * 0.999; ++k) {
    ticks.push_back(tick(k) == 0.0 ? 0.0 : tick(k));
    if (ticks.size() > 100) break;
  }
  return ticks;
}

std::string SvgLinePlot(const std::vector<PlotSeries>& series, const PlotOptions& options) {
  double x_lo, x_hi, y_lo, y_hi;
  Range(series, true, &x_lo, &x_hi);
  Range(series, false, &y_lo, &y_hi);
  if (options.identity_line) {
    x_lo = y_lo = std::min(x_lo, y_lo);
    x_hi = y_hi = std::max(x_hi, y_hi);
  }
  const std::vector<double> x_ticks = NiceTicks(options.x_min.value_or(x_lo), options.x_max.value_or(x_hi), 6);
  const std::vector<double> y_ticks = NiceTicks(options.y_min.value_or(y_lo), options.y_max.value_or(y_hi), 5);
  const double x0 = options.x_min.value_or(x_ticks.front()), x1 = options.x_max.value_or(x_ticks.back());
  const double y0 = options.y_min.value_or(y_ticks.front()), y1 = options.y_max.value_or(y_ticks.back());

  const int w = options.width_px, h = options.height_px;
  const int left = 62, right = 14, top = options.title.empty() ? 14 : 30;
  const int legend_rows = static_cast<int>(series.size());
  const int bottom = 44 + 16 * ((legend_rows + 1) / 2);
  const double pw = w - left - right, ph = h - top - bottom;
  auto sx = [&](double x) { return left + (x1 > x0 ? (x - x0) / (x1 - x0) : 0.5) * pw; };
  auto sy = [&](double y) { return top + ph - (y1 > y0 ? (y - y0) / (y1 - y0) : 0.5) * ph; };
  auto n = [](double v) { return FormatNumber(v, 6); };

  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"plot\" width=\"" << w << "\" height=\"" << h
    << "\" viewBox=\"0 0 " << w << " " << h << "\" font-family=\"sans-serif\" font-size=\"11\">\n";
  s << "<rect x=\"0\" y=\"0\" width=\"" << w << "\" height=\"" << h << "\" fill=\"#ffffff\"/>\n";
  if (!options.title.empty()) {
    s << "<text x=\"" << w / 2 << "\" y=\"18\" text-anchor=\"middle\" font-size=\"13\" font-weight=\"bold\">"
      << HtmlEscape(options.title) << "</text>\n";
  }
  // Grid and ticks.
  for (const double t : x_ticks) {
    if (t < x0 - 1e-12 || t > x1 + 1e-12) continue;
    s << "<line x1=\"" << n(sx(t)) << "\" y1=\"" << top << "\" x2=\"" << n(sx(t)) << "\" y2=\"" << n(top + ph)
      << "\" stroke=\"#e4e4e4\"/>\n";
    s << "<text x=\"" << n(sx(t)) << "\" y=\"" << n(top + ph + 14) << "\" text-anchor=\"middle\">" << n(t)
      << "</text>\n";
  }
  for (const double t : y_ticks) {
    if (t < y0 - 1e-12 || t > y1 + 1e-12) continue;
    s << "<line x1=\"" << left << "\" y1=\"" << n(sy(t)) << "\" x2=\"" << n(left + pw) << "\" y2=\"" << n(sy(t))
      << "\" stroke=\"#e4e4e4\"/>\n";
    s << "<text x=\"" << left - 5 << "\" y=\"" << n(sy(t) + 4) << "\" text-anchor=\"end\">" << n(t) << "</text>\n";
  }
  s << "<rect x=\"" << left << "\" y=\"" << top << "\" width=\"" << n(pw) << "\" height=\"" << n(ph)
    << "\" fill=\"none\" stroke=\"#444\"/>\n";
  s << "<text x=\"" << n(left + pw / 2) << "\" y=\"" << n(top + ph + 30) << "\" text-anchor=\"middle\">"
    << HtmlEscape(options.x_label) << "</text>\n";
  s << "<text transform=\"translate(14," << n(top + ph / 2) << ") rotate(-90)\" text-anchor=\"middle\">"
    << HtmlEscape(options.y_label) << "</text>\n";
  if (options.identity_line) {
    const double a = std::max(x0, y0), b = std::min(x1, y1);
    if (b > a) {
      s << "<line x1=\"" << n(sx(a)) << "\" y1=\"" << n(sy(a)) << "\" x2=\"" << n(sx(b)) << "\" y2=\"" << n(sy(b))
        << "\" stroke=\"#999\" stroke-dasharray=\"4 3\"/>\n";
    }
  }
  // Series, clipped to the plot area.
  s << "<clipPath id=\"clip-" << HtmlEscape(options.id) << "\"><rect x=\"" << left << "\" y=\"" << top << "\" width=\"" << n(pw)
    << "\" height=\"" << n(ph) << "\"/></clipPath>\n";
  s << "<g clip-path=\"url(#clip-" << HtmlEscape(options.id) << ")\">\n";
  const auto& palette = PlotPalette();
  std::vector<std::string> colors;
  for (size_t k = 0; k < series.size(); ++k) {
    const PlotSeries& ps = series[k];
    const std::string color = ps.color.empty() ? palette[k % palette.size()] : ps.color;
    colors.push_back(color);
    const size_t count = std::min(ps.x.size(), ps.y.size());
    if (ps.lines) {
      std::string path;
      bool pen_down = false;
      for (size_t i = 0; i < count; ++i) {
        if (!Finite(ps.x[i]) || !Finite(ps.y[i])) {
          pen_down = false;
          continue;
        }
        path += (pen_down ? " L" : " M") + n(sx(ps.x[i])) + " " + n(sy(ps.y[i]));
        pen_down = true;
      }
      if (!path.empty()) {
        s << "<path d=\"" << path.substr(1) << "\" fill=\"none\" stroke=\"" << color << "\" stroke-width=\"1.8\""
          << (ps.dashed ? " stroke-dasharray=\"5 3\"" : "") << "/>\n";
      }
    }
    if (ps.markers) {
      for (size_t i = 0; i < count; ++i) {
        if (!Finite(ps.x[i]) || !Finite(ps.y[i])) continue;
        s << "<circle cx=\"" << n(sx(ps.x[i])) << "\" cy=\"" << n(sy(ps.y[i])) << "\" r=\"2.8\" fill=\"" << color
          << "\"/>\n";
      }
    }
  }
  s << "</g>\n";
  // Legend: two columns under the x label.
  for (size_t k = 0; k < series.size(); ++k) {
    const double lx = left + (k % 2) * (pw / 2), ly = top + ph + 46 + 16 * static_cast<double>(k / 2);
    s << "<rect x=\"" << n(lx) << "\" y=\"" << n(ly - 8) << "\" width=\"12\" height=\"8\" fill=\"" << colors[k]
      << "\"/>\n";
    s << "<text x=\"" << n(lx + 16) << "\" y=\"" << n(ly) << "\">" << HtmlEscape(series[k].label) << "</text>\n";
  }
  s << "</svg>\n";
  return s.str();
}

}  // namespace wheelsight::jobs
