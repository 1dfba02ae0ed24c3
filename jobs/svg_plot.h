// Plots as generated inline SVG (no scripts, no network): the report's and
// the studies' figures. Deterministic text for the same input.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace wheelsight::jobs {

struct PlotSeries {
  std::string label;
  std::vector<double> x, y;     // same length; a NaN y breaks the line and is not drawn
  bool lines = true;            // join consecutive points
  bool markers = true;          // a dot per point
  bool dashed = false;
  std::string color;            // "" = the next palette colour
};

struct PlotOptions {
  std::string title, x_label, y_label;
  int width_px = 560;
  int height_px = 340;
  // Axis limits; unset = from the data (padded to round ticks).
  std::optional<double> x_min, x_max, y_min, y_max;
  // Draws y = x (measured against true plots).
  bool identity_line = false;
  // Unique within the page: names the plot's clip path.
  std::string id = "plot";
};

// The qualitative palette used for series without a colour (Okabe & Ito 2008, colour-blind safe).
const std::vector<std::string>& PlotPalette();

// An <svg> element with axes, ticks, grid, the series and a legend.
std::string SvgLinePlot(const std::vector<PlotSeries>& series, const PlotOptions& options);

// About `target` round tick positions covering [lo, hi] (1, 2, 5 x 10^k steps).
std::vector<double> NiceTicks(double lo, double hi, int target);

// &, <, >, " and ' escaped for HTML text and attribute values.
std::string HtmlEscape(const std::string& text);

// Shortest round-trip-safe spelling of a number for SVG/CSV ("%.6g" style, no "-0").
std::string FormatNumber(double value, int significant = 6);

}  // namespace wheelsight::jobs
