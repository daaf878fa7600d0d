#pragma once
/// \file plot.h
/// Small 2D line plots written as PNG for `pliant report`: series of (x, y), shaded horizontal
/// bands, horizontal lines, vertical markers with labels, highlighted points, axis labels, ticks
/// at "nice" numbers and a title.
///
/// Design note. A plot is a plain spec (PlotSpec) rendered by one function into a cv::Mat with
/// OpenCV's own primitives (cv::polylines, cv::rectangle, cv::circle, cv::putText with
/// FONT_HERSHEY_SIMPLEX, cv::rotate for the y label) and written by cv::imwrite; the layout (where
/// the plot area is and which data range it shows) is returned so tests can check pixels against
/// the stated ranges. Data lines are drawn without anti-aliasing so every line pixel has exactly
/// the series colour (countable); only text is anti-aliased. Tick labels are printed with
/// std::to_chars (locale-independent). Non-finite values are skipped and break the line; a plot
/// with no finite point says "no data" in its plot area.
/// Rejected: a plotting library (matplotlib-cpp needs Python, gnuplot is a process and a
/// dependency) and SVG (reports must embed in Markdown viewers that do not render SVG from disk).

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "pliant/core/status.h"

namespace pliant::app {

/// An 8-bit colour, red/green/blue (converted to OpenCV's BGR order when drawn).
struct PlotColor {
  unsigned char r = 0, g = 0, b = 0;
  /// The colour as OpenCV's BGR scalar.
  cv::Scalar Bgr() const { return cv::Scalar(b, g, r); }
  bool operator==(const PlotColor& o) const { return r == o.r && g == o.g && b == o.b; }
};

/// A line through (x[i], y[i]) in order; non-finite points are skipped and break the line.
struct PlotSeries {
  std::vector<double> x;      ///< same length as y.
  std::vector<double> y;
  PlotColor color{31, 119, 180};
  int thickness = 2;          ///< line thickness (px), 1..8.
  int marker_radius = 0;      ///< > 0: a filled circle of this radius (px) at every point.
  std::string label;          ///< legend entry (empty: none).
};

/// A horizontal band y_min..y_max across the whole plot, filled (opaque, under the series).
struct PlotBand {
  double y_min = 0.0;
  double y_max = 0.0;
  PlotColor color{200, 235, 200};
  std::string label;
};

/// A horizontal line at y across the plot.
struct PlotHLine {
  double y = 0.0;
  PlotColor color{214, 39, 40};
  int thickness = 1;
  std::string label;
};

/// A vertical marker at x with a label at its top (in the first of three rows where it does not
/// overlap an earlier marker's label; left out when no row has room).
struct PlotMarker {
  double x = 0.0;
  PlotColor color{90, 90, 90};
  std::string label;
};

/// One point drawn on top of everything (a highlighted attempt): a filled or hollow circle.
struct PlotPoint {
  double x = 0.0;
  double y = 0.0;
  PlotColor color{255, 127, 14};
  int radius = 6;             ///< px.
  bool filled = true;
  std::string label;          ///< written next to the point.
};

/// What to draw. Ranges: automatic from the data (series, bands, lines, markers, points),
/// widened to nice tick numbers, unless fixed.
struct PlotSpec {
  int width = 900;            ///< image width (px), 200..4000.
  int height = 420;           ///< image height (px), 150..4000.
  std::string title;
  std::string x_label;
  std::string y_label;
  std::vector<PlotSeries> series;
  std::vector<PlotBand> bands;
  std::vector<PlotHLine> hlines;
  std::vector<PlotMarker> markers;
  std::vector<PlotPoint> points;
  bool fixed_x = false;       ///< use x_min..x_max as given (x_max > x_min).
  double x_min = 0.0, x_max = 1.0;
  bool fixed_y = false;       ///< use y_min..y_max as given (y_max > y_min).
  double y_min = 0.0, y_max = 1.0;
  bool y_from_zero = false;   ///< automatic y range includes 0.
  bool integer_x_ticks = false;  ///< x ticks on whole numbers only (attempt counts).
  std::string empty_message = "no data";  ///< shown when no series has a finite point.
};

/// Where the plot went: the plot area in pixels and the data range it spans.
struct PlotLayout {
  cv::Rect area;              ///< plot area (px); x_min at area.x, x_max at area.x + area.width - 1,
                              ///< y_max at area.y, y_min at area.y + area.height - 1.
  double x_min = 0.0, x_max = 1.0;
  double y_min = 0.0, y_max = 1.0;
  std::vector<double> x_ticks, y_ticks;
  bool empty = false;         ///< no finite series point: the empty message was drawn.
};

/// Nice tick values covering [lo, hi] with about `target` ticks (Heckbert, "Nice numbers for graph
/// labels", Graphics Gems, 1990: a step of 1, 2 or 5 x 10^k nearest (hi - lo) / (target - 1),
/// "loose" labels whose ends enclose the data). `integer_steps` forces steps >= 1. lo == hi is
/// widened. Returns the ticks ascending.
std::vector<double> NiceTicks(double lo, double hi, int target, bool integer_steps);

/// A tick label: the shortest fixed-point text with enough decimals for `step` ("0.25", "-3",
/// "1500"), locale-independent.
std::string FormatTick(double value, double step);

/// Renders `spec` into `image` (CV_8UC3, BGR, width x height) and reports the layout. Errors
/// (x/y lengths differ, size out of range, fixed range empty or not finite) name the field.
core::Status RenderPlot(const PlotSpec& spec, cv::Mat* image, PlotLayout* layout);

/// RenderPlot, then cv::imwrite to `path` (which must end in ".png"). Errors name the file.
core::Status WritePlotPng(const PlotSpec& spec, const std::string& path, PlotLayout* layout);

}  // namespace pliant::app
