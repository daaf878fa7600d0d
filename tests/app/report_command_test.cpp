// `pliant db` and `pliant report` as real processes on a fixture database built through the
// curriculum's Database API: three sessions of two trainees on the shipped cavity exploration
// scenario, with synthetic recordings whose force is known (the scenario's band middle, one
// overshoot over its limit), so the listings, filters, report text and plot pixels can be checked
// against what was stored. Every bad input exits 2 naming the flag, file or session, and a failed
// report leaves no file behind.

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sqlite3.h>
#include <string>
#include <vector>

#include "cli_test.h"
#include "pliant/curriculum/database.h"
#include "pliant/curriculum/recording.h"
#include "pliant/curriculum/scenario.h"
#include "pliant/curriculum/scoring.h"

namespace pliant::test {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// The report's plot colours (app/report_command.cpp, RGB): the |F| series, the band shading, the
// limit line and this session's highlight on the learning curve.
constexpr unsigned char kSeries[3] = {31, 119, 180};
constexpr unsigned char kBand[3] = {200, 235, 200};
constexpr unsigned char kLimit[3] = {214, 39, 40};
constexpr unsigned char kHighlight[3] = {255, 127, 14};

bool IsRgb(const cv::Mat& img, int r, int c, const unsigned char rgb[3]) {
  const cv::Vec3b p = img.at<cv::Vec3b>(r, c);  // BGR
  return p[2] == rgb[0] && p[1] == rgb[1] && p[0] == rgb[2];
}

// Pixels of colour `rgb` in rows >= min_row.
int Count(const cv::Mat& img, const unsigned char rgb[3], int min_row = 0) {
  int n = 0;
  for (int r = min_row; r < img.rows; ++r)
    for (int c = 0; c < img.cols; ++c) n += IsRgb(img, r, c, rgb);
  return n;
}

// Every file below `dir` (recursively), relative names, sorted.
std::vector<std::string> AllFiles(const fs::path& dir) {
  std::vector<std::string> names;
  if (!fs::exists(dir)) return names;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) names.push_back(fs::relative(e.path(), dir).string());
  std::sort(names.begin(), names.end());
  return names;
}

class SessionDb : public CliTest {
 protected:
  void SetUp() override {
    CliTest::SetUp();
    db_path_ = (dir_ / "pliant.db").string();
    const std::string scenario_file = (fs::path(PLIANT_ASSET_DIR) / "scenarios" / "cavity_exploration.json").string();
    core::Status st = curriculum::ParseScenarioFile(scenario_file, &spec_);
    ASSERT_TRUE(st.ok()) << st.message();
    std::unique_ptr<curriculum::Database> db;
    st = curriculum::Database::Open(db_path_, /*create=*/true, &db);
    ASSERT_TRUE(st.ok()) << st.message();
    curriculum::TraineeRow alice, bob;
    ASSERT_TRUE(db->FindOrAddTrainee("alice", "2026a", &alice).ok());
    ASSERT_TRUE(db->FindOrAddTrainee("bob", "", &bob).ok());
    curriculum::ScenarioRow row;
    row.name = spec_.name;
    row.hash = spec_.content_hash;
    row.title = spec_.title;
    row.type = curriculum::ExerciseTypeName(spec_.type);
    row.content = spec_.content;
    row.scene_content = spec_.scene_content;
    row.source = spec_.source;
    std::int64_t scenario_id = 0;
    ASSERT_TRUE(db->UpsertScenario(row, &scenario_id).ok());

    // Session 1 (alice): scored 62.5, trustworthy, a target and an overshoot.
    const double limit = spec_.force.limit_n;
    std::vector<curriculum::EventRow> events = {{"target_reached", 0.5, 0.0, 0.0, "floor"},
                                                {"force_violation", 1.2, 0.05, 1.2 * limit, ""}};
    first_ = AddSession(db.get(), alice.id, scenario_id, 2000, curriculum::SessionStatus::kCompleted, true, 62.5,
                        true, events);
    // Session 2 (alice): scored 85, not trustworthy.
    second_ = AddSession(db.get(), alice.id, scenario_id, 1000, curriculum::SessionStatus::kCompleted, true, 85.0,
                         false, {});
    // Session 3 (bob): aborted, no score.
    third_ = AddSession(db.get(), bob.id, scenario_id, 500, curriculum::SessionStatus::kAborted, false, 0.0, true, {});
  }

