// SPDX-License-Identifier: GPL-3.0-or-later
#include "clumpkit/compact/svg_plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

namespace clumpkit::compact {

namespace {

const char* const kColors[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd",
                               "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};

std::string escape(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string fmt(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.2f", v);
  return buffer;
}

std::string label(double v) {
  char buffer[32];
  if (v != 0 && (std::fabs(v) >= 1e5 || std::fabs(v) < 1e-3))
    std::snprintf(buffer, sizeof buffer, "%.0e", v);
  else
    std::snprintf(buffer, sizeof buffer, "%g", v);
  return buffer;
}

// One axis: data range, transform to [0,1] and tick positions.
struct Axis {
  bool log = false;
  double lo = 0, hi = 1;

  bool usable(double v) const { return std::isfinite(v) && (!log || v > 0); }
  double t(double v) const { return log ? (std::log10(v) - lo) / (hi - lo) : (v - lo) / (hi - lo); }

  void fit(double min_value, double max_value) {
    if (!(min_value <= max_value)) min_value = log ? 1 : 0, max_value = log ? 10 : 1;
    if (log) {
      lo = std::floor(std::log10(min_value) + 1e-9);
      hi = std::ceil(std::log10(max_value) - 1e-9);
      if (hi <= lo) hi = lo + 1;
    } else {
      if (max_value == min_value) {
        const double pad = min_value == 0 ? 1.0 : 0.1 * std::fabs(min_value);
        min_value -= pad, max_value += pad;
      }
      const double step = niceStep(max_value - min_value);
      lo = std::floor(min_value / step + 1e-9) * step;
      hi = std::ceil(max_value / step - 1e-9) * step;
    }
  }

  static double niceStep(double range) {
    const double raw = range / 5.0;
    const double power = std::pow(10.0, std::floor(std::log10(raw)));
    const double f = raw / power;
    return (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10) * power;
  }

  std::vector<double> ticks() const {
    std::vector<double> out;
    if (log) {
      const int decades = static_cast<int>(hi - lo);
      for (int e = static_cast<int>(lo); e <= static_cast<int>(hi); ++e) {
        const double base = std::pow(10.0, e);
        out.push_back(base);
        if (decades <= 2 && e < static_cast<int>(hi)) out.push_back(2 * base), out.push_back(5 * base);
      }
    } else {
      const double step = niceStep(hi - lo);
      for (double v = lo; v <= hi + 0.5 * step; v += step)
        out.push_back(std::fabs(v) < 1e-12 * step ? 0.0 : v);
    }
    return out;
  }
};

// The plot's elements, drawn in a width x height box with its top-left corner at (0, top).
std::string renderPlot(const std::vector<PlotSeries>& series, const PlotOptions& o, int top) {
  const double left = 78, right = 170, upper = 40, lower = 56;
  const double pw = std::max(50.0, o.width - left - right), ph = std::max(50.0, o.height - upper - lower);
  const double x0 = left, y0 = top + upper;

  Axis ax, ay;
  ax.log = o.log_x, ay.log = o.log_y;
  double xmin = std::numeric_limits<double>::infinity(), xmax = -xmin, ymin = xmin, ymax = -xmin;
  for (const auto& s : series)
    for (std::size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i)
      if (ax.usable(s.x[i]) && ay.usable(s.y[i])) {
        xmin = std::min(xmin, s.x[i]), xmax = std::max(xmax, s.x[i]);
        ymin = std::min(ymin, s.y[i]), ymax = std::max(ymax, s.y[i]);
      }
  const bool empty = !(xmin <= xmax);
  ax.fit(xmin, xmax);
  ay.fit(ymin, ymax);
  auto px = [&](double v) { return x0 + pw * ax.t(v); };
  auto py = [&](double v) { return y0 + ph * (1.0 - ay.t(v)); };

  std::string out;
  out += "<rect x=\"0\" y=\"" + std::to_string(top) + "\" width=\"" + std::to_string(o.width) +
         "\" height=\"" + std::to_string(o.height) + "\" fill=\"white\"/>\n";
  out += "<text x=\"" + fmt(x0 + pw / 2) + "\" y=\"" + fmt(top + 24.0) +
         "\" text-anchor=\"middle\" font-size=\"16\" font-weight=\"bold\">" + escape(o.title) + "</text>\n";
  // Grid and ticks.
  for (double v : ax.ticks()) {
    const double x = px(v);
    out += "<line x1=\"" + fmt(x) + "\" y1=\"" + fmt(y0) + "\" x2=\"" + fmt(x) + "\" y2=\"" + fmt(y0 + ph) +
           "\" stroke=\"#e0e0e0\"/>\n";
    out += "<text x=\"" + fmt(x) + "\" y=\"" + fmt(y0 + ph + 18) +
           "\" text-anchor=\"middle\" font-size=\"12\">" + label(v) + "</text>\n";
  }
  for (double v : ay.ticks()) {
    const double y = py(v);
    out += "<line x1=\"" + fmt(x0) + "\" y1=\"" + fmt(y) + "\" x2=\"" + fmt(x0 + pw) + "\" y2=\"" + fmt(y) +
           "\" stroke=\"#e0e0e0\"/>\n";
    out += "<text x=\"" + fmt(x0 - 6) + "\" y=\"" + fmt(y + 4) + "\" text-anchor=\"end\" font-size=\"12\">" +
           label(v) + "</text>\n";
  }
  out += "<rect x=\"" + fmt(x0) + "\" y=\"" + fmt(y0) + "\" width=\"" + fmt(pw) + "\" height=\"" + fmt(ph) +
         "\" fill=\"none\" stroke=\"black\"/>\n";
  out += "<text x=\"" + fmt(x0 + pw / 2) + "\" y=\"" + fmt(y0 + ph + 42) +
         "\" text-anchor=\"middle\" font-size=\"13\">" + escape(o.x_label) + "</text>\n";
  out += "<text transform=\"translate(" + fmt(18) + "," + fmt(y0 + ph / 2) +
         ") rotate(-90)\" text-anchor=\"middle\" font-size=\"13\">" + escape(o.y_label) + "</text>\n";
  if (empty)
    out += "<text x=\"" + fmt(x0 + pw / 2) + "\" y=\"" + fmt(y0 + ph / 2) +
           "\" text-anchor=\"middle\" font-size=\"14\" fill=\"#888\">no data</text>\n";

  // Series and legend.
  for (std::size_t k = 0; k < series.size(); ++k) {
    const auto& s = series[k];
    const char* color = kColors[k % (sizeof kColors / sizeof kColors[0])];
    std::string points;
    std::string markers;
    for (std::size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i) {
      if (!ax.usable(s.x[i]) || !ay.usable(s.y[i])) continue;
      const std::string p = fmt(px(s.x[i])) + "," + fmt(py(s.y[i]));
      points += (points.empty() ? "" : " ") + p;
      if (s.markers)
        markers += "<circle cx=\"" + fmt(px(s.x[i])) + "\" cy=\"" + fmt(py(s.y[i])) + "\" r=\"3\" fill=\"" +
                   color + "\"/>\n";
    }
    if (!points.empty())
      out += "<polyline fill=\"none\" stroke=\"" + std::string(color) + "\" stroke-width=\"2\" points=\"" +
             points + "\"/>\n" + markers;
    const double ly = y0 + 14 + 20.0 * static_cast<double>(k);
    out += "<line x1=\"" + fmt(x0 + pw + 12) + "\" y1=\"" + fmt(ly - 4) + "\" x2=\"" + fmt(x0 + pw + 36) +
           "\" y2=\"" + fmt(ly - 4) + "\" stroke=\"" + color + "\" stroke-width=\"2\"/>\n";
    out += "<text x=\"" + fmt(x0 + pw + 42) + "\" y=\"" + fmt(ly) + "\" font-size=\"12\">" + escape(s.label) +
           "</text>\n";
  }
  return out;
}

std::string document(int width, int height, const std::string& body) {
  return "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" +
         std::to_string(width) + "\" height=\"" + std::to_string(height) + "\" viewBox=\"0 0 " +
         std::to_string(width) + " " + std::to_string(height) + "\" font-family=\"sans-serif\">\n" + body +
         "</svg>\n";
}

}  // namespace

std::string svgLinePlot(const std::vector<PlotSeries>& series, const PlotOptions& options) {
  return document(options.width, options.height, renderPlot(series, options, 0));
}

std::string svgStackedPlots(const std::vector<std::vector<PlotSeries>>& panels,
                            const std::vector<PlotOptions>& options) {
  int width = 0, height = 0;
  std::string body;
  for (std::size_t i = 0; i < panels.size(); ++i) {
    const PlotOptions o = i < options.size() ? options[i] : PlotOptions{};
    body += renderPlot(panels[i], o, height);
    width = std::max(width, o.width);
    height += o.height;
  }
  return document(std::max(width, 1), std::max(height, 1), body);
}

}  // namespace clumpkit::compact
