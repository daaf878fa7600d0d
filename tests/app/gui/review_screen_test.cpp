// The review screen (app/gui/review_screen.h) driven through its UI-script actions in a real
// window (GLFW + OpenGL 3.3 core + Dear ImGui under the test's Xvfb), frame by frame as the app
// draws it: the filter counts the recorded session in and out, open loads it on the worker
// (Busy until done), seek moves the playhead of the synchronized force plot to the pixel the
// time gives, play advances and pause stops, the exports write files that read back, bad
// arguments are errors naming the argument, and a requested session opens on Enter.
#include <gtest/gtest.h>

#include <GLFW/glfw3.h>
#include <GL/gl.h>
#include <imgui.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>

#include <ctime>
#include <iostream>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <fstream>
#include <libpq-fe.h>

#include "test_classroom.h"
#include "gui/app_context.h"
#include "pliant/curriculum/classroom.h"
#include "gui/screen.h"
#include "gui/view3d.h"
#include "recorded_session.h"

namespace pliant::app::gui {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::Recorded;

constexpr int kWidth = 1280, kHeight = 800;

class ReviewScreenTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const testing::RecordedSession& r = Recorded();
    ASSERT_TRUE(r.error.empty()) << r.error;
    window_ = testing::SharedGlWindow(kWidth, kHeight);
    ASSERT_NE(window_, nullptr) << "no display or no OpenGL 3.3 core (run through with_display.sh)";
    ImGui::CreateContext();
    ImGui::GetIO().IniFilename = nullptr;
    ImGui::StyleColorsDark();
    ImGui_ImplGlfw_InitForOpenGL(window_, false);
    ImGui_ImplOpenGL3_Init("#version 330 core");
    view_ = std::make_unique<View3D>();
    ASSERT_TRUE(view_->Init().ok());
    ctx_.db_path = r.db_path;
    ASSERT_TRUE(curriculum::Database::Open(r.db_path, false, &ctx_.db).ok());
    ReloadScenarios(ctx_);
    ctx_.view = view_.get();
    ctx_.automation = true;
    screen_ = MakeReviewScreen();
    out_ = fs::path(PLIANT_ARTIFACT_DIR) / "review_screen";
    fs::create_directories(out_);
  }
  void TearDown() override {
    screen_.reset();
    view_.reset();
    if (ImGui::GetCurrentContext() != nullptr) {
      ImGui_ImplOpenGL3_Shutdown();
      ImGui_ImplGlfw_Shutdown();
      ImGui::DestroyContext();
    }
  }

  // One app frame: the screen's windows in the content area, rendered to the back buffer.
  void Frame() {
    glfwPollEvents();
    ImGui_ImplOpenGL3_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    ImGui::NewFrame();
    ctx_.content_x = 0;
    ctx_.content_y = 40;
    ctx_.content_w = kWidth;
    ctx_.content_h = kHeight - 80;
    screen_->Draw(ctx_);
    ImGui::Render();
    glViewport(0, 0, kWidth, kHeight);
    glClearColor(0.08f, 0.09f, 0.10f, 1.0f);
    glClear(GL_COLOR_BUFFER_BIT);
    ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
  }
  // Frames until the screen is idle (a frame budget, not a wall-time one).
  void WaitIdle(int max_frames = 200000) {
    int i = 0;
    const double t0 = glfwGetTime();
    for (; i < max_frames && screen_->Busy(ctx_); ++i) Frame();
    std::cout << "[ review ] idle after " << i << " frames, " << (glfwGetTime() - t0) << " s\n";
    ASSERT_FALSE(screen_->Busy(ctx_)) << "still busy after " << max_frames << " frames";
    Frame();
    Frame();
  }
  cv::Mat Pixels() {
    // RGBA: Mesa's GL_BGR read-back is a slow per-pixel path (seconds for 1280 x 800).
    cv::Mat rgba(kHeight, kWidth, CV_8UC4), img;
    glPixelStorei(GL_PACK_ALIGNMENT, 4);
    glReadBuffer(GL_BACK);
    glReadPixels(0, 0, kWidth, kHeight, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data);
    cv::cvtColor(rgba, img, cv::COLOR_RGBA2BGR);
    cv::flip(img, img, 0);
    return img;
  }
  json Facts() {
    json j = json::object();
    screen_->Annotate(ctx_, &j);
    return j;
  }
  core::Status Act(const std::string& action, const json& args = json::object()) {
    return screen_->Act(ctx_, action, args);
  }

  GLFWwindow* window_ = nullptr;
  std::unique_ptr<View3D> view_;
  AppContext ctx_;
  std::unique_ptr<Screen> screen_;
  fs::path out_;
};

