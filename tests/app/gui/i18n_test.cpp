// The catalogs against the sources (every msgid translated in every language, format specifiers
// kept), run-time language switching through gettext, the font atlas covering every msgstr, and
// numbers in files staying locale-independent under a German UI and C locale.
#include <gtest/gtest.h>
#include <imgui.h>
#include <imgui_internal.h>

#include <clocale>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "gui/fonts.h"
#include "gui/i18n.h"
#include "gui/labels.h"
#include "pliant/core/instrument_preset.h"
#include "pliant/curriculum/scenario.h"
#include "pliant/haptics/safety.h"
#include "number_text.h"

namespace pliant::app::gui {
namespace {

namespace fs = std::filesystem;

const std::vector<std::string> kCatalogs = {"de", "es", "fr", "zh_CN"};

struct PoEntry {
  std::string msgid, msgstr;
  bool fuzzy = false;
  int line = 0;
};

std::string Unescape(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] != '\\' || i + 1 == s.size()) { out += s[i]; continue; }
    const char c = s[++i];
    out += c == 'n' ? '\n' : c == 't' ? '\t' : c;
  }
  return out;
}

// A .po / .pot file's entries (obsolete "#~" entries left out; the header too).
std::vector<PoEntry> ReadPo(const fs::path& path) {
  std::ifstream in(path);
  std::vector<PoEntry> entries;
  PoEntry cur;
  std::string* target = nullptr;
  bool have = false, fuzzy_flag = false;
  auto flush = [&] {
    if (have && !cur.msgid.empty()) entries.push_back(cur);
    cur = PoEntry();
    have = false;
    target = nullptr;
  };
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.rfind("#~", 0) == 0) continue;
    if (line.rfind("#,", 0) == 0) {
      if (have && target == &cur.msgstr) flush();
      fuzzy_flag = line.find("fuzzy") != std::string::npos;
      continue;
    }
    if (line.rfind("msgid ", 0) == 0) {
      flush();
      have = true;
      cur.fuzzy = fuzzy_flag;
      fuzzy_flag = false;
      cur.line = n;
      target = &cur.msgid;
    } else if (line.rfind("msgstr ", 0) == 0) {
      target = &cur.msgstr;
    }
    const std::size_t q = line.find('"');
    if (target != nullptr && q != std::string::npos && line.back() == '"' && line[0] != '#')
      *target += Unescape(line.substr(q + 1, line.size() - q - 2));
  }
  flush();
  return entries;
}

// printf directives of a string in order ("%d", "%.1f", "%s"; "%%" left out).
std::vector<std::string> Directives(const std::string& s) {
  std::vector<std::string> d;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] != '%') continue;
    if (i + 1 < s.size() && s[i + 1] == '%') { ++i; continue; }
    std::size_t j = i + 1;
    while (j < s.size() && std::string("0123456789.-+ #lhzjt*$").find(s[j]) != std::string::npos) ++j;
    if (j < s.size()) d.push_back(s.substr(i, j - i + 1));
    i = j;
  }
  return d;
}

// Every problem of `po` against the msgids of the sources: missing, empty, fuzzy, format changed.
std::vector<std::string> CatalogProblems(const std::vector<PoEntry>& pot, const fs::path& po) {
  std::map<std::string, PoEntry> by_id;
  for (const PoEntry& e : ReadPo(po)) by_id[e.msgid] = e;
  std::vector<std::string> problems;
  for (const PoEntry& want : pot) {
    const auto it = by_id.find(want.msgid);
    const std::string where = po.filename().string() + ": msgid \"" + want.msgid + "\"";
    if (it == by_id.end()) problems.push_back(where + " is missing");
    else if (it->second.msgstr.empty()) problems.push_back(where + " has no translation");
    else if (it->second.fuzzy) problems.push_back(where + " is fuzzy");
    else if (Directives(want.msgid) != Directives(it->second.msgstr))
      problems.push_back(where + " changes the format specifiers");
  }
  return problems;
}

