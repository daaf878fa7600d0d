// The force plot: ImDrawList band, limit line, min/max-per-column force line, markers, playhead.
#include "force_plot.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <imgui.h>

#include "../plot.h"
#include "i18n.h"

namespace pliant::app::gui {

ForcePlotInput UniformForceInput(const std::vector<float>& force_n, double rate_hz, double first_time_s) {
  ForcePlotInput in;
  in.count = static_cast<std::int64_t>(force_n.size());
  const float* data = force_n.data();
  in.sample = [data, rate_hz, first_time_s](std::int64_t i, double* t, float* f) {
    *t = first_time_s + static_cast<double>(i) / rate_hz;
    *f = data[i];
  };
  if (!force_n.empty()) {
    in.t_min_s = first_time_s;
    in.t_max_s = first_time_s + std::max(static_cast<double>(force_n.size() - 1) / rate_hz, 1e-3);
  }
  return in;
}

ForcePlotInput ForcePointsInput(const std::vector<ForcePoint>& points, double min_span_s) {
  ForcePlotInput in;
  in.count = static_cast<std::int64_t>(points.size());
  const ForcePoint* data = points.data();
  in.sample = [data](std::int64_t i, double* t, float* f) {
    *t = data[i].time_s;
    *f = data[i].force_n;
  };
  if (!points.empty()) {
    in.t_min_s = points.front().time_s;
    in.t_max_s = std::max(points.back().time_s, in.t_min_s + std::max(min_span_s, 1e-3));
  }
  return in;
}

std::vector<std::pair<double, float>> ReduceForColumns(const ForcePlotInput& input, int columns) {
  std::vector<std::pair<double, float>> out;
  if (columns <= 0 || input.count <= 0 || !input.sample || !(input.t_max_s > input.t_min_s)) return out;
  out.reserve(static_cast<std::size_t>(2 * columns));
  const double span = input.t_max_s - input.t_min_s;
  int column = -1;
  double t_lo = 0, t_hi = 0;
  float f_lo = 0, f_hi = 0;
  auto flush = [&]() {
    if (column < 0) return;
    // The two extremes of the column, in the order they came.
    if (f_lo == f_hi) {
      out.emplace_back(t_lo, f_lo);
    } else if (t_lo <= t_hi) {
      out.emplace_back(t_lo, f_lo);
      out.emplace_back(t_hi, f_hi);
    } else {
      out.emplace_back(t_hi, f_hi);
      out.emplace_back(t_lo, f_lo);
    }
  };
  for (std::int64_t i = 0; i < input.count; ++i) {
    double t = 0;
    float f = 0;
    input.sample(i, &t, &f);
    if (!std::isfinite(t) || !std::isfinite(f) || t < input.t_min_s || t > input.t_max_s) continue;
    const int c = std::min(columns - 1, static_cast<int>((t - input.t_min_s) / span * columns));
    if (c != column) {
      flush();
      column = c;
      t_lo = t_hi = t;
      f_lo = f_hi = f;
      continue;
    }
    if (f < f_lo) f_lo = f, t_lo = t;
    if (f > f_hi) f_hi = f, t_hi = t;
  }
  flush();
  return out;
}

ForcePlotResult DrawForcePlot(const char* id, const ForcePlotInput& input, float width, float height) {
  ForcePlotResult r;
  ImGui::PushID(id);
  if (width <= 0) width = ImGui::GetContentRegionAvail().x;
  if (height <= 0) height = 160.0f;
  width = std::max(width, 80.0f);
  height = std::max(height, 60.0f);
  const ImVec2 p0 = ImGui::GetCursorScreenPos();
  ImGui::InvisibleButton("##plot", ImVec2(width, height));
  const bool hovered = ImGui::IsItemHovered();
  const bool active = ImGui::IsItemActive();
  ImDrawList* dl = ImGui::GetWindowDrawList();
  const float font = ImGui::GetFontSize();
  // 1. Frame and data area (left margin for the y ticks, bottom for the x ticks).
  const float left = font * 3.0f, bottom = font * 1.4f, top = font * 0.4f, right = font * 0.6f;
  const ImVec2 a0(p0.x + left, p0.y + top);
  const ImVec2 a1(p0.x + width - right, p0.y + height - bottom);
  r.rect = {p0.x, p0.y, width, height};
  r.area = {a0.x, a0.y, a1.x - a0.x, a1.y - a0.y};
  dl->AddRectFilled(p0, ImVec2(p0.x + width, p0.y + height), IM_COL32(28, 30, 34, 255));
  dl->AddRectFilled(a0, a1, IM_COL32(18, 19, 22, 255));
  const double t0 = input.t_min_s, t1 = input.t_max_s > input.t_min_s ? input.t_max_s : input.t_min_s + 1.0;
  // 2. The columns' extremes, and the y range from them and the thresholds.
  const int columns = std::max(1, static_cast<int>(a1.x - a0.x));
  ForcePlotInput in = input;
  in.t_min_s = t0;
  in.t_max_s = t1;
  const std::vector<std::pair<double, float>> pts = ReduceForColumns(in, columns);
  double y_max = input.y_max_n;
  if (!(y_max > 0)) {
    float data_max = 0.0f;
    for (const auto& p : pts) data_max = std::max(data_max, p.second);
    y_max = 1.15 * std::max(static_cast<double>(data_max), 0.01);
  }
  r.y_max_n = y_max;
  auto X = [&](double t) { return static_cast<float>(a0.x + (t - t0) / (t1 - t0) * (a1.x - a0.x)); };
  auto Y = [&](double f) {
    return static_cast<float>(a1.y - std::clamp(f / y_max, 0.0, 1.0) * (a1.y - a0.y));
  };
  // 3. Band, ticks, limit.
  if (input.band_max_n > input.band_min_n)
    dl->AddRectFilled(ImVec2(a0.x, Y(input.band_max_n)), ImVec2(a1.x, Y(input.band_min_n)), IM_COL32(40, 110, 60, 150));
  const ImU32 grid = IM_COL32(70, 72, 78, 255), text = IM_COL32(190, 190, 190, 255);
  for (double v : NiceTicks(0.0, y_max, 5, false)) {
    if (v > y_max + 1e-12) continue;
    const float y = Y(v);
    dl->AddLine(ImVec2(a0.x, y), ImVec2(a1.x, y), grid);
    const std::string label = FormatTick(v, y_max / 5.0);
    dl->AddText(ImVec2(p0.x + 2, y - font * 0.5f), text, label.c_str());
  }
  // The x unit at the right end of the axis; tick labels centred on their tick, left out where
  // they would overlap the unit or the previous label (the "4.5" ran into the "s").
  const ImVec2 unit_size = ImGui::CalcTextSize("s");
  const std::array<float, 4> unit_rect = {a1.x - unit_size.x, a1.y + 3, unit_size.x, unit_size.y};
  r.x_label_rects.clear();
  auto overlaps = [](const std::array<float, 4>& a, const std::array<float, 4>& b) {
    return a[0] < b[0] + b[2] + 3.0f && b[0] < a[0] + a[2] + 3.0f;
  };
  const std::vector<double> xt = NiceTicks(t0, t1, std::max(2, static_cast<int>((a1.x - a0.x) / (font * 5))), false);
  for (double v : xt) {
    if (v < t0 - 1e-12 || v > t1 + 1e-12) continue;
    const float x = X(v);
    dl->AddLine(ImVec2(x, a1.y), ImVec2(x, a1.y + 4), text);
    const std::string label = FormatTick(v, xt.size() > 1 ? xt[1] - xt[0] : 1.0);
    const ImVec2 size = ImGui::CalcTextSize(label.c_str());
    const std::array<float, 4> rect = {std::max(p0.x, x - 0.5f * size.x), a1.y + 3, size.x, size.y};
    if (overlaps(rect, unit_rect) || (!r.x_label_rects.empty() && overlaps(rect, r.x_label_rects.back()))) continue;
    dl->AddText(ImVec2(rect[0], rect[1]), text, label.c_str());
    r.x_label_rects.push_back(rect);
  }
  dl->AddText(ImVec2(unit_rect[0], unit_rect[1]), text, "s");
  r.x_label_rects.push_back(unit_rect);
  dl->AddText(ImVec2(a0.x + 3, a0.y), text, "N");
  if (input.limit_n > 0 && input.limit_n <= y_max) {
    dl->AddLine(ImVec2(a0.x, Y(input.limit_n)), ImVec2(a1.x, Y(input.limit_n)), IM_COL32(230, 60, 50, 255), 1.5f);
  } else if (input.limit_n > 0) {
    // Above the scale: a red edge and its value at the top, so the limit stays in sight.
    r.limit_above = true;
    dl->AddLine(ImVec2(a0.x, a0.y + 1), ImVec2(a1.x, a0.y + 1), IM_COL32(230, 60, 50, 255), 2.0f);
    const std::string label = std::string("\xE2\x86\x91 ") + _("limit") + " " + FormatTick(input.limit_n, input.limit_n / 100.0) + " N";
    const ImVec2 size = ImGui::CalcTextSize(label.c_str());
    dl->AddText(ImVec2(a1.x - size.x - 4, a0.y + 2), IM_COL32(240, 90, 80, 255), label.c_str());
  }
  // 4. Markers, the force line, the playhead.
  dl->PushClipRect(a0, a1, true);
  const ForcePlotMarker* hovered_marker = nullptr;
  const ImVec2 mouse = ImGui::GetIO().MousePos;
  for (const ForcePlotMarker& m : input.markers) {
    if (m.time_s < t0 || m.time_s > t1) continue;
    const float x = X(m.time_s);
    dl->AddLine(ImVec2(x, a0.y), ImVec2(x, a1.y), m.color, 1.0f);
    dl->AddTriangleFilled(ImVec2(x - 4, a0.y), ImVec2(x + 4, a0.y), ImVec2(x, a0.y + 7), m.color);
    if (hovered && std::abs(mouse.x - x) < 4.0f) hovered_marker = &m;
  }
  std::vector<ImVec2> line;
  line.reserve(pts.size());
  for (const auto& p : pts) line.emplace_back(X(p.first), Y(p.second));
  if (line.size() >= 2) dl->AddPolyline(line.data(), static_cast<int>(line.size()), IM_COL32(90, 170, 255, 255), 0, 1.5f);
  r.points = static_cast<int>(line.size());
  if (input.playhead_s >= t0 && input.playhead_s <= t1) {
    const float x = X(input.playhead_s);
    dl->AddLine(ImVec2(x, a0.y), ImVec2(x, a1.y), IM_COL32(255, 220, 60, 255), 2.0f);
  }
  dl->PopClipRect();
  dl->AddRect(a0, a1, grid);
  if (hovered_marker != nullptr && !hovered_marker->label.empty()) ImGui::SetTooltip("%s", hovered_marker->label.c_str());
  // 5. A click or drag in the area asks for that time.
  if (active && ImGui::IsMouseDown(ImGuiMouseButton_Left) && mouse.x >= a0.x - 2 && mouse.x <= a1.x + 2) {
    r.clicked = true;
    r.clicked_time_s = std::clamp(t0 + (mouse.x - a0.x) / (a1.x - a0.x) * (t1 - t0), t0, t1);
  }
  ImGui::PopID();
  return r;
}

}  // namespace pliant::app::gui