std::string TodayUtc() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d", &tm);
  return buf;
}

TEST_F(ReviewScreenTest, FilterCountsTheSessionInAndOut) {
  screen_->Enter(ctx_);
  Frame();
  EXPECT_EQ(Facts()["sessions"], 1);
  ASSERT_TRUE(Act("filter", {{"trainee", "Replay Tester"}}).ok());
  EXPECT_EQ(Facts()["sessions"], 1);
  ASSERT_TRUE(Act("filter", {{"trainee", "Nobody"}}).ok());
  EXPECT_EQ(Facts()["sessions"], 0);
  ASSERT_TRUE(Act("filter", {{"scenario", "cavity_exploration"}}).ok());
  EXPECT_EQ(Facts()["sessions"], 1);
  ASSERT_TRUE(Act("filter", {{"scenario", "canal_negotiation"}}).ok());
  EXPECT_EQ(Facts()["sessions"], 0);
  // Both days inclusive: a session started today is in since = until = today.
  ASSERT_TRUE(Act("filter", {{"since", TodayUtc()}, {"until", TodayUtc()}}).ok());
  EXPECT_EQ(Facts()["sessions"], 1);
  ASSERT_TRUE(Act("filter", {{"until", "2000-01-01"}}).ok());
  EXPECT_EQ(Facts()["sessions"], 0);
  const core::Status bad = Act("filter", {{"since", "2026-13-01"}});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("\"since\""), std::string::npos) << bad.message();
  const core::Status unknown = Act("filter", {{"patient", "x"}});
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.message().find("\"patient\""), std::string::npos) << unknown.message();
  ASSERT_TRUE(Act("filter", json::object()).ok());
  EXPECT_EQ(Facts()["sessions"], 1);
}

TEST_F(ReviewScreenTest, ThePlotScalesToTheAttemptKeepsTheLimitInSightAndTheExportHasAFolder) {
  // Issue 15 item 13: the plot scaled to the limit (a light canal attempt, peak 0.08 N under a
  // 2 N limit, was a flat line on zero), the x axis's last label ran into its unit, and the
  // export path was a bare "replay.mp4" with no folder shown.
  screen_->Enter(ctx_);
  Frame();
  ASSERT_TRUE(Act("open", {{"session", "latest"}}).ok());
  ASSERT_NO_FATAL_FAILURE(WaitIdle());
  Frame();
  const json f = Facts();
  // The recorded force's peak, from the recording itself.
  std::vector<haptics::ServoSample> samples;
  ASSERT_TRUE(ctx_.db->ReadRecording(Recorded().session_id, &samples).ok());
  double peak = 0.0;
  for (const haptics::ServoSample& s : samples) peak = std::max(peak, s.force_n.norm());
  ASSERT_GT(peak, 0.05);
  EXPECT_NEAR(f["plot_y_max_n"].get<double>(), 1.15 * peak, 0.01 * peak) << f.dump();
  const double limit = f["limit_n"].get<double>();
  EXPECT_EQ(f["plot_limit_above"].get<bool>(), limit > 1.15 * peak) << "limit " << limit << ", peak " << peak;
  // No two x labels overlap (the unit "s" is the last one).
  const json& labels = f["plot_x_labels"];
  ASSERT_GE(labels.size(), 3u);
  for (std::size_t i = 1; i < labels.size(); ++i) {
    const double prev_end = labels[i - 1][0].get<double>() + labels[i - 1][2].get<double>();
    EXPECT_LT(prev_end, labels[i][0].get<double>()) << labels.dump();
  }
  // The export path: a file named after the session in exports/ beside the database.
  const fs::path want = fs::path(ctx_.db_path).parent_path() / "exports" /
                        ("session-" + std::to_string(Recorded().session_id) + ".mp4");
  EXPECT_EQ(f["export_path"], want.string());
}