  // A session of `ticks` ticks at 1 kHz with |F| at the band's middle, except 1.2..1.25 s at 1.2
  // times the limit; recorded in chunks of kMaxChunkTicks and finished with the given score.
  std::int64_t AddSession(curriculum::Database* db, std::int64_t trainee, std::int64_t scenario, int ticks,
                          curriculum::SessionStatus status, bool scored, double total, bool trustworthy,
                          const std::vector<curriculum::EventRow>& events) {
    curriculum::SessionStart start;
    start.trainee_id = trainee;
    start.scenario_id = scenario;
    start.device = "simulated";
    start.script = "cavity_exploration-good.json";
    std::int64_t id = 0;
    core::Status st = db->BeginSession(start, &id);
    EXPECT_TRUE(st.ok()) << st.message();
    const double mid = 0.5 * (spec_.force.band_min_n + spec_.force.band_max_n);
    std::vector<haptics::ServoSample> samples(ticks);
    for (int i = 0; i < ticks; ++i) {
      haptics::ServoSample& s = samples[i];
      s.tick = i;
      s.time_s = i * 1e-3;
      const bool over = s.time_s >= 1.2 && s.time_s < 1.25;
      s.force_n = Eigen::Vector3d(0.0, 0.0, over ? 1.2 * spec_.force.limit_n : mid);
      s.tip_position_m = Eigen::Vector3d(1e-5 * i, 0.0, 0.0);
      s.contacts = 1;
    }
    const int chunk_ticks = curriculum::kMaxChunkTicks;
    for (int c = 0; c * chunk_ticks < ticks; ++c) {
      const int n = std::min(chunk_ticks, ticks - c * chunk_ticks);
      st = db->AppendChunk(id, c, c * chunk_ticks, n, curriculum::EncodeChunk(samples.data() + c * chunk_ticks, n));
      EXPECT_TRUE(st.ok()) << st.message();
    }
    curriculum::SessionEnd end;
    end.status = status;
    end.ticks = ticks;
    end.duration_s = ticks * 1e-3;
    end.has_score = scored;
    end.total = total;
    end.trustworthy = trustworthy;
    end.events = events;
    if (scored) {
      curriculum::ScoreBreakdown b;
      b.coverage = 0.75;
      b.force_band = 0.9;
      b.overshoot = 0.4;
      b.forbidden = 1.0;
      b.time = 0.5;
      b.path = 0.0;
      b.smoothness = 0.6;
      b.total = total;
      b.targets_total = 4;
      b.targets_reached = 3;
      b.targets_missed = {"mesial wall"};
      end.breakdown_json = curriculum::BreakdownToJson(b);
      curriculum::QualityStamp q;
      q.pliant_version = PLIANT_VERSION;
      q.scenario_hash = spec_.content_hash;
      q.device = "simulated";
      q.ticks = ticks;
      q.trustworthy = trustworthy;
      if (!trustworthy) {
        q.overruns = 12;
        q.reasons = {"12 overruns"};
      }
      end.quality_json = curriculum::QualityStampToJson(q);
    }
    st = db->FinishSession(id, end);
    EXPECT_TRUE(st.ok()) << st.message();
    return id;
  }

  RunResult Pliant(const std::vector<std::string>& args) { return RunExe(PLIANT_EXE, args); }
  json Json(const std::vector<std::string>& args) {
    const RunResult r = Pliant(args);
    if (r.exit_code != 0) {
      ADD_FAILURE() << "pliant " << args[0] << " exited " << r.exit_code << ": " << r.err;
      return json();
    }
    return json::parse(r.out);
  }

  std::string db_path_;
  curriculum::ScenarioSpec spec_;
  std::int64_t first_ = 0, second_ = 0, third_ = 0;
};

// ---------------------------------------------------------------------------------------------
// pliant db

