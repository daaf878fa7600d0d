#include "plot.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace pliant::app {
namespace {

// Layout of the image around the plot area (px): the title and legend above, the y tick labels
// and the rotated y label on the left, the x tick labels and x label below.
constexpr int kMarginLeft = 84;
constexpr int kMarginRight = 24;
constexpr int kMarginTop = 58;
constexpr int kMarginBottom = 56;
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

const cv::Scalar kWhite(255, 255, 255);
const cv::Scalar kText(40, 40, 40);
const cv::Scalar kAxis(90, 90, 90);
const cv::Scalar kGrid(232, 232, 232);

// Hershey fonts draw ASCII only: every other UTF-8 code point becomes one '?'.
std::string Ascii(const std::string& s) {
  std::string out;
  for (const char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x80) out += (u < 0x20 ? ' ' : c);
    else if ((u & 0xC0) != 0x80) out += '?';  // lead byte; continuation bytes are dropped
  }
  return out;
}

// Heckbert's nicenum: a number of 1, 2, 5 or 10 x 10^k near x, rounded or at least x.
double NiceNumber(double x, bool round) {
  const double exponent = std::floor(std::log10(x));
  const double f = x / std::pow(10.0, exponent);
  double nf = 10.0;
  if (round) {
    nf = f < 1.5 ? 1.0 : f < 3.0 ? 2.0 : f < 7.0 ? 5.0 : 10.0;
  } else {
    nf = f <= 1.0 ? 1.0 : f <= 2.0 ? 2.0 : f <= 5.0 ? 5.0 : 10.0;
  }
  return nf * std::pow(10.0, exponent);
}

// Text with its size; drawn with its baseline at `origin`.
void Text(cv::Mat* img, const std::string& s, cv::Point origin, double scale, const cv::Scalar& color,
          int thickness = 1) {
  cv::putText(*img, Ascii(s), origin, kFont, scale, color, thickness, cv::LINE_AA);
}

cv::Size TextSize(const std::string& s, double scale, int thickness = 1) {
  int baseline = 0;
  return cv::getTextSize(Ascii(s), kFont, scale, thickness, &baseline);
}

// Data to pixel mapping inside the plot area (coordinates relative to the area), clamped far
// outside it so the int conversion cannot overflow (OpenCV clips the lines to the area).
struct Mapper {
  cv::Rect area;
  double x0, x1, y0, y1;
  int X(double x) const {
    const double p = (x - x0) / (x1 - x0) * (area.width - 1);
    return cvRound(std::clamp(p, -1e6, 1e6));
  }
  int Y(double y) const {
    const double p = (y1 - y) / (y1 - y0) * (area.height - 1);
    return cvRound(std::clamp(p, -1e6, 1e6));
  }
};

void Widen(double v, double* lo, double* hi) {
  if (!std::isfinite(v)) return;
  *lo = std::min(*lo, v);
  *hi = std::max(*hi, v);
}

}  // namespace

std::vector<double> NiceTicks(double lo, double hi, int target, bool integer_steps) {
  if (!std::isfinite(lo) || !std::isfinite(hi)) return {0.0, 1.0};
  if (lo > hi) std::swap(lo, hi);
  // A degenerate range is widened by 10 % of its value (or to 0..1 at zero).
  if (hi - lo <= 1e-12 * std::max(1.0, std::abs(lo))) {
    if (lo == 0.0) {
      hi = 1.0;
    } else {
      const double d = 0.1 * std::abs(lo);
      lo -= d;
      hi += d;
    }
  }
  target = std::max(target, 2);
  // Heckbert's loose labelling: a nice step, ends on multiples of it. The step is nicenum of the
  // raw step; Heckbert first rounds the range up to a nice number, which can double the axis
  // (data 0..20.3 s on 0..30 s).
  double step = NiceNumber((hi - lo) / (target - 1), true);
  if (integer_steps) step = std::max(step, 1.0);
  const double first = std::floor(lo / step) * step;
  const double last = std::ceil(hi / step) * step;
  std::vector<double> ticks;
  const int n = static_cast<int>(std::lround((last - first) / step));
  for (int i = 0; i <= n; ++i) {
    double v = first + i * step;
    if (std::abs(v) < step * 1e-9) v = 0.0;  // no "-0.00" from rounding
    ticks.push_back(v);
  }
  if (ticks.size() < 2) ticks.push_back(first + step);
  return ticks;
}