TEST_F(ReviewScreenTest, OpenSeekPlayPauseAndThePlotFollows) {
  screen_->Enter(ctx_);
  Frame();
  EXPECT_FALSE(Act("seek", {{"time_s", 1.0}}).ok()) << "no replay open yet";
  ASSERT_TRUE(Act("open", {{"session", "latest"}}).ok());
  EXPECT_TRUE(screen_->Busy(ctx_));
  ASSERT_NO_FATAL_FAILURE(WaitIdle());
  json f = Facts();
  ASSERT_EQ(f["session_id"], Recorded().session_id) << f.dump();
  const double duration = f["duration_s"].get<double>();
  EXPECT_GT(duration, 5.0);
  EXPECT_GT(f["events"].get<int>(), 0);
  EXPECT_EQ(f["band_n"].size(), 2u);
  // Seek: the playhead (yellow, 2 px) of the force plot is at the time's pixel.
  const double t = 0.4 * duration;
  ASSERT_TRUE(Act("seek", {{"time_s", t}}).ok());
  Frame();
  f = Facts();
  EXPECT_DOUBLE_EQ(f["time_s"].get<double>(), t);
  const auto area = f["plot_area"].get<std::array<float, 4>>();
  ASSERT_GT(area[2], 100.0f) << f.dump();
  EXPECT_GT(f["plot_points"].get<int>(), 10);
  EXPECT_LE(f["plot_points"].get<int>(), 2 * static_cast<int>(area[2]) + 2);
  const cv::Mat img = Pixels();
  cv::imwrite((out_ / "review_seek.png").string(), img);
  const int want_x = static_cast<int>(area[0] + (std::round(t * 1000.0) / 1000.0) / duration * area[2]);
  int best_x = -1, best = 0;
  for (int x = static_cast<int>(area[0]); x < static_cast<int>(area[0] + area[2]); ++x) {
    int n = 0;
    for (int y = static_cast<int>(area[1]); y < static_cast<int>(area[1] + area[3]); ++y) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      if (p[2] > 230 && p[1] > 190 && p[0] < 110) ++n;  // IM_COL32(255, 220, 60)
    }
    if (n > best) best = n, best_x = x;
  }
  EXPECT_GT(best, static_cast<int>(area[3] * 0.8f)) << "no playhead in the plot";
  EXPECT_NEAR(best_x, want_x, 2);
  // Play advances, pause holds, speed out of range is an error.
  // (Play advances by the frames' wall time: whatever it is, time grows and playing stops only
  // at the end.)
  ASSERT_TRUE(Act("seek", {{"time_s", 0.0}}).ok());
  ASSERT_TRUE(Act("play", {{"speed", 0.25}}).ok());
  EXPECT_TRUE(Facts()["playing"].get<bool>());
  for (int i = 0; i < 3; ++i) Frame();
  f = Facts();
  EXPECT_GT(f["time_s"].get<double>(), 0.0);
  EXPECT_LE(f["time_s"].get<double>(), duration);
  EXPECT_EQ(f["playing"].get<bool>(), f["time_s"].get<double>() < duration) << f.dump();
  EXPECT_EQ(f["speed"].get<double>(), 0.25);
  ASSERT_TRUE(Act("pause").ok());
  const double held = Facts()["time_s"].get<double>();
  for (int i = 0; i < 3; ++i) Frame();
  EXPECT_EQ(Facts()["time_s"].get<double>(), held);
  EXPECT_FALSE(Facts()["playing"].get<bool>());
  const core::Status fast = Act("play", {{"speed", 8.0}});
  ASSERT_FALSE(fast.ok());
  EXPECT_NE(fast.message().find("\"speed\""), std::string::npos) << fast.message();
  EXPECT_FALSE(Act("seek", {{"time_s", -1.0}}).ok());
  ASSERT_TRUE(Act("seek", {{"time_s", duration + 10.0}}).ok());
  EXPECT_DOUBLE_EQ(Facts()["time_s"].get<double>(), duration);
  const core::Status unknown = Act("rewind");
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.message().find("rewind"), std::string::npos);
  EXPECT_FALSE(Act("open", {{"session", 0}}).ok());
  EXPECT_FALSE(Act("open", {{"session", 99999}}).ok());
}