TEST_F(SessionDb, DbTraineesListsSessionCountsAndBestTotals) {
  const RunResult text = Pliant({"db", "--db", db_path_, "trainees"});
  ASSERT_EQ(text.exit_code, 0) << text.err;
  for (const char* s : {"alice", "2026a", "bob", "85.0"}) EXPECT_NE(text.out.find(s), std::string::npos) << s;

  const json j = Json({"db", "trainees", "--db", db_path_, "--json"});
  ASSERT_EQ(j["trainees"].size(), 2u);
  for (const json& t : j["trainees"]) {
    if (t["name"] == "alice") {
      EXPECT_EQ(t["cohort"], "2026a");
      EXPECT_EQ(t["sessions"], 2);
      EXPECT_DOUBLE_EQ(t["best_total"].get<double>(), 85.0);  // stored exactly
    } else {
      EXPECT_EQ(t["name"], "bob");
      EXPECT_EQ(t["sessions"], 1);
      EXPECT_TRUE(t["best_total"].is_null());  // bob's only session has no score
    }
  }
}

TEST_F(SessionDb, DbSessionsFilterByTraineeScenarioAndDate) {
  auto ids = [&](std::vector<std::string> extra) {
    std::vector<std::string> args = {"db", "sessions", "--db", db_path_, "--json"};
    args.insert(args.end(), extra.begin(), extra.end());
    std::vector<std::int64_t> out;
    const json j = Json(args);
    if (j.is_null()) return out;
    for (const json& s : j["sessions"]) out.push_back(s["id"].get<std::int64_t>());
    std::sort(out.begin(), out.end());
    return out;
  };
  EXPECT_EQ(ids({}), (std::vector<std::int64_t>{first_, second_, third_}));
  EXPECT_EQ(ids({"--trainee", "alice"}), (std::vector<std::int64_t>{first_, second_}));
  EXPECT_EQ(ids({"--trainee=bob"}), (std::vector<std::int64_t>{third_}));
  EXPECT_EQ(ids({"--scenario", spec_.name}).size(), 3u);
  EXPECT_TRUE(ids({"--scenario", "no_such_scenario"}).empty());
  // The fixture's sessions started today: after 2000 and before 2999.
  EXPECT_EQ(ids({"--since", "2000-01-01"}).size(), 3u);
  EXPECT_TRUE(ids({"--until", "2000-01-01"}).empty());
  EXPECT_TRUE(ids({"--since", "2999-01-01T00:00"}).empty());

  // Each listed session carries its trainee, scenario, status and score.
  const json j = Json({"db", "sessions", "--db", db_path_, "--json", "--trainee", "bob"});
  ASSERT_EQ(j["sessions"].size(), 1u);
  EXPECT_EQ(j["sessions"][0]["status"], "aborted");
  EXPECT_EQ(j["sessions"][0]["scenario"], spec_.name);
  EXPECT_TRUE(j["sessions"][0]["total"].is_null());

  // The text table marks the untrustworthy total.
  const RunResult text = Pliant({"db", "sessions", "--db", db_path_});
  ASSERT_EQ(text.exit_code, 0) << text.err;
  EXPECT_NE(text.out.find("62.5"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("85.0 !"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("aborted"), std::string::npos) << text.out;
}

TEST_F(SessionDb, ANameThatIsNotUtf8PrintsAsReplacementCharactersInJson) {
  // A database written by another tool: alice's name holds the bytes 0xFF and a lone 0xC3
  // (issue 14, item 8: `db trainees|sessions|show --json` and `replay --json` exited 1 with
  // nlohmann's "invalid UTF-8 byte"). The JSON outputs print U+FFFD for them and exit 0.
  {
    std::unique_ptr<curriculum::Database> db;
    ASSERT_TRUE(curriculum::Database::Open(db_path_, /*create=*/false, &db).ok());
    ASSERT_EQ(sqlite3_exec(db->handle(), "UPDATE trainees SET name = CAST(X'616CFF696365C3' AS TEXT) WHERE name = 'alice'",
                           nullptr, nullptr, nullptr),
              SQLITE_OK);
  }
  const std::string replaced = "al\xEF\xBF\xBDice\xEF\xBF\xBD";
  const json trainees = Json({"db", "trainees", "--db", db_path_, "--json"});
  bool found = false;
  for (const json& t : trainees["trainees"]) found = found || t["name"] == replaced;
  EXPECT_TRUE(found) << trainees.dump();
  const json sessions = Json({"db", "sessions", "--db", db_path_, "--json"});
  ASSERT_FALSE(sessions["sessions"].empty());
  const json show = Json({"db", "show", std::to_string(first_), "--db", db_path_, "--json"});
  EXPECT_EQ(show["session"]["trainee"], replaced) << show.dump().substr(0, 300);
}

TEST_F(SessionDb, StoredJsonNestedTooDeepIsAWarningNotACrash) {
  // A hostile database: a finished session whose stored breakdown and quality stamp are 100,000
  // nested arrays (issue 14: nlohmann's recursive dump overflowed the stack). `db show --json`
  // and `report` read around them and say so.
  std::unique_ptr<curriculum::Database> db;
  ASSERT_TRUE(curriculum::Database::Open(db_path_, /*create=*/false, &db).ok());
  curriculum::SessionStart start;
  start.trainee_id = 1;
  start.scenario_id = 1;
  start.device = "simulated";
  std::int64_t id = 0;
  ASSERT_TRUE(db->BeginSession(start, &id).ok());
  curriculum::SessionEnd end;
  end.status = curriculum::SessionStatus::kCompleted;
  end.has_score = true;
  end.total = 50.0;
  end.breakdown_json = std::string(100000, '[') + std::string(100000, ']');
  end.quality_json = end.breakdown_json;
  ASSERT_TRUE(db->FinishSession(id, end).ok());
  db.reset();
  const RunResult show = Pliant({"db", "show", std::to_string(id), "--db", db_path_, "--json"});
  EXPECT_EQ(show.exit_code, 0) << show.err;
  EXPECT_NE(show.out.find("more than 64 levels deep"), std::string::npos) << show.out.substr(0, 400);
  const RunResult report =
      Pliant({"report", std::to_string(id), "--db", db_path_, "--out", (dir_ / "r").string()});
  EXPECT_TRUE(report.exit_code == 0 || report.exit_code == 2 || report.exit_code == 3)
      << report.exit_code << " " << report.err;
  EXPECT_NE((report.out + report.err).find("64 levels"), std::string::npos) << report.out << report.err;
}

TEST_F(SessionDb, DbShowPrintsScoreQualityEventsAndRecording) {
  const RunResult text = Pliant({"db", "--db", db_path_, "show", std::to_string(first_)});
  ASSERT_EQ(text.exit_code, 0) << text.err;
  for (const char* s : {"alice", "completed", "62.5", "coverage", "force_band", "smoothness", "0.750",
                        "target_reached", "force_violation", "floor", "mesial wall",
                        "recording: 2000 ticks in 20 chunks"})
    EXPECT_NE(text.out.find(s), std::string::npos) << s << "\n" << text.out;

  const json j = Json({"db", "show", std::to_string(first_), "--db", db_path_, "--json"});
  ASSERT_FALSE(j.is_null());
  EXPECT_EQ(j["session"]["id"], first_);
  EXPECT_EQ(j["session"]["trainee"], "alice");
  // The stored breakdown as it is (BreakdownToJson): components at the top or under "components".
  const json& b = j["breakdown"];
  const json& components = b.contains("components") ? b["components"] : b;
  EXPECT_DOUBLE_EQ(components["coverage"].get<double>(), 0.75);
  EXPECT_EQ(j["quality"]["trustworthy"], true);
  ASSERT_EQ(j["events"].size(), 2u);
  EXPECT_EQ(j["recording"]["ticks"], 2000);
  EXPECT_EQ(j["recording"]["chunks"], 20);  // 2000 ticks / kMaxChunkTicks (100)

  // The untrustworthy session says why.
  const RunResult second = Pliant({"db", "--db", db_path_, "show", std::to_string(second_)});
  ASSERT_EQ(second.exit_code, 0) << second.err;
  EXPECT_NE(second.out.find("NOT TRUSTWORTHY"), std::string::npos) << second.out;
  EXPECT_NE(second.out.find("12 overruns"), std::string::npos) << second.out;
}

TEST_F(SessionDb, DbBadInputExitsTwoNamingTheProblem) {
  struct Case {
    std::vector<std::string> args;
    std::string expect;
  };
  const std::string missing = (dir_ / "nope.db").string();
  const std::vector<Case> cases = {
      {{"db", "--db", missing, "trainees"}, "no database at " + missing},
      {{"db", "--db", db_path_, "show", "999"}, "999"},
      {{"db", "--db", db_path_, "show", "abc"}, "SESSION"},
      {{"db", "--db", db_path_, "show"}, "SESSION"},
      {{"db", "--db", db_path_}, "subcommand"},
      {{"db", "--db", db_path_, "frobnicate"}, "frobnicate"},
      {{"db", "--db", db_path_, "sessions", "--since", "yesterday"}, "--since"},
      {{"db", "--db", db_path_, "sessions", "--until", "2026-13-01"}, "--until"},
      {{"db", "--db", db_path_, "sessions", "--trainee", "carol"}, "carol"},
      {{"db", "--db", db_path_, "trainees", "--trainee", "alice"}, "--trainee"},
      {{"db", "--db", db_path_, "--db", db_path_, "trainees"}, "--db given twice"},
      {{"db", "--db", db_path_, "sessions", "--bogus"}, "--bogus"},
  };
  for (const Case& c : cases) {
    const RunResult r = Pliant(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args.back();
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << c.expect << " in: " << r.err;
  }
  const RunResult help = Pliant({"db", "--help"});
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("usage: pliant db"), std::string::npos);
}

TEST_F(SessionDb, DbDefaultsToTheXdgDataPath) {
  // Without --db the database is $XDG_DATA_HOME/pliant/pliant.db (none here: the message names it).
  const char* old = std::getenv("XDG_DATA_HOME");
  const std::string saved = old ? old : "";
  setenv("XDG_DATA_HOME", (dir_ / "xdg").c_str(), 1);
  const RunResult r = Pliant({"db", "trainees"});
  if (old) setenv("XDG_DATA_HOME", saved.c_str(), 1);
  else unsetenv("XDG_DATA_HOME");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("no database at " + (dir_ / "xdg" / "pliant" / "pliant.db").string()), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "xdg"));  // opened with create = false: nothing made
}