std::string FormatTick(double value, double step) {
  int decimals = 0;
  if (step > 0.0 && std::isfinite(step)) {
    decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
    decimals = std::min(decimals, 12);
  }
  if (std::abs(value) < std::abs(step) * 1e-9) value = 0.0;
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof(buf), value + 0.0, std::chars_format::fixed, decimals);
  if (r.ec != std::errc()) return "?";
  return std::string(buf, r.ptr);
}

core::Status RenderPlot(const PlotSpec& spec, cv::Mat* image, PlotLayout* layout) {
  // 1. Validate the spec.
  if (spec.width < 200 || spec.width > 4000 || spec.height < 150 || spec.height > 4000) {
    return core::Status::Error("plot \"" + spec.title + "\": size must be 200..4000 x 150..4000 px (got " +
                               std::to_string(spec.width) + " x " + std::to_string(spec.height) + ")");
  }
  for (size_t i = 0; i < spec.series.size(); ++i) {
    const PlotSeries& s = spec.series[i];
    if (s.x.size() != s.y.size()) {
      return core::Status::Error("plot \"" + spec.title + "\": series[" + std::to_string(i) +
                                 "] has " + std::to_string(s.x.size()) + " x values and " +
                                 std::to_string(s.y.size()) + " y values (must be equal)");
    }
    if (s.thickness < 1 || s.thickness > 8) {
      return core::Status::Error("plot \"" + spec.title + "\": series[" + std::to_string(i) +
                                 "].thickness must be 1..8 (got " + std::to_string(s.thickness) + ")");
    }
  }
  if (spec.fixed_x && !(std::isfinite(spec.x_min) && std::isfinite(spec.x_max) && spec.x_max > spec.x_min))
    return core::Status::Error("plot \"" + spec.title + "\": fixed x range must be finite with x_max > x_min");
  if (spec.fixed_y && !(std::isfinite(spec.y_min) && std::isfinite(spec.y_max) && spec.y_max > spec.y_min))
    return core::Status::Error("plot \"" + spec.title + "\": fixed y range must be finite with y_max > y_min");

  // 2. Data ranges: every finite value drawn, widened to nice ticks.
  const double inf = std::numeric_limits<double>::infinity();
  double xlo = inf, xhi = -inf, ylo = inf, yhi = -inf;
  bool any_point = false;
  for (const PlotSeries& s : spec.series) {
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      any_point = true;
      Widen(s.x[i], &xlo, &xhi);
      Widen(s.y[i], &ylo, &yhi);
    }
  }
  for (const PlotBand& b : spec.bands) { Widen(b.y_min, &ylo, &yhi); Widen(b.y_max, &ylo, &yhi); }
  for (const PlotHLine& h : spec.hlines) Widen(h.y, &ylo, &yhi);
  for (const PlotMarker& m : spec.markers) Widen(m.x, &xlo, &xhi);
  for (const PlotPoint& p : spec.points) { Widen(p.x, &xlo, &xhi); Widen(p.y, &ylo, &yhi); }
  if (spec.y_from_zero) Widen(0.0, &ylo, &yhi);
  if (xlo > xhi) { xlo = 0.0; xhi = 1.0; }
  if (ylo > yhi) { ylo = 0.0; yhi = 1.0; }
  // 3 % of room at the ends so that a line on the data's extreme is not hidden under the frame
  // when the extreme is itself a tick value.
  // The room never crosses zero (data from 0.001 s starts the axis at 0, not at -5).
  auto pad = [](double* lo, double* hi) {
    const double p = 0.03 * (*hi - *lo);
    *lo = *lo >= 0.0 ? std::max(0.0, *lo - p) : *lo - p;
    *hi = *hi <= 0.0 ? std::min(0.0, *hi + p) : *hi + p;
  };
  pad(&xlo, &xhi);
  pad(&ylo, &yhi);

  PlotLayout out;
  out.area = cv::Rect(kMarginLeft, kMarginTop, spec.width - kMarginLeft - kMarginRight,
                      spec.height - kMarginTop - kMarginBottom);
  const int x_target = std::max(3, out.area.width / 110);
  const int y_target = std::max(3, out.area.height / 55);
  if (spec.fixed_x) {
    out.x_min = spec.x_min;
    out.x_max = spec.x_max;
    for (double t : NiceTicks(spec.x_min, spec.x_max, x_target, spec.integer_x_ticks))
      if (t >= spec.x_min - 1e-9 * (spec.x_max - spec.x_min) && t <= spec.x_max + 1e-9 * (spec.x_max - spec.x_min))
        out.x_ticks.push_back(t);
  } else {
    out.x_ticks = NiceTicks(xlo, xhi, x_target, spec.integer_x_ticks);
    out.x_min = out.x_ticks.front();
    out.x_max = out.x_ticks.back();
  }
  if (spec.fixed_y) {
    out.y_min = spec.y_min;
    out.y_max = spec.y_max;
    for (double t : NiceTicks(spec.y_min, spec.y_max, y_target, false))
      if (t >= spec.y_min - 1e-9 * (spec.y_max - spec.y_min) && t <= spec.y_max + 1e-9 * (spec.y_max - spec.y_min))
        out.y_ticks.push_back(t);
  } else {
    out.y_ticks = NiceTicks(ylo, yhi, y_target, false);
    out.y_min = out.y_ticks.front();
    out.y_max = out.y_ticks.back();
  }
  out.empty = !any_point;

  cv::Mat img(spec.height, spec.width, CV_8UC3, kWhite);
  cv::Mat roi = img(out.area);
  const Mapper map{out.area, out.x_min, out.x_max, out.y_min, out.y_max};

  // 3. Grid, then bands (opaque, under the data), horizontal lines, series, markers, points.
  for (double t : out.x_ticks) cv::line(roi, {map.X(t), 0}, {map.X(t), roi.rows - 1}, kGrid, 1, cv::LINE_8);
  for (double t : out.y_ticks) cv::line(roi, {0, map.Y(t)}, {roi.cols - 1, map.Y(t)}, kGrid, 1, cv::LINE_8);
  for (const PlotBand& b : spec.bands) {
    if (!std::isfinite(b.y_min) || !std::isfinite(b.y_max)) continue;
    const int top = std::clamp(map.Y(std::max(b.y_min, b.y_max)), -1, roi.rows);
    const int bottom = std::clamp(map.Y(std::min(b.y_min, b.y_max)), -1, roi.rows);
    cv::rectangle(roi, cv::Point(0, top), cv::Point(roi.cols - 1, bottom), b.color.Bgr(), cv::FILLED, cv::LINE_8);
  }
  for (const PlotHLine& h : spec.hlines) {
    if (!std::isfinite(h.y)) continue;
    cv::line(roi, {0, map.Y(h.y)}, {roi.cols - 1, map.Y(h.y)}, h.color.Bgr(), std::max(1, h.thickness), cv::LINE_8);
  }
  for (const PlotSeries& s : spec.series) {
    // Runs of finite points (a non-finite one breaks the line); repeated pixels dropped.
    std::vector<std::vector<cv::Point>> runs(1);
    for (size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) {
        if (!runs.back().empty()) runs.emplace_back();
        continue;
      }
      const cv::Point p(map.X(s.x[i]), map.Y(s.y[i]));
      if (runs.back().empty() || runs.back().back() != p) runs.back().push_back(p);
    }
    for (const std::vector<cv::Point>& run : runs) {
      if (run.size() == 1) {
        cv::circle(roi, run[0], std::max(1, s.thickness / 2), s.color.Bgr(), cv::FILLED, cv::LINE_8);
      } else if (run.size() > 1) {
        cv::polylines(roi, run, false, s.color.Bgr(), s.thickness, cv::LINE_8);
      }
      if (s.marker_radius > 0)
        for (const cv::Point& p : run) cv::circle(roi, p, s.marker_radius, s.color.Bgr(), cv::FILLED, cv::LINE_8);
    }
  }
  // Marker lines first, then their labels on white boxes at the top of the area: each in the
  // first of three rows where it overlaps no earlier label, left out when none has room.
  for (const PlotMarker& m : spec.markers) {
    if (!std::isfinite(m.x)) continue;
    const int x = map.X(m.x);
    cv::line(roi, {x, 0}, {x, roi.rows - 1}, m.color.Bgr(), 1, cv::LINE_8);
  }
  std::vector<std::pair<int, int>> taken[3];  // [left, right] of the labels placed per row (px)
  for (const PlotMarker& m : spec.markers) {
    if (!std::isfinite(m.x) || m.label.empty()) continue;
    const int x = map.X(m.x);
    if (x < 0 || x >= roi.cols) continue;
    const double scale = 0.38;
    const cv::Size size = TextSize(m.label, scale);
    int left = x + 3;
    if (left + size.width + 2 > roi.cols) left = x - 3 - size.width;
    const int right = left + size.width + 1;
    int row = 0;
    for (; row < 3; ++row) {
      bool free = true;
      for (const auto& [l, r] : taken[row]) free = free && (right + 4 < l || left - 4 > r);
      if (free) break;
    }
    if (row == 3) continue;
    taken[row].push_back({left, right});
    const int baseline_y = 4 + size.height + row * (size.height + 6);
    cv::rectangle(roi, cv::Point(left - 1, baseline_y - size.height - 2),
                  cv::Point(right, baseline_y + 2), kWhite, cv::FILLED);
    cv::putText(roi, Ascii(m.label), {left, baseline_y}, kFont, scale, m.color.Bgr(), 1, cv::LINE_AA);
  }
  for (const PlotPoint& p : spec.points) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) continue;
    const cv::Point c(map.X(p.x), map.Y(p.y));
    cv::circle(roi, c, std::max(1, p.radius), p.color.Bgr(), p.filled ? cv::FILLED : 2, cv::LINE_8);
    if (!p.label.empty()) {
      const cv::Size size = TextSize(p.label, 0.42);
      int left = c.x + p.radius + 4;
      if (left + size.width > roi.cols) left = c.x - p.radius - 4 - size.width;
      const int base = std::clamp(c.y - p.radius - 4, size.height + 2, roi.rows - 4);
      cv::rectangle(roi, cv::Point(left - 1, base - size.height - 2), cv::Point(left + size.width + 1, base + 2),
                    kWhite, cv::FILLED);
      cv::putText(roi, Ascii(p.label), {left, base}, kFont, 0.42, p.color.Bgr(), 1, cv::LINE_AA);
    }
  }
  if (out.empty && !spec.empty_message.empty()) {
    const cv::Size size = TextSize(spec.empty_message, 0.8, 2);
    Text(&roi, spec.empty_message, {(roi.cols - size.width) / 2, (roi.rows + size.height) / 2}, 0.8, kAxis, 2);
  }

  // 4. Frame, ticks and their labels.
  cv::rectangle(img, out.area, kAxis, 1, cv::LINE_8);
  const double x_step = out.x_ticks.size() > 1 ? out.x_ticks[1] - out.x_ticks[0] : 1.0;
  const double y_step = out.y_ticks.size() > 1 ? out.y_ticks[1] - out.y_ticks[0] : 1.0;
  const int bottom = out.area.y + out.area.height - 1;
  for (double t : out.x_ticks) {
    const int x = out.area.x + map.X(t);
    cv::line(img, {x, bottom}, {x, bottom + 5}, kAxis, 1, cv::LINE_8);
    const std::string s = FormatTick(t, x_step);
    const cv::Size size = TextSize(s, 0.45);
    Text(&img, s, {x - size.width / 2, bottom + 8 + size.height}, 0.45, kText);
  }
  for (double t : out.y_ticks) {
    const int y = out.area.y + map.Y(t);
    cv::line(img, {out.area.x - 5, y}, {out.area.x, y}, kAxis, 1, cv::LINE_8);
    const std::string s = FormatTick(t, y_step);
    const cv::Size size = TextSize(s, 0.45);
    Text(&img, s, {out.area.x - 8 - size.width, y + size.height / 2}, 0.45, kText);
  }

  // 5. Axis labels (the y label rotated a quarter turn), title and legend.
  if (!spec.x_label.empty()) {
    const cv::Size size = TextSize(spec.x_label, 0.5);
    Text(&img, spec.x_label, {out.area.x + (out.area.width - size.width) / 2, spec.height - 10}, 0.5, kText);
  }
  if (!spec.y_label.empty()) {
    const cv::Size size = TextSize(spec.y_label, 0.5);
    cv::Mat label(size.height + 10, size.width + 6, CV_8UC3, kWhite);
    Text(&label, spec.y_label, {3, size.height + 3}, 0.5, kText);
    cv::Mat rotated;
    cv::rotate(label, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
    const int top = std::max(0, out.area.y + (out.area.height - rotated.rows) / 2);
    const int rows = std::min(rotated.rows, spec.height - top);
    rotated(cv::Rect(0, 0, rotated.cols, rows)).copyTo(img(cv::Rect(4, top, rotated.cols, rows)));
  }
  if (!spec.title.empty()) {
    // Smaller type for a title wider than the image (a tune plot's "NOT converged" was cut off at
    // 1000 px), down to 0.4 and clipped below that.
    const int room = spec.width - out.area.x - 8;
    double scale = 0.6;
    while (scale > 0.4 && TextSize(spec.title, scale).width > room) scale -= 0.02;
    Text(&img, spec.title, {out.area.x, 24}, scale, kText, 1);
  }
  int legend_x = out.area.x;
  const int legend_y = 44;
  auto legend = [&](const std::string& label, const PlotColor& color, bool swatch_box) {
    if (label.empty()) return;
    const cv::Size size = TextSize(label, 0.42);
    if (legend_x + 26 + size.width > spec.width - 4) return;  // no room left: omitted
    if (swatch_box) {
      cv::rectangle(img, cv::Point(legend_x, legend_y - 9), cv::Point(legend_x + 18, legend_y), color.Bgr(), cv::FILLED);
    } else {
      cv::line(img, {legend_x, legend_y - 4}, {legend_x + 18, legend_y - 4}, color.Bgr(), 2, cv::LINE_8);
    }
    Text(&img, label, {legend_x + 23, legend_y}, 0.42, kText);
    legend_x += 23 + size.width + 16;
  };
  for (const PlotSeries& s : spec.series) legend(s.label, s.color, false);
  for (const PlotBand& b : spec.bands) legend(b.label, b.color, true);
  for (const PlotHLine& h : spec.hlines) legend(h.label, h.color, false);

  *image = img;
  if (layout != nullptr) *layout = out;
  return core::Status::Ok();
}

core::Status WritePlotPng(const PlotSpec& spec, const std::string& path, PlotLayout* layout) {
  if (path.size() < 4 || path.compare(path.size() - 4, 4, ".png") != 0)
    return core::Status::Error(path + ": a plot file must end in .png");
  cv::Mat img;
  if (core::Status st = RenderPlot(spec, &img, layout); !st.ok()) return st;
  bool written = false;
  try {
    written = cv::imwrite(path, img);
  } catch (const cv::Exception& e) {
    return core::Status::Error(path + ": cannot write the PNG (" + e.what() + ")");
  }
  if (!written) return core::Status::Error(path + ": cannot write the PNG");
  return core::Status::Ok();
}

}  // namespace pliant::app
