// The app's fonts: Noto Sans with Noto Sans CJK SC (face 2 of the .ttc) merged in, glyph ranges from
// every msgstr of every compiled catalog plus ASCII / Latin-1 and the language menu's native names.
#include "fonts.h"

#include <imgui.h>
#include <imgui_internal.h>  // ImTextCharFromUtf8

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "i18n.h"

namespace pliant::app::gui {
namespace {

constexpr std::uint32_t kMoMagic = 0x950412deu;
constexpr std::uint32_t kMoMagicSwapped = 0xde120495u;
constexpr int kCjkFaceIndex = 2;  // NotoSansCJK-Regular.ttc: JP, KR, SC, TC, HK; SC is face 2.

std::uint32_t Swap32(std::uint32_t v) {
  return (v >> 24) | ((v >> 8) & 0xff00u) | ((v << 8) & 0xff0000u) | (v << 24);
}

bool IsFile(const char* path) {
  std::error_code ec;
  return std::filesystem::is_regular_file(path, ec);
}

}  // namespace

const char* LatinFontPath() { return "/usr/share/fonts/truetype/noto/NotoSans-Regular.ttf"; }
const char* CjkFontPath() { return "/usr/share/fonts/opentype/noto/NotoSansCJK-Regular.ttc"; }

core::Status ReadCompiledCatalog(const std::string& mo_path, std::vector<std::pair<std::string, std::string>>* out) {
  // GNU .mo layout: magic, revision, N, offset of the original-string table, offset of the
  // translation table; each table holds N (length, offset) pairs of 32-bit words.
  std::ifstream in(mo_path, std::ios::binary);
  if (!in) return core::Status::Error(mo_path + ": cannot be read");
  std::ostringstream ss;
  ss << in.rdbuf();
  const std::string data = ss.str();
  auto word = [&](std::size_t at, bool swap, std::uint32_t* v) {
    if (at + 4 > data.size()) return false;
    std::memcpy(v, data.data() + at, 4);
    if (swap) *v = Swap32(*v);
    return true;
  };
  std::uint32_t magic = 0;
  if (!word(0, false, &magic) || (magic != kMoMagic && magic != kMoMagicSwapped))
    return core::Status::Error(mo_path + ": not a compiled gettext catalog (bad magic number)");
  const bool swap = magic == kMoMagicSwapped;
  std::uint32_t n = 0, orig = 0, trans = 0;
  if (!word(8, swap, &n) || !word(12, swap, &orig) || !word(16, swap, &trans))
    return core::Status::Error(mo_path + ": truncated header");
  out->clear();
  for (std::uint32_t i = 0; i < n; ++i) {
    std::uint32_t olen = 0, ooff = 0, tlen = 0, toff = 0;
    if (!word(orig + 8u * i, swap, &olen) || !word(orig + 8u * i + 4, swap, &ooff) ||
        !word(trans + 8u * i, swap, &tlen) || !word(trans + 8u * i + 4, swap, &toff) ||
        std::size_t(ooff) + olen > data.size() || std::size_t(toff) + tlen > data.size())
      return core::Status::Error(mo_path + ": entry " + std::to_string(i) + " lies outside the file");
    std::string id = data.substr(ooff, olen);
    if (id.empty()) continue;  // the header
    out->emplace_back(std::move(id), data.substr(toff, tlen));
  }
  return core::Status::Ok();
}

namespace {

// The atlas's code points and what rebuilds it. UI thread only (ImGui's own rule).
struct FontState {
  std::string locale_dir;
  float size_px = kAppFontSizePx;
  bool loaded = false;                 // LoadAppFonts succeeded once
  std::vector<bool> in_atlas = std::vector<bool>(0x10000, false);
  std::vector<ImWchar> pending;        // requested, not in the atlas yet
  std::vector<ImWchar> extra;          // every code point requested so far
};

FontState& State() {
  static FontState s;
  return s;
}

// Calls `f(code point)` for each code point of `utf8` at or above U+0020 (ImGui's decoder: an
// invalid sequence gives U+FFFD).
template <typename F>
void ForEachCodePoint(const std::string& utf8, F f) {
  const char* p = utf8.c_str();
  const char* end = p + utf8.size();
  while (p < end) {
    unsigned int c = 0;
    const int n = ImTextCharFromUtf8(&c, p, end);
    p += n > 0 ? n : 1;
    if (c >= 0x20 && c < 0x10000) f(c);
  }
}

core::Status BuildAtlas(FontState& st) {
  ImGuiIO& io = ImGui::GetIO();
  io.Fonts->Clear();
  // 1. The font files must be there; name the package that ships each.
  if (!IsFile(LatinFontPath())) {
    io.Fonts->AddFontDefault();
    return core::Status::Error(std::string("font file ") + LatinFontPath() +
                               " is missing (install the Debian package fonts-noto-core)");
  }
  if (!IsFile(CjkFontPath())) {
    io.Fonts->AddFontDefault();
    return core::Status::Error(std::string("font file ") + CjkFontPath() +
                               " is missing (install the Debian package fonts-noto-cjk)");
  }

  // 2. Glyph ranges: ASCII + Latin-1, U+FFFD (so a missing glyph shows as the replacement
  //    character, and CountReplacementGlyphs can find it), the language names, every msgstr of
  //    every catalog (and its msgid: English is shown from the msgids), and every code point
  //    requested since (RequestGlyphs). The ranges must outlive the atlas build, so they live
  //    in a static (rebuilt by every call).
  ImFontGlyphRangesBuilder builder;
  builder.AddRanges(io.Fonts->GetGlyphRangesDefault());
  builder.AddText("\xE2\x80\xA6\xE2\x80\x94\xE2\x80\x93\xC2\xB5\xE2\x80\x9C\xE2\x80\x9D\xE2\x80\x9E");  // … — – µ “ ” „
  builder.AddChar(static_cast<ImWchar>(IM_UNICODE_CODEPOINT_INVALID));
  builder.AddChar(static_cast<ImWchar>(0x2191));  // ↑ (the force plot's limit above its scale)
  for (const Language& l : Languages()) builder.AddText(l.native_name);
  std::string catalog_errors;
  for (const Language& l : Languages()) {
    if (std::string(l.code) == "en") continue;
    const std::filesystem::path mo = std::filesystem::path(st.locale_dir) / l.code / "LC_MESSAGES" / "pliant.mo";
    std::vector<std::pair<std::string, std::string>> entries;
    if (core::Status s = ReadCompiledCatalog(mo.string(), &entries); !s.ok()) {
      catalog_errors += (catalog_errors.empty() ? "" : "; ") + s.message();
      continue;
    }
    for (const auto& [id, str] : entries) {
      builder.AddText(id.c_str());
      builder.AddText(str.c_str());
    }
  }
  for (ImWchar c : st.extra) builder.AddChar(c);
  static ImVector<ImWchar> ranges;
  ranges.clear();
  builder.BuildRanges(&ranges);

  // 3. Noto Sans first, the CJK face merged into it (glyphs Noto Sans has stay Noto Sans's).
  ImFontConfig latin;
  latin.OversampleH = 2;
  std::snprintf(latin.Name, sizeof(latin.Name), "Noto Sans %.0fpx", st.size_px);
  if (io.Fonts->AddFontFromFileTTF(LatinFontPath(), st.size_px, &latin, ranges.Data) == nullptr)
    return core::Status::Error(std::string("font file ") + LatinFontPath() + " could not be loaded");
  ImFontConfig cjk;
  cjk.MergeMode = true;
  cjk.FontNo = kCjkFaceIndex;
  cjk.OversampleH = 1;
  if (io.Fonts->AddFontFromFileTTF(CjkFontPath(), st.size_px, &cjk, ranges.Data) == nullptr)
    return core::Status::Error(std::string("font file ") + CjkFontPath() + " could not be loaded");
  // 4. Build now, so that the code points the fonts really hold are known (a requested code
  //    point neither font has stays missing, and is not requested again and again).
  unsigned char* pixels = nullptr;
  int w = 0, h = 0;
  io.Fonts->GetTexDataAsRGBA32(&pixels, &w, &h);
  std::fill(st.in_atlas.begin(), st.in_atlas.end(), false);
  const ImFont* font = io.Fonts->Fonts[0];
  for (const ImFontGlyph& g : font->Glyphs) st.in_atlas[g.Codepoint] = true;
  for (int i = 0; i + 1 < ranges.Size; i += 2) {
    for (unsigned int c = ranges[i]; c <= ranges[i + 1] && c != 0 && c < 0x10000u; ++c) {
      // Asked for but in neither font: counted as present, so it is not asked for again (it
      // draws as U+FFFD, which the screenshot tests find).
      st.in_atlas[c] = true;
    }
  }
  st.loaded = true;
  if (!catalog_errors.empty())
    return core::Status::Error("fonts: glyphs of the catalogs that could not be read are missing: " + catalog_errors);
  return core::Status::Ok();
}

}  // namespace

core::Status LoadAppFonts(const std::string& locale_dir, float size_px, const std::string& extra) {
  FontState& st = State();
  // What RequestGlyphs noted before the first load is kept; a second load starts afresh.
  std::vector<ImWchar> requested = st.loaded ? std::vector<ImWchar>() : std::move(st.extra);
  st = FontState();
  st.extra = std::move(requested);
  st.locale_dir = locale_dir;
  st.size_px = size_px;
  ForEachCodePoint(extra, [&](unsigned int c) { st.extra.push_back(static_cast<ImWchar>(c)); });
  return BuildAtlas(st);
}

void RequestGlyphs(const std::string& utf8) {
  FontState& st = State();
  if (!st.loaded) {  // before LoadAppFonts: kept for its build
    ForEachCodePoint(utf8, [&](unsigned int c) { st.extra.push_back(static_cast<ImWchar>(c)); });
    return;
  }
  ForEachCodePoint(utf8, [&](unsigned int c) {
    if (st.in_atlas[c]) return;
    st.in_atlas[c] = true;  // asked once
    st.pending.push_back(static_cast<ImWchar>(c));
  });
}

bool RebuildFontsIfNeeded() {
  FontState& st = State();
  if (!st.loaded || st.pending.empty() || ImGui::GetCurrentContext() == nullptr) return false;
  st.extra.insert(st.extra.end(), st.pending.begin(), st.pending.end());
  st.pending.clear();
  BuildAtlas(st);  // errors were reported by LoadAppFonts; the fonts are the same files
  return true;
}

bool AtlasCovers(const std::string& utf8) {
  const ImFont* font = ImGui::GetIO().Fonts->Fonts.empty() ? nullptr : ImGui::GetIO().Fonts->Fonts[0];
  if (font == nullptr) return false;
  bool all = true;
  ForEachCodePoint(utf8, [&](unsigned int c) {
    all = all && font->FindGlyphNoFallback(static_cast<ImWchar>(c)) != nullptr;
  });
  return all;
}

int CountReplacementGlyphs(const ImDrawData* draw_data) {
  if (draw_data == nullptr || ImGui::GetIO().Fonts->Fonts.empty()) return 0;
  const ImFont* font = ImGui::GetIO().Fonts->Fonts[0];
  const ImFontGlyph* g = font->FindGlyphNoFallback(static_cast<ImWchar>(IM_UNICODE_CODEPOINT_INVALID));
  if (g == nullptr || !g->Visible) return 0;
  int n = 0;
  for (int l = 0; l < draw_data->CmdListsCount; ++l) {
    const ImDrawList* list = draw_data->CmdLists[l];
    for (const ImDrawVert& v : list->VtxBuffer) n += (v.uv.x == g->U0 && v.uv.y == g->V0) ? 1 : 0;
  }
  return n;
}

}  // namespace pliant::app::gui