// ---------------------------------------------------------------------------------------------
// pliant report

TEST_F(SessionDb, ReportWritesMarkdownWithTotalComponentsAndTwoPlots) {
  const RunResult r = Pliant({"report", std::to_string(first_), "--db", db_path_, "--out", "rep/one"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const fs::path out = dir_ / "rep" / "one";
  EXPECT_EQ(AllFiles(out), (std::vector<std::string>{"force.png", "learning_curve.png", "report.md"}));
  const std::string md = ReadAll(out / "report.md");
  for (const std::string& s : std::vector<std::string>{spec_.title, "alice", "completed", "62.5", "coverage",
                                                       "force_band", "overshoot", "forbidden", "time", "path",
                                                       "smoothness", "target_reached", "force_violation",
                                                       "](force.png)", "](learning_curve.png)"})
    EXPECT_NE(md.find(s), std::string::npos) << s << "\n" << md;
  EXPECT_EQ(md.find("NOT TRUSTWORTHY"), std::string::npos);

  // The force plot: 900 x 420, the series, the band and the limit all drawn; the series lies
  // inside the band's rows (its |F| is the band's middle except for 50 of 2000 ticks). Rows above
  // height / 5 are skipped: the title and legend (with a band swatch) sit there.
  const cv::Mat force = cv::imread((out / "force.png").string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(force.empty());
  EXPECT_EQ(force.cols, 900);
  EXPECT_EQ(force.rows, 420);
  const int below_legend = force.rows / 5;
  EXPECT_GT(Count(force, kSeries, below_legend), 0);
  EXPECT_GT(Count(force, kBand, below_legend), 1000);
  EXPECT_GT(Count(force, kLimit, below_legend), 0);
  int band_top = force.rows, band_bottom = -1;
  std::vector<int> series_rows;
  for (int row = below_legend; row < force.rows; ++row)
    for (int c = 0; c < force.cols; ++c) {
      if (IsRgb(force, row, c, kBand)) { band_top = std::min(band_top, row); band_bottom = std::max(band_bottom, row); }
      if (IsRgb(force, row, c, kSeries)) series_rows.push_back(row);
    }
  ASSERT_FALSE(series_rows.empty());
  std::nth_element(series_rows.begin(), series_rows.begin() + series_rows.size() / 2, series_rows.end());
  const int median = series_rows[series_rows.size() / 2];
  EXPECT_GT(median, band_top);
  EXPECT_LT(median, band_bottom);

  // The learning curve: alice's two attempts, this (the first) one highlighted.
  const cv::Mat curve = cv::imread((out / "learning_curve.png").string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(curve.empty());
  EXPECT_EQ(curve.cols, 900);
  EXPECT_EQ(curve.rows, 420);
  EXPECT_GT(Count(curve, kSeries, curve.rows / 5), 0);
  EXPECT_GT(Count(curve, kHighlight, curve.rows / 5), 20);  // a filled 7 px circle (~150 px)

  // --json says what was written.
  const json j = Json({"report", std::to_string(first_), "--db", db_path_, "--out", "rep/one", "--json"});
  ASSERT_FALSE(j.is_null());
  EXPECT_EQ(j["files"].size(), 3u);
  EXPECT_EQ(j["recorded_ticks"], 2000);
  EXPECT_EQ(j["attempts"], 2);
  EXPECT_DOUBLE_EQ(j["total"].get<double>(), 62.5);
}

TEST_F(SessionDb, ReportOfAnUntrustworthyScoreWarns) {
  const RunResult r = Pliant({"report", std::to_string(second_), "--db", db_path_, "--out", "two"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string md = ReadAll(dir_ / "two" / "report.md");
  EXPECT_NE(md.find("> **Warning:** this score is NOT TRUSTWORTHY"), std::string::npos) << md;
  EXPECT_NE(md.find("12 overruns"), std::string::npos) << md;
  EXPECT_NE(md.find("85.0"), std::string::npos) << md;
}

TEST_F(SessionDb, ReportInHtmlAndOfAnUnscoredSession) {
  const RunResult r = Pliant({"report", std::to_string(third_), "--db", db_path_, "--out", "three", "--format", "html"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(AllFiles(dir_ / "three"), (std::vector<std::string>{"force.png", "learning_curve.png", "report.html"}));
  const std::string html = ReadAll(dir_ / "three" / "report.html");
  for (const char* s : {"<!DOCTYPE html>", "<table>", "<img src=\"force.png\"", "bob", "aborted", "Score: none"})
    EXPECT_NE(html.find(s), std::string::npos) << s;
  // Bob has no scored attempt: the learning curve is the empty plot, still a decodable PNG.
  const cv::Mat curve = cv::imread((dir_ / "three" / "learning_curve.png").string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(curve.empty());
  EXPECT_EQ(Count(curve, kHighlight), 0);
  const cv::Mat force = cv::imread((dir_ / "three" / "force.png").string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(force.empty());
  EXPECT_GT(Count(force, kSeries, force.rows / 5), 0);
}

TEST_F(SessionDb, ReportErrorsExitTwoAndLeaveNoFiles) {
  Write("afile", "not a directory");
  const std::string id = std::to_string(first_);
  const std::string missing = (dir_ / "nope.db").string();
  struct Case {
    std::vector<std::string> args;
    std::string expect;
  };
  const std::vector<Case> cases = {
      {{"report", id, "--db", db_path_}, "--out"},
      {{"report", "--db", db_path_, "--out", "x1"}, "SESSION"},
      {{"report", "999", "--db", db_path_, "--out", "x2"}, "999"},
      {{"report", "0", "--db", db_path_, "--out", "x3"}, "SESSION"},
      {{"report", id, "--db", missing, "--out", "x4"}, "no database at " + missing},
      {{"report", id, "--db", db_path_, "--out", "afile"}, "--out afile"},
      {{"report", id, "--db", db_path_, "--out", "afile/sub"}, "--out afile/sub"},
      {{"report", id, "--db", db_path_, "--out", "x5", "--format", "pdf"}, "--format"},
  };
  for (const Case& c : cases) {
    const RunResult r = Pliant(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.expect;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << c.expect << " in: " << r.err;
  }
  // A directory the process may not write to (not testable as root, who may write anywhere).
  if (geteuid() != 0) {
    fs::create_directories(dir_ / "readonly");
    fs::permissions(dir_ / "readonly", fs::perms::owner_read | fs::perms::owner_exec);
    const RunResult r = Pliant({"report", id, "--db", db_path_, "--out", "readonly"});
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("--out readonly"), std::string::npos) << r.err;
    fs::permissions(dir_ / "readonly", fs::perms::owner_all);
  }
  // Nothing written anywhere but the database and the fixture file.
  for (const std::string& f : AllFiles(dir_)) {
    EXPECT_TRUE(f == "afile" || f.rfind("pliant.db", 0) == 0) << f;
  }
  const RunResult help = Pliant({"report", "--help"});
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("usage: pliant report"), std::string::npos);
}

}  // namespace
}  // namespace pliant::test