TEST_F(ReviewScreenTest, ExportsWriteFilesThatReadBack) {
  ctx_.requested_session = Recorded().session_id;  // as the trainee screen asks
  screen_->Enter(ctx_);
  EXPECT_EQ(ctx_.requested_session, 0);
  EXPECT_TRUE(screen_->Busy(ctx_));
  ASSERT_NO_FATAL_FAILURE(WaitIdle());
  ASSERT_EQ(Facts()["session_id"], Recorded().session_id);
  const double duration = Facts()["duration_s"].get<double>();
  ASSERT_TRUE(Act("seek", {{"time_s", 2.0}}).ok());
  const std::string png = (out_ / "shot.png").string();
  ASSERT_TRUE(Act("export_png", {{"path", png}, {"width", 640}, {"height", 360}}).ok());
  EXPECT_EQ(Facts()["exported"], png);
  const cv::Mat shot = cv::imread(png);
  ASSERT_FALSE(shot.empty());
  EXPECT_EQ(shot.cols, 640);
  EXPECT_EQ(shot.rows, 360);
  const std::string avi = (out_ / "replay.avi").string();
  fs::remove(avi);
  ASSERT_TRUE(Act("export_video", {{"path", avi}, {"fps", 10}, {"width", 480}, {"height", 270}, {"speed", 4}}).ok());
  EXPECT_TRUE(screen_->Busy(ctx_));
  EXPECT_FALSE(fs::exists(avi)) << "the path appears only when done";
  ASSERT_NO_FATAL_FAILURE(WaitIdle());
  EXPECT_EQ(Facts()["exported"], avi);
  cv::VideoCapture cap(avi);
  ASSERT_TRUE(cap.isOpened());
  int n = 0;
  cv::Mat frame;
  while (cap.read(frame)) ++n;
  EXPECT_NEAR(n, duration * 10 / 4, 1.0);
  const core::Status bad = Act("export_video", {{"path", (out_ / "nope" / "x.mp4").string()}});
  ASSERT_FALSE(bad.ok());
  EXPECT_FALSE(screen_->Busy(ctx_));
  const core::Status no_path = Act("export_png", json::object());
  ASSERT_FALSE(no_path.ok());
  EXPECT_NE(no_path.message().find("\"path\""), std::string::npos);
}


