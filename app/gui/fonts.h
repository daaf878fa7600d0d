#pragma once
/// \file fonts.h
/// The app's fonts: Noto Sans (Latin) with Noto Sans CJK SC merged in (Debian's fonts-noto-core
/// and fonts-noto-cjk), with glyph ranges built from the strings actually used (every msgstr of
/// every catalog plus `extra`), so the atlas holds the Chinese glyphs the UI shows and not all
/// 20 000 (which would need a 4096^2 atlas). Built once: switching the language needs no rebuild.
#include <string>
#include <utility>
#include <vector>

#include "pliant/core/status.h"

struct ImDrawData;

namespace pliant::app::gui {

/// The UI's font size (pixels); the screenshot tests render reference text at the same size.
inline constexpr float kAppFontSizePx = 17.0f;

/// Adds the fonts to ImGui's atlas (before the backend builds its texture). `locale_dir` is the
/// compiled catalogs' folder (i18n.h). Missing font files are an error naming the file and the
/// Debian package that ships it.
core::Status LoadAppFonts(const std::string& locale_dir, float size_px, const std::string& extra = "");

/// Every (msgid, msgstr) pair of a compiled gettext catalog (.mo, either byte order), the header
/// entry (empty msgid) left out. Errors name the file and what is wrong with it.
core::Status ReadCompiledCatalog(const std::string& mo_path, std::vector<std::pair<std::string, std::string>>* out);

/// Glyphs on demand: texts the app shows that did not exist when the atlas was built (scenario
/// titles and instructions, trainee names, an instructor's typing, file names in messages).
/// RequestGlyphs notes the code points of `utf8` that the atlas lacks (cheap: a bit per code
/// point of the Basic Multilingual Plane, which is what ImGui 1.86's 16-bit ImWchar holds);
/// RebuildFontsIfNeeded, called between frames, rebuilds the atlas with them and returns true
/// when it did (the renderer's font texture must then be re-created). A text requested during a
/// frame shows its replacement glyphs for that frame only.
void RequestGlyphs(const std::string& utf8);
bool RebuildFontsIfNeeded();
/// True when the atlas has a glyph for every code point of `utf8` (controls below U+0020 aside).
bool AtlasCovers(const std::string& utf8);

/// Glyphs drawn as the replacement character U+FFFD in `draw_data` (ImGui draws a missing glyph
/// with its font's fallback glyph, which LoadAppFonts makes U+FFFD rather than '?'): the number
/// of vertices carrying the top-left texture coordinate of that glyph, one per glyph drawn.
int CountReplacementGlyphs(const ImDrawData* draw_data);

/// The font files used (for --help and the error messages).
const char* LatinFontPath();
const char* CjkFontPath();

}  // namespace pliant::app::gui
