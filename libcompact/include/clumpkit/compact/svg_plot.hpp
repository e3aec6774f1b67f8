// SPDX-License-Identifier: GPL-3.0-or-later
// Small, dependency-free SVG line plots for reports people would rather look at than read.
#pragma once

#include <string>
#include <vector>

namespace clumpkit::compact {

struct PlotSeries {
  std::string label;
  std::vector<double> x, y;
  bool markers = true;  ///< draw a dot at each point
};

struct PlotOptions {
  std::string title, x_label, y_label;
  bool log_x = false, log_y = false;  ///< logarithmic axes (non-positive values are skipped)
  int width = 720, height = 460;
};

/// A complete SVG document with axes, ticks, grid, one polyline per series and a legend.
std::string svgLinePlot(const std::vector<PlotSeries>& series, const PlotOptions& options);

/// Several plots stacked vertically in one SVG document (for example IoU, Hausdorff and seconds
/// against sphere count).
std::string svgStackedPlots(const std::vector<std::vector<PlotSeries>>& panels,
                            const std::vector<PlotOptions>& options);

}  // namespace clumpkit::compact