// Issue 16, item 5: the Review screen against the classroom server. The recorded session is pushed
// by a station account; an instructor signs in on the screen, the list shows the classroom's
// session (with its station), and its replay, fetched from the server, re-simulates bit for bit.
TEST_F(ReviewScreenTest, AnInstructorSignsInAndReplaysASessionFromTheClassroomServer) {
  bool skip = false;
  test::TestClassroom server = test::MakeTestClassroom("review", &skip);
  if (skip) GTEST_SKIP() << server.error;
  ASSERT_TRUE(server.error.empty()) << server.error;
  const std::string& tag = server.tag;
  const curriculum::ServerAddress& owner = server.owner;
  curriculum::ClassroomServer* admin = server.admin.get();
  // The recorded session's trainee and cohort, as the instructor is assigned to review.
  std::vector<curriculum::TraineeRow> trainees;
  ASSERT_TRUE(ctx_.db->ListTrainees(&trainees).ok());
  ASSERT_FALSE(trainees.empty());
  ASSERT_TRUE(admin->AddAccount(tag + "_station", curriculum::AccountKind::kStation, "station-password", "", "").ok());
  ASSERT_TRUE(admin->AddAccount(tag + "_ines", curriculum::AccountKind::kInstructor, "ines-password", "", "").ok());
  ASSERT_TRUE(admin->AssignCohort(tag + "_ines", trainees[0].cohort).ok());
  {
    // Push from a copy of the station's file (the recorded one stays as the other tests read it).
    const fs::path copy = fs::path(ctx_.db_path).parent_path() / ("classroom_" + tag + ".db");
    fs::copy_file(ctx_.db_path, copy, fs::copy_options::overwrite_existing);
    std::unique_ptr<curriculum::Database> db;
    ASSERT_TRUE(curriculum::Database::Open(copy.string(), false, &db).ok());
    curriculum::ServerAddress station = owner;
    station.user = tag + "_station";
    station.password = "station-password";
    std::unique_ptr<curriculum::ClassroomServer> s;
    ASSERT_TRUE(curriculum::ClassroomServer::Connect(station, &s).ok());
    curriculum::SyncReport report;
    const core::Status st = s->Sync(*db, nullptr, &report);
    ASSERT_TRUE(st.ok()) << st.message();
    ASSERT_EQ(report.sessions_pushed, 1);
  }
  // The screen, with the server configured but nobody signed in: the station's own list.
  ctx_.classroom_url = owner.url;
  screen_->Enter(ctx_);
  Frame();
  json f = Facts();
  EXPECT_TRUE(f["classroom"]["configured"].get<bool>());
  EXPECT_FALSE(f["classroom"]["signed_in"].get<bool>());
  EXPECT_EQ(f["classroom"]["source"], "station");
  // A wrong password is refused, by the server.
  const core::Status wrong = Act("sign_in", {{"login", tag + "_ines"}, {"password", "not-her-password"}});
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.message().find("password authentication failed"), std::string::npos) << wrong.message();
  EXPECT_FALSE(Facts()["classroom"]["signed_in"].get<bool>());
  EXPECT_FALSE(Act("source", {{"source", "classroom"}}).ok());
  // Signed in: the classroom's sessions, this one with its station.
  const core::Status in = Act("sign_in", {{"login", tag + "_ines"}, {"password", "ines-password"}});
  ASSERT_TRUE(in.ok()) << in.message();
  Frame();
  f = Facts();
  EXPECT_TRUE(f["classroom"]["signed_in"].get<bool>());
  EXPECT_EQ(f["classroom"]["kind"], "instructor");
  EXPECT_EQ(f["classroom"]["source"], "classroom");
  EXPECT_EQ(f["sessions"], 1);
  ASSERT_TRUE(Act("filter", {{"cohort", trainees[0].cohort + "-other"}}).ok());
  EXPECT_EQ(Facts()["sessions"], 0);
  ASSERT_TRUE(Act("filter", {{"cohort", trainees[0].cohort}}).ok());
  EXPECT_EQ(Facts()["sessions"], 1);
  ASSERT_TRUE(Act("open", {{"session", "latest"}}).ok());
  WaitIdle();
  f = Facts();
  EXPECT_EQ(f["load_error"], "");
  EXPECT_EQ(f["session_id"], 0);
  EXPECT_EQ(f["session_uuid"].get<std::string>().size(), 36u);
  EXPECT_TRUE(f["replay_bit_identical"].get<bool>()) << "the replay fetched from the server must match its recording";
  EXPECT_GT(f["ticks"].get<std::int64_t>(), 1000);
  cv::imwrite((out_ / "classroom_replay.png").string(), Pixels());
  // Back to this station's own list; signing out forgets the connection.
  ASSERT_TRUE(Act("source", {{"source", "station"}}).ok());
  EXPECT_EQ(Facts()["classroom"]["source"], "station");
  ASSERT_TRUE(Act("sign_out").ok());
  EXPECT_FALSE(Facts()["classroom"]["signed_in"].get<bool>());
}

}  // namespace
}  // namespace pliant::app::gui