int Shell(const std::string& cmd) {
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

// A fresh per-process directory, removed when the test program exits (they were left in /tmp).
fs::path TempDir(const std::string& name) {
  struct Made {
    std::vector<fs::path> dirs;
    ~Made() {
      std::error_code ec;
      for (const fs::path& d : dirs) fs::remove_all(d, ec);
    }
  };
  static Made made;
  const fs::path d = fs::temp_directory_path() / ("pliant_i18n_test_" + name + "_" + std::to_string(getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  made.dirs.push_back(d);
  return d;
}

// xgettext over the app's UI sources, as scripts/update-po runs it.
std::vector<PoEntry> SourceMsgids() {
  const fs::path src = fs::path(PLIANT_I18N_DIR).parent_path() / "app" / "gui";
  const fs::path pot = TempDir("pot") / "pliant.pot";
  std::string cmd = "xgettext --from-code=UTF-8 -k_ -kN_ --c++ -o " + pot.string();
  for (const auto& e : fs::directory_iterator(src)) {
    const std::string ext = e.path().extension().string();
    if (ext == ".cpp" || ext == ".h") cmd += " " + e.path().string();
  }
  EXPECT_EQ(Shell(cmd), 0) << cmd;
  return ReadPo(pot);
}

TEST(I18n, EveryMsgidOfTheSourcesIsTranslatedInEveryCatalog) {
  const std::vector<PoEntry> pot = SourceMsgids();
  // The skeleton alone has a dozen strings; an empty extraction would make the check vacuous.
  ASSERT_GE(pot.size(), 10u);
  for (const std::string& lang : kCatalogs) {
    const fs::path po = fs::path(PLIANT_I18N_DIR) / (lang + ".po");
    ASSERT_TRUE(fs::exists(po)) << po;
    for (const std::string& p : CatalogProblems(pot, po)) ADD_FAILURE() << p << " (run scripts/update-po)";
    // msgfmt checks the c-format entries' specifiers and the header.
    EXPECT_EQ(Shell("msgfmt --check --output-file=/dev/null " + po.string()), 0) << po;
  }
}

TEST(I18n, CompletenessCheckFailsOnAMissingEmptyFuzzyOrReformattedEntry) {
  const std::vector<PoEntry> pot = {{"Review", "", false, 0}, {"Servo idle", "", false, 0},
                                    {"%d overruns", "", false, 0}, {"Trainee", "", false, 0}};
  const fs::path dir = TempDir("missing");
  // The real German catalog with "Review" removed.
  {
    std::ifstream in(fs::path(PLIANT_I18N_DIR) / "de.po");
    std::stringstream ss;
    ss << in.rdbuf();
    std::string text = ss.str();
    const std::size_t at = text.find("msgid \"Review\"");
    ASSERT_NE(at, std::string::npos);
    text.erase(at, text.find('\n', text.find("msgstr", at)) - at + 1);
    std::ofstream(dir / "de.po") << text
                                 << "\n#, fuzzy\nmsgid \"Servo idle\"\nmsgstr \"Servo ruht\"\n"
                                    "\nmsgid \"%d overruns\"\nmsgstr \"Überläufe\"\n";
  }
  const std::vector<std::string> problems = CatalogProblems(pot, dir / "de.po");
  std::string all;
  for (const std::string& p : problems) all += p + "\n";
  EXPECT_NE(all.find("msgid \"Review\" is missing"), std::string::npos) << all;
  EXPECT_NE(all.find("msgid \"Servo idle\" is fuzzy"), std::string::npos) << all;
  EXPECT_NE(all.find("msgid \"%d overruns\" changes the format specifiers"), std::string::npos) << all;
  EXPECT_EQ(all.find("\"Trainee\""), std::string::npos) << all;  // translated: no problem
  EXPECT_EQ(problems.size(), 3u) << all;
  // An empty msgstr.
  std::ofstream(dir / "fr.po") << "msgid \"Trainee\"\nmsgstr \"\"\n";
  const std::vector<std::string> empty = CatalogProblems({{"Trainee", "", false, 0}}, dir / "fr.po");
  ASSERT_EQ(empty.size(), 1u);
  EXPECT_NE(empty[0].find("has no translation"), std::string::npos);
}

TEST(I18n, LanguageSwitchesAtRunTime) {
  std::string error;
  ASSERT_TRUE(InitI18n(PLIANT_LOCALE_DIR, &error)) << error;
  for (const std::string& lang : kCatalogs) {
    SetLanguage(lang);
    EXPECT_EQ(CurrentLanguage(), lang);
    for (const PoEntry& e : ReadPo(fs::path(PLIANT_I18N_DIR) / (lang + ".po"))) {
      EXPECT_STREQ(Translate(e.msgid.c_str()), e.msgstr.c_str()) << lang << ": " << e.msgid;
    }
  }
  SetLanguage("en");
  EXPECT_STREQ(Translate("Review"), "Review");
  SetLanguage("de");
  EXPECT_STREQ(Translate("Review"), "Auswertung");
  SetLanguage("xx");  // unknown: English
  EXPECT_EQ(CurrentLanguage(), "en");
  EXPECT_STREQ(Translate("Review"), "Review");
  EXPECT_STREQ(Translate(""), "");  // not the catalog header
}

TEST(I18n, CompiledCatalogsHoldEveryTranslation) {
  for (const std::string& lang : kCatalogs) {
    std::vector<std::pair<std::string, std::string>> mo;
    const fs::path path = fs::path(PLIANT_LOCALE_DIR) / lang / "LC_MESSAGES" / "pliant.mo";
    ASSERT_TRUE(ReadCompiledCatalog(path.string(), &mo).ok()) << path;
    std::map<std::string, std::string> m(mo.begin(), mo.end());
    for (const PoEntry& e : ReadPo(fs::path(PLIANT_I18N_DIR) / (lang + ".po"))) {
      if (e.fuzzy) continue;
      EXPECT_EQ(m[e.msgid], e.msgstr) << lang << ": " << e.msgid;
    }
  }
  std::vector<std::pair<std::string, std::string>> none;
  const core::Status bad = ReadCompiledCatalog(std::string(PLIANT_I18N_DIR) + "/de.po", &none);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("de.po: not a compiled gettext catalog"), std::string::npos) << bad.message();
}

TEST(I18n, FontAtlasHasAGlyphForEveryCharacterOfEveryTranslation) {
  ImGui::CreateContext();
  const core::Status s = LoadAppFonts(PLIANT_LOCALE_DIR, kAppFontSizePx);
  ASSERT_TRUE(s.ok()) << s.message();
  ImGuiIO& io = ImGui::GetIO();
  unsigned char* pixels = nullptr;
  int w = 0, h = 0;
  io.Fonts->GetTexDataAsAlpha8(&pixels, &w, &h);
  ASSERT_NE(pixels, nullptr);
  // Strings-only ranges keep the atlas small (the full CJK range would need 4096^2).
  EXPECT_LE(w, 2048);
  EXPECT_LE(h, 2048);
  ImFont* font = io.Fonts->Fonts[0];
  int checked = 0;
  for (const std::string& lang : kCatalogs) {
    for (const PoEntry& e : ReadPo(fs::path(PLIANT_I18N_DIR) / (lang + ".po"))) {
      const char* p = e.msgstr.c_str();
      const char* end = p + e.msgstr.size();
      while (p < end) {
        unsigned int c = 0;
        p += ImTextCharFromUtf8(&c, p, end);
        if (c < 0x20) continue;
        EXPECT_NE(font->FindGlyphNoFallback(static_cast<ImWchar>(c)), nullptr)
            << lang << ": U+" << std::hex << c << " of \"" << e.msgstr << "\"";
        ++checked;
      }
    }
  }
  EXPECT_GT(checked, 100);
  // A CJK glyph the catalogs do not use is not in the atlas (the ranges come from the strings).
  EXPECT_EQ(font->FindGlyphNoFallback(static_cast<ImWchar>(0x9F8D)), nullptr);  // 龍
  ImGui::DestroyContext();
}

TEST(I18n, GlyphsOfATextMetLaterAreAddedToTheAtlasBetweenFrames) {
  ImGui::CreateContext();
  ASSERT_TRUE(LoadAppFonts(PLIANT_LOCALE_DIR, kAppFontSizePx).ok());
  ImFont* font = ImGui::GetIO().Fonts->Fonts[0];
  // A missing glyph is drawn as U+FFFD (not '?', which texts contain).
  EXPECT_EQ(font->FallbackChar, static_cast<ImWchar>(0xFFFD));
  const std::string name = "\xE9\xBE\x8D\xE4\xB9\x8B\xE4\xBB\x8B \xC5\x81ukasz";  // 龍之介 Łukasz
  EXPECT_FALSE(AtlasCovers(name));
  EXPECT_FALSE(RebuildFontsIfNeeded()) << "nothing requested yet";
  RequestGlyphs(name);
  EXPECT_TRUE(RebuildFontsIfNeeded());
  font = ImGui::GetIO().Fonts->Fonts[0];  // a new atlas: a new font
  EXPECT_TRUE(AtlasCovers(name));
  EXPECT_NE(font->FindGlyphNoFallback(static_cast<ImWchar>(0x9F8D)), nullptr);  // 龍
  // Asked once: no second rebuild for the same text, nor for a code point neither font has.
  RequestGlyphs(name);
  EXPECT_FALSE(RebuildFontsIfNeeded());
  RequestGlyphs("\xE0\xB8\xAA");  // Thai SO SUA: in neither font
  EXPECT_TRUE(RebuildFontsIfNeeded());
  RequestGlyphs("\xE0\xB8\xAA");
  EXPECT_FALSE(RebuildFontsIfNeeded());
  EXPECT_FALSE(AtlasCovers("\xE0\xB8\xAA"));
  ImGui::DestroyContext();
}

TEST(I18n, EngineCodesAreShownAsTranslatedWordsAndNumbersInTheLanguagesFormat) {
  std::string error;
  ASSERT_TRUE(InitI18n(PLIANT_LOCALE_DIR, &error)) << error;
  for (const std::string lang : {"en", "de", "es", "fr", "zh_CN"}) {
    SetLanguage(lang);
    // Every safety event kind has words, in every language (not the snake_case code).
    for (int b = 0; b < haptics::kSafetyEventKinds; ++b) {
      const std::string code = haptics::SafetyEventName(static_cast<haptics::SafetyEvent>(1u << b));
      const std::string label = SafetyEventLabel(code);
      EXPECT_NE(label, code) << lang;
      EXPECT_EQ(label.find('_'), std::string::npos) << lang << ": " << label;
    }
    for (const char* zone : {"floor", "mesial", "distal", "buccal", "lingual", "gingiva", "working length"})
      EXPECT_FALSE(ZoneLabel(zone).empty()) << zone;
    if (lang != "en") {
      EXPECT_NE(ZoneLabel("floor"), "floor") << lang;
    }
    EXPECT_EQ(ZoneLabel("my own zone"), "my own zone");  // an instructor's name stays as written
  }
  SetLanguage("en");
  EXPECT_EQ(LocalNumber(1.25, 2), "1.25");
  EXPECT_EQ(LocalNumber(20.5, 1), "20.5");
  SetLanguage("zh_CN");
  EXPECT_EQ(LocalNumber(1.5, 1), "1.5");
  SetLanguage("de");
  EXPECT_EQ(LocalNumber(1.5, 1), "1,5");
  EXPECT_EQ(LocalNumber(2.0, 2), "2,00");
  // Quality in words: counts with their meaning, the kind of each fault.
  curriculum::QualityStamp q;
  q.trustworthy = false;
  q.overruns = 2;
  q.safety_faults = {{"deadline_miss", 2}};
  q.reasons = {"2 overruns", "2 safety faults (deadline_miss 2)"};
  const std::string de = QualityReasonsText(q);
  EXPECT_EQ(de.find("deadline_miss"), std::string::npos) << de;
  EXPECT_NE(de.find(SafetyEventLabel("deadline_miss")), std::string::npos) << de;
  EXPECT_NE(de.find(": 2"), std::string::npos) << de;
  SetLanguage("en");
  EXPECT_EQ(QualityReasonsText(curriculum::QualityStamp()), "");
}

TEST(I18n, InstrumentPresetDescriptionsAndScenarioTitlesAreTranslated) {
  // Issue 15 item 14: titles and instrument descriptions stayed English in de and zh_CN.
  std::string error;
  ASSERT_TRUE(InitI18n(PLIANT_LOCALE_DIR, &error)) << error;
  for (const std::string lang : {"de", "es", "fr", "zh_CN"}) {
    SetLanguage(lang);
    for (const std::string& name : core::InstrumentPresetNames()) {
      core::InstrumentPreset preset;
      ASSERT_TRUE(core::FindInstrumentPreset(name, &preset).ok());
      EXPECT_NE(InstrumentDescriptionText(preset.description), preset.description)
          << lang << ": preset " << name << " (its description changed in core without the catalog?)";
    }
    for (const auto& entry : fs::directory_iterator(fs::path(PLIANT_ASSET_DIR) / "scenarios")) {
      curriculum::ScenarioSpec spec;
      ASSERT_TRUE(curriculum::ParseScenarioFile(entry.path().string(), &spec).ok()) << entry.path();
      EXPECT_NE(curriculum::ScenarioTitle(spec, lang), spec.title) << lang << ": " << entry.path();
      EXPECT_NE(InstrumentDescriptionText(spec.scene.instrument.description), spec.scene.instrument.description)
          << lang << ": " << entry.path();
    }
  }
  SetLanguage("en");
  EXPECT_EQ(InstrumentDescriptionText("my own wire"), "my own wire");
}

// A German locale of the C library (generated with localedef into a temporary folder: the machine
// may have none installed). Empty when localedef is missing.
std::string GermanLocaleDir() {
  const fs::path dir = fs::temp_directory_path() / "pliant_i18n_test_locales";
  if (fs::exists(dir / "de_DE.utf8" / "LC_NUMERIC")) return dir.string();
  fs::create_directories(dir);
  if (Shell("localedef -i de_DE -f UTF-8 " + (dir / "de_DE.utf8").string() + " >/dev/null 2>&1") > 1) return "";
  return fs::exists(dir / "de_DE.utf8" / "LC_NUMERIC") ? dir.string() : "";
}

TEST(I18n, NumbersInFilesKeepTheDecimalPointUnderAGermanLocale) {
  const std::string locales = GermanLocaleDir();
  ASSERT_FALSE(locales.empty()) << "localedef could not build de_DE.UTF-8 (Debian package locales)";
  setenv("LOCPATH", locales.c_str(), 1);
  ASSERT_NE(std::setlocale(LC_ALL, "de_DE.UTF-8"), nullptr);
  std::string error;
  InitI18n(PLIANT_LOCALE_DIR, &error);
  std::setlocale(LC_ALL, "de_DE.UTF-8");  // the worst case: numbers too in the German locale
  SetLanguage("de");
  // The C library now writes a decimal comma (the precondition that makes this test able to fail).
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.2f", 1.25);
  ASSERT_STREQ(buf, "1,25");
  // number_text.h and nlohmann keep the point.
  EXPECT_EQ(Fixed(1.25, 2), "1.25");
  EXPECT_EQ(Significant(0.0123456, 3), "0.0123");
  EXPECT_EQ(Significant(-1.5e-7, 2), "-1.5e-07");
  EXPECT_EQ(nlohmann::json(1.25).dump(), "1.25");
  EXPECT_EQ(nlohmann::json({{"force_n", 0.5}}).dump(), "{\"force_n\":0.5}");
  EXPECT_DOUBLE_EQ(nlohmann::json::parse("{\"x\": 2.5}")["x"].get<double>(), 2.5);
  std::setlocale(LC_ALL, "C");
  unsetenv("LOCPATH");
  SetLanguage("en");
}

TEST(I18n, InitWithoutCatalogsReportsTheFolder) {
  std::string error;
  const fs::path empty = TempDir("empty");
  // The folder has none: English, and the error names the folder (unless an installed catalog
  // was found instead).
  if (!InitI18n(empty.string(), &error)) {
    EXPECT_NE(error.find(empty.string()), std::string::npos) << error;
  }
  SetLanguage("de");
  EXPECT_NE(Translate("Review"), nullptr);
  ASSERT_TRUE(InitI18n(PLIANT_LOCALE_DIR, &error)) << error;
  SetLanguage("en");
}

}  // namespace
}  // namespace pliant::app::gui
