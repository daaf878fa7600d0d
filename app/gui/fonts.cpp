// The app's fonts: Noto Sans with Noto Sans CJK SC (face 2 of the .ttc) merged in, glyph ranges from
// every msgstr of every compiled catalog plus ASCII / Latin-1 and the language menu's native names.
#include "fonts.h"

#include <imgui.h>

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

core::Status LoadAppFonts(const std::string& locale_dir, float size_px, const std::string& extra) {
  ImGuiIO& io = ImGui::GetIO();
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

  // 2. Glyph ranges: ASCII + Latin-1, the language names, `extra`, every msgstr of every catalog
  //    (and its msgid: English is shown from the msgids). The ranges must outlive the atlas
  //    build, so they live in a static (rebuilt by every call).
  ImFontGlyphRangesBuilder builder;
  builder.AddRanges(io.Fonts->GetGlyphRangesDefault());
  builder.AddText("\xE2\x80\xA6\xE2\x80\x94\xE2\x80\x93\xC2\xB5\xE2\x80\x9C\xE2\x80\x9D\xE2\x80\x9E");  // … — – µ “ ” „
  for (const Language& l : Languages()) builder.AddText(l.native_name);
  builder.AddText(extra.c_str());
  std::string catalog_errors;
  for (const Language& l : Languages()) {
    if (std::string(l.code) == "en") continue;
    const std::filesystem::path mo = std::filesystem::path(locale_dir) / l.code / "LC_MESSAGES" / "pliant.mo";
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
  static ImVector<ImWchar> ranges;
  ranges.clear();
  builder.BuildRanges(&ranges);

  // 3. Noto Sans first, the CJK face merged into it (glyphs Noto Sans has stay Noto Sans's).
  ImFontConfig latin;
  latin.OversampleH = 2;
  std::snprintf(latin.Name, sizeof(latin.Name), "Noto Sans %.0fpx", size_px);
  if (io.Fonts->AddFontFromFileTTF(LatinFontPath(), size_px, &latin, ranges.Data) == nullptr)
    return core::Status::Error(std::string("font file ") + LatinFontPath() + " could not be loaded");
  ImFontConfig cjk;
  cjk.MergeMode = true;
  cjk.FontNo = kCjkFaceIndex;
  cjk.OversampleH = 1;
  if (io.Fonts->AddFontFromFileTTF(CjkFontPath(), size_px, &cjk, ranges.Data) == nullptr)
    return core::Status::Error(std::string("font file ") + CjkFontPath() + " could not be loaded");
  if (!catalog_errors.empty())
    return core::Status::Error("fonts: glyphs of the catalogs that could not be read are missing: " + catalog_errors);
  return core::Status::Ok();
}

}  // namespace pliant::app::gui
