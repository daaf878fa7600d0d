#pragma once
/// \file clip_check.h
/// Finds content the last frame cut off (issue 15, item 15: German labels clipped at 1280x800):
/// a window whose content is wider than its visible area without a horizontal scrollbar, and a
/// table column whose content reaches past the column's clip edge. ImGui keeps both measures
/// for its own layout (imgui_internal.h: ImGuiWindow::ContentSize against InnerRect, and
/// ImGuiTableColumn::ContentMaxXUnfrozen against ClipRect, both from the previous frame), so the
/// check reads them after a few frames of a settled layout. For the screenshot tests and the UI
/// script's captures; not used while a person works.
#include <string>
#include <vector>

namespace pliant::app::gui {

/// One cut-off: the window (and table column) and by how much (ImGui px).
struct ClippedContent {
  std::string where;   ///< "window NAME" or "table NAME column K (HEADER)".
  float overflow_px = 0.0f;
};

/// Every cut-off of the frame just ended (between ImGui::Render and the next NewFrame) that is
/// more than `tolerance_px` wide.
std::vector<ClippedContent> FindClippedContent(float tolerance_px = 2.0f);

}  // namespace pliant::app::gui
