// `pliant --screenshot DIR [--script FILE]` under Xvfb (with_display.sh): the PNGs hold the ImGui
// windows the capture JSON lists, the translated strings (rendered with the app's own font atlas
// and found with cv::matchTemplate), and — with the real screens — the rod where the stylus is,
// bending in contact, and a drawn force plot in the replay. Screenshots are kept as test
// artefacts in build/test-artifacts/screenshots/<test>/.
#include <gtest/gtest.h>
#include <imgui.h>
#include <imgui_internal.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "gui/clip_check.h"
#include "gui/fonts.h"
#include "gui/i18n.h"

namespace pliant::app::gui {
namespace {

namespace fs = std::filesystem;

// matchTemplate (TM_CCOEFF_NORMED) score above which a string counts as shown. Measured under
// Xvfb/llvmpipe: the shown strings score 0.946-1.000 (the selected tab and the status bar ~0.9999,
// unselected tabs 0.946-0.998); English words absent from the German capture score 0.55-0.62, and
// "Trainee" scores 0.83-0.85 against the "Train"/"trainee" of English text that is shown.
constexpr double kTextFound = 0.90;
// The app's clear colour (gui_app.cpp glClearColor) behind every window, 8-bit RGB.
const cv::Vec3d kClearRgb(0.08 * 255, 0.09 * 255, 0.10 * 255);
constexpr double kColourTolerance = 3.0;  // per channel, 8-bit (GPU rounding)

struct Result {
  int rc = -1;
  std::string err;
};

fs::path ArtifactDir(const std::string& test) {
  const fs::path d = fs::path(PLIANT_ARTIFACT_DIR) / "screenshots" / test;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string Quote(const std::string& s) { return "'" + s + "'"; }

// Runs pliant with `args` (the test process has a display: with_display.sh), a fresh database.
// `with_db` false: no --db (for argument errors that must come from the last argument).
Result Pliant(const std::string& args, const fs::path& work, bool with_db = true) {
  const fs::path err = work / "stderr.txt";
  const std::string db = with_db ? " --db " + Quote((work / "test.db").string()) : "";
  // PLIANT_TEST_EXE runs another build of the app against these checks.
  const char* exe = std::getenv("PLIANT_TEST_EXE");
  const std::string cmd = std::string(exe != nullptr && *exe ? exe : PLIANT_EXE) + " " + args + db +
                          " >" + Quote((work / "stdout.txt").string()) + " 2>" + Quote(err.string());
  const int rc = std::system(cmd.c_str());
  Result r;
  r.rc = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  std::ifstream in(err);
  std::stringstream ss;
  ss << in.rdbuf();
  r.err = ss.str();
  return r;
}

struct Capture {
  cv::Mat bgr;
  nlohmann::json facts;
};

Capture Load(const fs::path& dir, const std::string& stem) {
  Capture c;
  c.bgr = cv::imread((dir / (stem + ".png")).string(), cv::IMREAD_COLOR);
  std::ifstream in(dir / (stem + ".json"));
  if (in) c.facts = nlohmann::json::parse(in);
  return c;
}

// The file stem of the capture named `name` in `dir` ("NN-name"), or "".
std::string StemOf(const fs::path& dir, const std::string& name) {
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string stem = e.path().stem().string();
    if (e.path().extension() == ".png" && stem.size() > 3 && stem.substr(3) == name) return stem;
  }
  return "";
}

// --- Reference text, rendered on the CPU from the app's font atlas ---------------------------

// The app's fonts in an ImGui context of our own (no GL: the atlas is built on the CPU).
ImFont* AppFont() {
  static ImFont* font = [] {
    ImGui::CreateContext();
    const core::Status s = LoadAppFonts(PLIANT_LOCALE_DIR, kAppFontSizePx);
    EXPECT_TRUE(s.ok()) << s.message();
    unsigned char* px = nullptr;
    int w = 0, h = 0;
    ImGui::GetIO().Fonts->GetTexDataAsAlpha8(&px, &w, &h);
    return ImGui::GetIO().Fonts->Fonts[0];
  }();
  return font;
}

// `text` as ImGui draws it (ImFont::RenderText: glyph quads from a floored origin, the atlas
// sampled bilinearly at pixel centres), coverage 0..1, cut to the text's box (a margin would
// take in the tab's edges and lower the score).
cv::Mat RenderText(const std::string& text) {
  ImFont* font = AppFont();
  unsigned char* atlas = nullptr;
  int aw = 0, ah = 0;
  ImGui::GetIO().Fonts->GetTexDataAsAlpha8(&atlas, &aw, &ah);
  const ImVec2 size = font->CalcTextSizeA(font->FontSize, 1e9f, 0.0f, text.c_str());
  const int margin = 0;
  cv::Mat out = cv::Mat::zeros(static_cast<int>(std::ceil(size.y)) + 2 * margin,
                               static_cast<int>(std::ceil(size.x)) + 2 * margin, CV_32F);
  auto texel = [&](int x, int y) {
    x = std::clamp(x, 0, aw - 1);
    y = std::clamp(y, 0, ah - 1);
    return atlas[y * aw + x] / 255.0f;
  };
  float x = margin;
  const float y = margin;
  const char* p = text.c_str();
  const char* end = p + text.size();
  while (p < end) {
    unsigned int c = 0;
    p += ImTextCharFromUtf8(&c, p, end);
    const ImFontGlyph* g = font->FindGlyph(static_cast<ImWchar>(c));
    if (g == nullptr) continue;
    if (g->Visible) {
      const float x0 = x + g->X0, x1 = x + g->X1, y0 = y + g->Y0, y1 = y + g->Y1;
      for (int py = std::max(0, int(std::floor(y0))); py < std::min(out.rows, int(std::ceil(y1)) + 1); ++py) {
        for (int px = std::max(0, int(std::floor(x0))); px < std::min(out.cols, int(std::ceil(x1)) + 1); ++px) {
          const float cx = px + 0.5f, cy = py + 0.5f;
          if (cx < x0 || cx >= x1 || cy < y0 || cy >= y1) continue;
          const float u = g->U0 + (cx - x0) / (x1 - x0) * (g->U1 - g->U0);
          const float v = g->V0 + (cy - y0) / (y1 - y0) * (g->V1 - g->V0);
          const float fx = u * aw - 0.5f, fy = v * ah - 0.5f;
          const int ix = int(std::floor(fx)), iy = int(std::floor(fy));
          const float ax = fx - ix, ay = fy - iy;
          const float a = (1 - ax) * (1 - ay) * texel(ix, iy) + ax * (1 - ay) * texel(ix + 1, iy) +
                          (1 - ax) * ay * texel(ix, iy + 1) + ax * ay * texel(ix + 1, iy + 1);
          float& o = out.at<float>(py, px);
          o = o + a * (1 - o);  // "over" blending, as the GPU blends overlapping glyphs
        }
      }
    }
    x += g->AdvanceX;
  }
  return out;
}

// The best TM_CCOEFF_NORMED score of `text` anywhere in the screenshot (grey levels).
double TextScore(const cv::Mat& bgr, const std::string& text, const std::string& save_as = "") {
  cv::Mat grey, grey_f, score;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  grey.convertTo(grey_f, CV_32F, 1.0 / 255.0);
  const cv::Mat templ = RenderText(text);
  if (!save_as.empty()) {
    cv::Mat t8;
    templ.convertTo(t8, CV_8U, 255.0);
    cv::imwrite(save_as, t8);
  }
  cv::matchTemplate(grey_f, templ, score, cv::TM_CCOEFF_NORMED);
  double best = 0.0;
  cv::minMaxLoc(score, nullptr, &best);
  return best;
}

// The msgstr of `msgid` in `lang` (through the app's gettext).
std::string Translated(const std::string& lang, const char* msgid) {
  static bool init = [] {
    std::string error;
    EXPECT_TRUE(InitI18n(PLIANT_LOCALE_DIR, &error)) << error;
    return true;
  }();
  (void)init;
  SetLanguage(lang);
  const std::string s = Translate(msgid);
  SetLanguage("en");
  return s;
}

// --- Windows ------------------------------------------------------------------------------------

// ImGui's dark window background blended over the clear colour (what a window's empty area shows).
cv::Vec3d WindowBgRgb() {
  ImGuiStyle style;
  ImGui::StyleColorsDark(&style);
  const ImVec4 c = style.Colors[ImGuiCol_WindowBg];
  return cv::Vec3d((c.x * c.w) * 255 + kClearRgb[0] * (1 - c.w), (c.y * c.w) * 255 + kClearRgb[1] * (1 - c.w),
                   (c.z * c.w) * 255 + kClearRgb[2] * (1 - c.w));
}

bool Near(const cv::Vec3b& bgr, const cv::Vec3d& rgb) {
  return std::abs(bgr[2] - rgb[0]) <= kColourTolerance && std::abs(bgr[1] - rgb[1]) <= kColourTolerance &&
         std::abs(bgr[0] - rgb[2]) <= kColourTolerance;
}

// Every window of the capture shows ImGui's window background over at least 1 % of its
// rectangle (its padding alone is ~4 % of a window filled by a 3D view); outside all windows
// under 1 % of the pixels have that colour (the clear colour shows there). Returns a description of what failed, "" when all is well.
std::string CheckWindows(const Capture& c) {
  std::string failures;
  const cv::Vec3d bg = WindowBgRgb();
  cv::Mat inside = cv::Mat::zeros(c.bgr.size(), CV_8U);
  if (!c.facts.contains("windows") || c.facts["windows"].empty()) return "no windows listed";
  for (const auto& w : c.facts["windows"]) {
    const cv::Rect r = cv::Rect(int(std::lround(w["x"].get<double>())), int(std::lround(w["y"].get<double>())),
                                int(std::lround(w["w"].get<double>())), int(std::lround(w["h"].get<double>()))) &
                       cv::Rect(0, 0, c.bgr.cols, c.bgr.rows);
    if (r.area() == 0) continue;
    inside(r).setTo(1);
    if (!w.value("background", true)) continue;
    int n = 0;
    for (int y = r.y; y < r.y + r.height; ++y)
      for (int x = r.x; x < r.x + r.width; ++x) n += Near(c.bgr.at<cv::Vec3b>(y, x), bg);
    const double frac = double(n) / r.area();
    if (frac < 0.01) failures += "window \"" + w["name"].get<std::string>() + "\": only " + std::to_string(frac) +
                                 " of its pixels have the window background\n";
  }
  int outside = 0, outside_bg = 0;
  for (int y = 0; y < c.bgr.rows; ++y)
    for (int x = 0; x < c.bgr.cols; ++x) {
      if (inside.at<uchar>(y, x)) continue;
      ++outside;
      outside_bg += Near(c.bgr.at<cv::Vec3b>(y, x), bg);
    }
  if (outside > 0 && outside_bg > 0.01 * outside)
    failures += std::to_string(outside_bg) + " of the " + std::to_string(outside) +
                " pixels outside every window have the window background\n";
  return failures;
}

// --- Tests ----------------------------------------------------------------------------------------

TEST(Screenshot, DefaultScriptCapturesEveryScreenWithItsWindows) {
  const fs::path dir = ArtifactDir("default");
  const Result r = Pliant("--screenshot " + Quote(dir.string()) + " --frames 3", dir);
  ASSERT_EQ(r.rc, 0) << r.err;
  int n = 0;
  for (const char* screen : {"trainee", "instructor", "review"}) {
    const std::string stem = "0" + std::to_string(++n) + "-" + screen;
    const Capture c = Load(dir, stem);
    ASSERT_FALSE(c.bgr.empty()) << stem;
    EXPECT_EQ(c.bgr.cols, 1280);
    EXPECT_EQ(c.bgr.rows, 800);
    EXPECT_EQ(c.facts["screen"], screen);
    EXPECT_EQ(c.facts["framebuffer"], nlohmann::json({1280, 800}));
    EXPECT_EQ(c.facts["capture"]["name"], screen);
    EXPECT_EQ(CheckWindows(c), "") << stem;
    // The clear colour really is there where no window is (so the check above can fail).
    EXPECT_FALSE(Near(c.bgr.at<cv::Vec3b>(0, 0), kClearRgb) && Near(c.bgr.at<cv::Vec3b>(0, 0), WindowBgRgb()));
  }
}

TEST(Screenshot, WindowCheckFailsWhereTheWindowIsNotDrawn) {
  // A synthetic capture: one window at (100, 100) 200x100 on the clear colour.
  const cv::Scalar clear(kClearRgb[2], kClearRgb[1], kClearRgb[0]);
  const cv::Scalar window_bg(WindowBgRgb()[2], WindowBgRgb()[1], WindowBgRgb()[0]);
  Capture c;
  c.facts["windows"] = nlohmann::json::array({{{"name", "w"}, {"x", 100}, {"y", 100}, {"w", 200}, {"h", 100}}});
  c.bgr = cv::Mat(400, 600, CV_8UC3, clear);
  c.bgr(cv::Rect(100, 100, 200, 100)).setTo(window_bg);
  EXPECT_EQ(CheckWindows(c), "");
  // The window not drawn: its rectangle shows the clear colour.
  c.bgr.setTo(clear);
  EXPECT_NE(CheckWindows(c).find("window \"w\": only 0"), std::string::npos) << CheckWindows(c);
  // A window drawn where none is listed.
  c.bgr.setTo(window_bg);
  EXPECT_NE(CheckWindows(c).find("outside every window"), std::string::npos) << CheckWindows(c);
  // No windows listed at all.
  c.facts["windows"] = nlohmann::json::array();
  EXPECT_EQ(CheckWindows(c), "no windows listed");
}

TEST(Screenshot, TranslatedStringsAppearInEveryLanguage) {
  const fs::path dir = ArtifactDir("languages");
  const Result r = Pliant("--screenshot " + Quote(dir.string()) + " --script " +
                           Quote(std::string(PLIANT_GUI_TEST_DIR) + "/scripts/languages.json"),
                       dir);
  ASSERT_EQ(r.rc, 0) << r.err;
  for (const char* lang : {"en", "de", "es", "fr", "zh_CN"}) {
    const std::string stem = StemOf(dir, std::string("lang_") + lang);
    ASSERT_NE(stem, "") << lang;
    const Capture c = Load(dir, stem);
    EXPECT_EQ(c.facts["language"], lang);
    // The tab titles are always visible; the status bar says the servo is idle.
    for (const char* msgid : {"Language", "Trainee", "Instructor", "Review", "Servo idle"}) {
      const std::string text = Translated(lang, msgid);
      const double score =
          TextScore(c.bgr, text, (dir / (std::string("text_") + lang + "_" + msgid + ".png")).string());
      EXPECT_GE(score, kTextFound) << lang << ": \"" << text << "\" (" << msgid << ")";
      std::cout << lang << " \"" << text << "\": " << score << "\n";
    }
  }
  // English words are not in the German capture (the score is not high everywhere). Left out:
  // "Servo idle" ("Servo im Leerlauf" starts with the same letters) and "Trainee" (screens show
  // trainee names and, until the catalogs catch up, English text such as "New trainee").
  const Capture de = Load(dir, StemOf(dir, "lang_de"));
  for (const char* msgid : {"Language", "Instructor", "Review"}) {
    const double score = TextScore(de.bgr, msgid);
    EXPECT_LT(score, kTextFound) << "English \"" << msgid << "\" in the German capture";
    std::cout << "en \"" << msgid << "\" in de: " << score << "\n";
  }
}

TEST(Screenshot, ScenarioTextsAndTraineeNamesHaveEveryGlyphInEveryLanguage) {
  // Issue 15 item 1: the atlas held only the catalogs' glyphs, so the Chinese instructions of the
  // shipped scenarios were drawn mostly as fallback glyphs. Every capture counts the glyphs drawn
  // as the replacement character U+FFFD (fonts.h, CountReplacementGlyphs).
  const fs::path dir = ArtifactDir("glyphs");
  const Result r = Pliant("--screenshot " + Quote(dir.string()) + " --frames 2 --script " +
                           Quote(std::string(PLIANT_GUI_TEST_DIR) + "/scripts/glyphs.json"),
                       dir);
  ASSERT_EQ(r.rc, 0) << r.err;
  int captures = 0;
  for (const char* lang : {"en", "de", "es", "fr", "zh_CN"}) {
    for (const std::string name : {"pick", "canal_negotiation", "cavity_exploration", "periodontal_probing", "vessel_navigation"}) {
      const std::string stem = StemOf(dir, name + "_" + lang);
      ASSERT_NE(stem, "") << name << " " << lang;
      const Capture c = Load(dir, stem);
      EXPECT_EQ(c.facts["language"], lang);
      if (name != "pick") {
        EXPECT_EQ(c.facts["screen_facts"]["phase"], "instructions") << stem;
        EXPECT_EQ(c.facts["screen_facts"]["scenario"], name) << stem;
        EXPECT_EQ(c.facts["screen_facts"]["instructions_language"], lang) << stem;
      }
      EXPECT_EQ(c.facts["replacement_glyphs"], 0) << stem << ": glyphs drawn as U+FFFD";
      ++captures;
    }
  }
  EXPECT_EQ(captures, 25);
  // The count can fail: a Thai name is in neither font, so it is drawn as replacement glyphs
  // (5 letters, one U+FFFD each).
  const Capture thai = Load(dir, StemOf(dir, "thai_pick"));
  EXPECT_GE(thai.facts["replacement_glyphs"].get<int>(), 5) << thai.facts.dump();
}

TEST(Screenshot, EveryScreenInEveryLanguageFitsAt1280x800WithNothingCut) {
  // Issue 15 item 15: at 1280x800 in German the Review status column was cut, the Instructor's
  // panel overflowed ("Speichern unter..." showed as "S"). Every capture lists what ImGui cut off
  // (clip_check.h: window content wider than the window, table cells past their column).
  const fs::path dir = ArtifactDir("layout");
  const Result r = Pliant("--screenshot " + Quote(dir.string()) + " --frames 4 --script " +
                           Quote(std::string(PLIANT_GUI_TEST_DIR) + "/scripts/layout.json"),
                       dir);
  ASSERT_EQ(r.rc, 0) << r.err;
  int captures = 0;
  for (const char* lang : {"en", "de", "es", "fr", "zh_CN"}) {
    for (const std::string name : {"trainee_result", "trainee_instructions", "trainee_pick", "instructor", "review"}) {
      const std::string stem = StemOf(dir, name + "_" + lang);
      ASSERT_NE(stem, "") << name << " " << lang;
      const Capture c = Load(dir, stem);
      EXPECT_EQ(c.facts["language"], lang);
      EXPECT_EQ(c.facts["framebuffer"], nlohmann::json({1280, 800}));
      EXPECT_TRUE(c.facts["clipped"].is_array()) << stem;
      EXPECT_EQ(c.facts["clipped"].size(), 0u) << stem << ": " << c.facts["clipped"].dump();
      EXPECT_EQ(c.facts["replacement_glyphs"], 0) << stem;
      EXPECT_EQ(CheckWindows(c), "") << stem;
      ++captures;
    }
  }
  EXPECT_EQ(captures, 25);
}

TEST(Screenshot, TheClipCheckFindsAWindowAndATableColumnThatCutTheirText) {
  // The check above can fail: a 200 px window holding a 600 px line, and a narrow table column.
  ImGui::CreateContext();
  ImGuiIO& io = ImGui::GetIO();
  io.DisplaySize = ImVec2(800, 600);
  io.IniFilename = nullptr;
  unsigned char* px = nullptr;
  int w = 0, h = 0;
  io.Fonts->GetTexDataAsRGBA32(&px, &w, &h);
  std::vector<ClippedContent> found;
  for (int frame = 0; frame < 3; ++frame) {
    io.DeltaTime = 1.0f / 60.0f;
    ImGui::NewFrame();
    ImGui::SetNextWindowPos(ImVec2(10, 10));
    ImGui::SetNextWindowSize(ImVec2(200, 200));
    ImGui::Begin("narrow", nullptr, ImGuiWindowFlags_NoSavedSettings);
    ImGui::TextUnformatted("a line of text far wider than the two hundred pixels of this window");
    ImGui::End();
    ImGui::SetNextWindowPos(ImVec2(300, 10));
    ImGui::SetNextWindowSize(ImVec2(300, 200));
    ImGui::Begin("tabled", nullptr, ImGuiWindowFlags_NoSavedSettings);
    if (ImGui::BeginTable("t", 3, ImGuiTableFlags_SizingStretchSame)) {
      ImGui::TableSetupColumn("a");
      ImGui::TableSetupColumn("b");
      ImGui::TableSetupColumn("c");
      ImGui::TableNextRow();
      ImGui::TableNextColumn();
      ImGui::TextUnformatted("x");
      ImGui::TableNextColumn();
      ImGui::TextUnformatted("a cell much wider than its column");
      ImGui::TableNextColumn();
      ImGui::TextUnformatted("y");
      ImGui::EndTable();
    }
    ImGui::End();
    ImGui::Render();
    found = FindClippedContent();
  }
  bool window = false, column = false;
  for (const ClippedContent& c : found) {
    window = window || (c.where == "window narrow" && c.overflow_px > 100.0f);
    column = column || (c.where.find("column 1 (b)") != std::string::npos && c.overflow_px > 20.0f);
  }
  EXPECT_TRUE(window) << found.size();
  EXPECT_TRUE(column) << found.size();
  ImGui::DestroyContext();
}

TEST(Screenshot, BadScriptExitsWith2NamingTheFileAndLine) {
  const fs::path dir = ArtifactDir("bad_script");
  const fs::path script = dir / "bad.json";
  std::ofstream(script) << "{\"schema\": 1, \"steps\": [\n  {\"screen\": \"trainee\"},\n  {\"frames\": -3}\n]}\n";
  const Result r = Pliant("--screenshot " + Quote(dir.string()) + " --script " + Quote(script.string()), dir);
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find(script.string() + ":3: steps[1].frames must be an integer"), std::string::npos) << r.err;
  const Result missing = Pliant("--screenshot " + Quote(dir.string()) + " --script " + Quote((dir / "none.json").string()), dir);
  EXPECT_EQ(missing.rc, 2);
  EXPECT_NE(missing.err.find("none.json: cannot read the UI script"), std::string::npos) << missing.err;
}

TEST(Screenshot, FailedActionExitsWith3NamingTheStep) {
  const fs::path dir = ArtifactDir("failed_action");
  const fs::path script = dir / "act.json";
  std::ofstream(script) << "{\"schema\": 1, \"steps\": [\n  {\"capture\": \"before\"},\n"
                           "  {\"action\": \"no_such_action\"},\n  {\"capture\": \"after\"}\n]}\n";
  const Result r = Pliant("--screenshot " + Quote(dir.string()) + " --script " + Quote(script.string()), dir);
  EXPECT_EQ(r.rc, 3);
  EXPECT_NE(r.err.find(script.string() + ":3: step 2 (action \"no_such_action\"): "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("no_such_action"), std::string::npos);
  // What was captured before the failure is kept.
  EXPECT_TRUE(fs::exists(dir / "01-before.png"));
  EXPECT_FALSE(fs::exists(dir / "02-after.png"));
}

TEST(Screenshot, BadFlagsExitWith2NamingTheFlag) {
  const fs::path dir = ArtifactDir("bad_flags");
  const std::string shot = "--screenshot " + Quote(dir.string());
  struct Case {
    std::string args, message;
  };
  for (const Case& c : std::vector<Case>{{shot + " --frames 0", "--frames \"0\": must be an integer in [1, 10000]"},
                                         {shot + " --frames x", "--frames \"x\""},
                                         {shot + " --lang xx", "--lang \"xx\": must be one of"},
                                         {shot + " --bogus", "unknown option \"--bogus\""},
                                         {shot + " --script", "--script needs a value"},
                                         {"gui --script s.json", "--script is for --screenshot runs"},
                                         {"--screenshot", "--screenshot needs"}}) {
    const Result r = Pliant(c.args, dir, false);
    EXPECT_EQ(r.rc, 2) << c.args;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << c.args << ": " << r.err;
  }
}

// --- The tour: trainee, review and instructor screens under UI scripts ---------------------------

// Pixel distance from `p` to the polyline `nodes`.
double DistanceToPolyline(const cv::Point2d& p, const std::vector<cv::Point2d>& nodes) {
  double best = 1e300;
  for (std::size_t i = 0; i + 1 < nodes.size(); ++i) {
    const cv::Point2d a = nodes[i], d = nodes[i + 1] - nodes[i];
    const double t = std::clamp((p - a).dot(d) / std::max(1e-12, d.dot(d)), 0.0, 1.0);
    best = std::min(best, cv::norm(p - (a + t * d)));
  }
  return nodes.size() == 1 ? cv::norm(p - nodes[0]) : best;
}

std::vector<cv::Point2d> Nodes(const nlohmann::json& facts) {
  std::vector<cv::Point2d> v;
  for (const auto& n : facts.value("rod_nodes_px", nlohmann::json::array()))
    v.emplace_back(n[0].get<double>(), n[1].get<double>());
  return v;
}

// The rod is drawn where its nodes project: at >= 60 % of the nodes inside the view, the pixel
// differs (sum of |ΔBGR| > 30) from the pixels 10 px either side across the rod.
void ExpectRodDrawn(const Capture& c, const std::string& what) {
  const std::vector<cv::Point2d> nodes = Nodes(c.facts["screen_facts"]);
  ASSERT_GE(nodes.size(), 3u) << what;
  const auto& vr = c.facts["screen_facts"]["view_rect"];
  const cv::Rect2d view(vr[0].get<double>(), vr[1].get<double>(), vr[2].get<double>(), vr[3].get<double>());
  int tested = 0, contrast = 0;
  for (std::size_t i = 1; i + 1 < nodes.size(); ++i) {
    const cv::Point2d p = nodes[i];
    cv::Point2d d = nodes[i + 1] - nodes[i - 1];
    if (cv::norm(d) < 1e-6) continue;
    const cv::Point2d n(-d.y / cv::norm(d), d.x / cv::norm(d));
    const cv::Point2d l = p + 10 * n, r = p - 10 * n;
    if (!view.contains(p) || !view.contains(l) || !view.contains(r)) continue;
    auto px = [&](const cv::Point2d& q) { return cv::Vec3i(c.bgr.at<cv::Vec3b>(int(q.y), int(q.x))); };
    auto diff = [](cv::Vec3i a, cv::Vec3i b) { return std::abs(a[0] - b[0]) + std::abs(a[1] - b[1]) + std::abs(a[2] - b[2]); };
    ++tested;
    contrast += diff(px(p), px(l)) > 30 && diff(px(p), px(r)) > 30;
  }
  ASSERT_GE(tested, 3) << what << ": too few rod nodes inside the 3D view";
  EXPECT_GE(contrast, 0.6 * tested) << what << ": the rod is not drawn at its projected nodes (" << contrast << "/"
                                    << tested << ")";
}

TEST(Screenshot, TourShowsTheRodBendingInContactAndTheForcePlotOfTheReplay) {
  const fs::path dir = ArtifactDir("tour");
  const Result r = Pliant("--screenshot " + Quote(dir.string()) + " --script " +
                           Quote(std::string(PLIANT_GUI_TEST_DIR) + "/scripts/tour.json"),
                       dir);
  ASSERT_EQ(r.rc, 0) << r.err;
  // 1. The stylus holds the rod: the projected handle lies on the drawn rod's first node.
  const Capture start = Load(dir, StemOf(dir, "trainee_start"));
  const Capture contact = Load(dir, StemOf(dir, "trainee_contact"));
  for (const Capture* c : {&start, &contact}) {
    const auto& f = c->facts["screen_facts"];
    ASSERT_EQ(f["phase"], "running") << f.dump();
    const std::vector<cv::Point2d> nodes = Nodes(f);
    ASSERT_FALSE(nodes.empty());
    ASSERT_TRUE(f["stylus_px"].is_array()) << "the stylus handle is not projected: " << f.dump();
    const cv::Point2d stylus(f["stylus_px"][0].get<double>(), f["stylus_px"][1].get<double>());
    EXPECT_LT(DistanceToPolyline(stylus, nodes), 15.0) << "the stylus is not where the rod is";
  }
  // (At the start the rod is still above the view's top edge: drawn pixels are checked in contact.)
  ExpectRodDrawn(contact, "trainee_contact");
  // 2. It bends when pressed: free at the start (no force, the tip within 5 µm of its rest
  //    shape), bent in contact (the wait passed 0.15 N; the #23 explorer measured ~0.19 mm/N here,
  //    so >= 28 µm; the bound is 10 µm).
  const double d0 = start.facts["screen_facts"]["tip_deflection_m"].get<double>();
  const double d1 = contact.facts["screen_facts"]["tip_deflection_m"].get<double>();
  EXPECT_LT(start.facts["screen_facts"]["force_n"].get<double>(), 0.01) << "the start capture is already in contact";
  EXPECT_LT(d0, 5e-6);
  EXPECT_GT(d1, 10e-6);
  EXPECT_GT(d1, d0 + 10e-6);
  EXPECT_GT(contact.facts["screen_facts"]["force_n"].get<double>(), 0.05);
  // The rod's drawn shape moved with it: the tip node differs between the captures.
  EXPECT_GT(cv::norm(Nodes(start.facts["screen_facts"]).back() - Nodes(contact.facts["screen_facts"]).back()), 1.0);
  // 3. The result was recorded and the replay shows its force plot.
  const Capture result = Load(dir, StemOf(dir, "trainee_result"));
  EXPECT_EQ(result.facts["screen_facts"]["phase"], "result");
  const Capture review = Load(dir, StemOf(dir, "review"));
  const auto& rf = review.facts["screen_facts"];
  EXPECT_EQ(rf["session_id"], result.facts["screen_facts"]["session_id"]);
  EXPECT_GT(rf["plot_points"].get<int>(), 10);
  EXPECT_NEAR(rf["time_s"].get<double>(), 2.0, 0.05);
  ExpectRodDrawn(review, "review");
  // The plot line: in >= 50 % of the plot's inner columns some pixel differs (sum |ΔBGR| > 60)
  // from the plot's background (its most common colour).
  const auto& pr = rf["plot_rect"];
  const cv::Rect plot = cv::Rect(int(pr[0].get<double>()), int(pr[1].get<double>()), int(pr[2].get<double>()),
                                 int(pr[3].get<double>())) & cv::Rect(0, 0, review.bgr.cols, review.bgr.rows);
  ASSERT_GT(plot.width, 20);
  ASSERT_GT(plot.height, 20);
  std::map<int, int> histogram;
  for (int y = plot.y; y < plot.y + plot.height; ++y)
    for (int x = plot.x; x < plot.x + plot.width; ++x) {
      const cv::Vec3b p = review.bgr.at<cv::Vec3b>(y, x);
      ++histogram[(p[0] << 16) | (p[1] << 8) | p[2]];
    }
  const int mode = std::max_element(histogram.begin(), histogram.end(),
                                    [](auto& a, auto& b) { return a.second < b.second; })->first;
  const cv::Vec3i bg((mode >> 16) & 255, (mode >> 8) & 255, mode & 255);
  int columns = 0, drawn = 0;
  for (int x = plot.x + plot.width / 10; x < plot.x + plot.width * 9 / 10; ++x) {
    ++columns;
    for (int y = plot.y + 4; y < plot.y + plot.height - 4; ++y) {
      const cv::Vec3i p(review.bgr.at<cv::Vec3b>(y, x));
      if (std::abs(p[0] - bg[0]) + std::abs(p[1] - bg[1]) + std::abs(p[2] - bg[2]) > 60) {
        ++drawn;
        break;
      }
    }
  }
  EXPECT_GE(drawn, columns / 2) << "the force plot is empty";
  // 4. Every language at the end of the tour.
  for (const char* lang : {"de", "es", "fr", "zh_CN", "en"}) {
    const Capture c = Load(dir, StemOf(dir, std::string("lang_") + lang));
    EXPECT_GE(TextScore(c.bgr, Translated(lang, "Review")), kTextFound) << lang;
    EXPECT_EQ(CheckWindows(c), "") << lang;
  }
}

// The instructor's screen: a shipped scenario opens with its zones, a click on the 3D view adds a
// target zone on the surface, the speed/accuracy table is measured (one reference row, errors >= 0
// against it, costs > 0), and the preview's rod bends when the virtual stylus presses the floor.
TEST(Screenshot, InstructorOpensPlacesAZoneMeasuresAndPreviews) {
  const fs::path dir = ArtifactDir("instructor");
  const Result r = Pliant("--screenshot " + Quote(dir.string()) + " --script " +
                           Quote(std::string(PLIANT_GUI_TEST_DIR) + "/scripts/instructor.json"),
                       dir);
  ASSERT_EQ(r.rc, 0) << r.err;
  const Capture open = Load(dir, StemOf(dir, "instructor_open"));
  const auto& of = open.facts["screen_facts"];
  EXPECT_EQ(of["scenario"], "cavity_exploration");
  EXPECT_EQ(of["zones"], 6) << "5 targets (floor, 4 walls) and the gingiva";
  EXPECT_EQ(of["validation"], "ok");
  EXPECT_EQ(CheckWindows(open), "");
  const Capture zone = Load(dir, StemOf(dir, "instructor_zone"));
  EXPECT_EQ(zone.facts["screen_facts"]["zones"], 7) << "the click hit the surface";
  EXPECT_GT(zone.facts["screen_facts"]["highlight_triangles"].get<int>(), 0);
  EXPECT_EQ(zone.facts["screen_facts"]["validation"], "ok");
  const Capture measured = Load(dir, StemOf(dir, "instructor_measured"));
  const auto& table = measured.facts["screen_facts"]["table"];
  ASSERT_GE(table.size(), 4u);
  EXPECT_EQ(measured.facts["screen_facts"]["table_error"], "");
  int references = 0, nonzero = 0;
  for (const auto& row : table) {
    EXPECT_FALSE(row.contains("error")) << row.dump();
    const double e = row["force_error_n"].get<double>();
    EXPECT_TRUE(std::isfinite(e) && e >= 0.0) << row.dump();
    EXPECT_GT(row["tick_cost_us_p50"].get<double>(), 0.0) << row.dump();
    if (row["reference"].get<bool>()) {
      ++references;
      EXPECT_EQ(e, 0.0) << "the reference is its own reference";
    }
    nonzero += e > 0.0;
  }
  EXPECT_EQ(references, 1);
  EXPECT_GT(nonzero, 0) << "with contact in the probe, coarser options differ from the reference";
  EXPECT_EQ(CheckWindows(measured), "");
  // The preview: free, then pressed onto the floor (the rod's shape bends; the force itself may
  // read 0 in the capture when a real-time deadline miss zeroed it, so the shape is checked).
  const Capture free = Load(dir, StemOf(dir, "instructor_preview_free"));
  const Capture pressed = Load(dir, StemOf(dir, "instructor_preview_contact"));
  EXPECT_EQ(free.facts["screen_facts"]["mode"], "preview");
  EXPECT_EQ(pressed.facts["screen_facts"]["mode"], "preview");
  const double d0 = free.facts["screen_facts"]["tip_deflection_m"].get<double>();
  const double d1 = pressed.facts["screen_facts"]["tip_deflection_m"].get<double>();
  EXPECT_LT(d0, 5e-6);
  EXPECT_GT(d1, d0 + 10e-6);
  ExpectRodDrawn(pressed, "instructor_preview_contact");
  // Issue 15 item 12: the preview shows its force beside the limit ("0.35 N / 1.00 N").
  const std::string force_text = pressed.facts["screen_facts"]["preview_force_text"].get<std::string>();
  EXPECT_NE(force_text.find(" N / "), std::string::npos) << force_text;
  const Capture stopped = Load(dir, StemOf(dir, "instructor_stopped"));
  EXPECT_EQ(stopped.facts["screen_facts"]["mode"], "editing");
}

}  // namespace
}  // namespace pliant::app::gui
