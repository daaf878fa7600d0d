// Placeholder: fonts (replaced by its implementation).
#include "fonts.h"

#include <imgui.h>

namespace pliant::app::gui {
core::Status LoadAppFonts(const std::string&, float size_px, const std::string&) {
  ImGui::GetIO().Fonts->AddFontDefault();
  (void)size_px;
  return core::Status::Ok();
}
const char* LatinFontPath() { return "/usr/share/fonts/truetype/noto/NotoSans-Regular.ttf"; }
const char* CjkFontPath() { return "/usr/share/fonts/opentype/noto/NotoSansCJK-Regular.ttc"; }
}  // namespace pliant::app::gui
