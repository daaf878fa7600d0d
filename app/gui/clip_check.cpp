// Cut-off content of the last frame (clip_check.h).
#include "clip_check.h"

#include <imgui.h>
#include <imgui_internal.h>

namespace pliant::app::gui {

std::vector<ClippedContent> FindClippedContent(float tolerance_px) {
  std::vector<ClippedContent> out;
  ImGuiContext* g = ImGui::GetCurrentContext();
  if (g == nullptr) return out;
  // 1. Windows: content wider than the inner area, with no horizontal scrollbar to reach it.
  for (ImGuiWindow* w : g->Windows) {
    if (w == nullptr || !w->WasActive || w->Hidden || w->Collapsed || w->SkipItems) continue;
    if ((w->Flags & ImGuiWindowFlags_Tooltip) != 0) continue;
    const float visible = w->InnerRect.GetWidth() - 2.0f * w->WindowPadding.x;
    const float over = w->ContentSize.x - visible;
    if (!w->ScrollbarX && over > tolerance_px) out.push_back({std::string("window ") + w->Name, over});
  }
  // 2. Table columns: content past the column's clip rectangle (text cut at the column edge).
  for (int i = 0; i < g->Tables.GetMapSize(); ++i) {
    ImGuiTable* t = g->Tables.TryGetMapData(i);
    if (t == nullptr || t->LastFrameActive < g->FrameCount - 1) continue;
    for (int c = 0; c < t->ColumnsCount; ++c) {
      const ImGuiTableColumn& col = t->Columns[c];
      if (!col.IsEnabled || !col.IsVisibleX) continue;
      const float over = col.ContentMaxXUnfrozen - col.ClipRect.Max.x;
      if (over > tolerance_px) {
        const char* header = t->ColumnsNames.Buf.Size > 0 && col.NameOffset >= 0 ? t->ColumnsNames.c_str() + col.NameOffset : "";
        out.push_back({std::string("table ") + (t->OuterWindow ? t->OuterWindow->Name : "?") + " column " +
                           std::to_string(c) + " (" + header + ")",
                       over});
      }
    }
  }
  return out;
}

}  // namespace pliant::app::gui
