#pragma once
/// \file force_plot.h
/// A force-versus-time plot drawn with ImGui's draw list: the working band shaded, the limit as a
/// line, event markers, a playhead, axis ticks. The review screen shows it under the replay and
/// the trainee screen can show the live force with it.
///
/// Design note. Samples are reduced to one min/max pair per pixel column before drawing, so a
/// 120 s session at 1 kHz draws at most 2 x width vertices and every peak stays visible (a plain
/// stride would drop the one-tick overshoots a scorer counts). Rejected: ImGui::PlotLines (no
/// band, no markers, no x axis in seconds) and implot (not packaged in Debian 12).
#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "live_session.h"  // ForcePoint

namespace pliant::app::gui {

/// A vertical marker at a time (an event).
struct ForcePlotMarker {
  double time_s = 0.0;
  unsigned color = 0xFF808080u;  ///< ImGui colour (IM_COL32 order: 0xAABBGGRR).
  std::string label;             ///< shown as the marker's tooltip.
};

/// What to plot. The samples are got through `sample(i, &t, &f)`, i in [0, count): time (s,
/// ascending) and force (N).
struct ForcePlotInput {
  std::int64_t count = 0;
  std::function<void(std::int64_t i, double* time_s, float* force_n)> sample;
  double t_min_s = 0.0;          ///< visible x range (s), t_max_s > t_min_s.
  double t_max_s = 1.0;
  double band_min_n = 0.0;       ///< the working band (N); band_max_n <= band_min_n: none.
  double band_max_n = 0.0;
  double limit_n = 0.0;          ///< the limit line (N); <= 0: none.
  /// Top of the y axis (N); <= 0: automatic, 1.15 x the data's maximum (at least 0.01 N), so a
  /// light attempt is not a flat line on zero under a limit far above it. The band is shaded up
  /// to the top when it reaches above it, and a limit above the top is marked at the top edge.
  double y_max_n = 0.0;
  std::vector<ForcePlotMarker> markers;
  double playhead_s = -1.0;      ///< < t_min_s: none.
};

/// Uniform samples: force[i] at first_time_s + i / rate_hz.
ForcePlotInput UniformForceInput(const std::vector<float>& force_n, double rate_hz, double first_time_s = 0.0);

/// Points of a live run's force history (LiveSession::DrainForces): time (s) and |F| (N),
/// the x range from the first to the last point (at least `min_span_s`).
ForcePlotInput ForcePointsInput(const std::vector<ForcePoint>& points, double min_span_s = 1.0);

/// What a draw did.
struct ForcePlotResult {
  std::array<float, 4> rect{};   ///< the plot's frame (ImGui px): x, y, w, h (axes included).
  std::array<float, 4> area{};   ///< the data area inside it: x, y, w, h.
  int points = 0;                ///< vertices of the force line drawn.
  bool clicked = false;          ///< left click (or drag) in the area this frame ...
  double clicked_time_s = 0.0;   ///< ... at this time (s).
  double y_max_n = 1.0;          ///< the y range used: 0..y_max_n.
  bool limit_above = false;      ///< the limit lies above the y range (marked at the top edge).
  /// The x axis's labels as drawn (ImGui px: x, y, w, h), the unit "s" last: none overlap.
  std::vector<std::array<float, 4>> x_label_rects;
};

/// Draws the plot at the cursor of the current window, `width` x `height` ImGui px (<= 0: the
/// available width / 160 px), and advances the cursor.
ForcePlotResult DrawForcePlot(const char* id, const ForcePlotInput& input, float width, float height);

/// The min/max-per-column reduction DrawForcePlot draws, exposed for tests and for the video
/// plot: `columns` columns over [t_min, t_max]; each column with samples gives (t, min) and
/// (t, max) in sample order. Returns (time, force) pairs.
std::vector<std::pair<double, float>> ReduceForColumns(const ForcePlotInput& input, int columns);

}  // namespace pliant::app::gui
