// Video and PNG export of a replay (app/gui/video_export.h) from a real recorded session, with the
// 3D view rendering offscreen in a GLFW window's 3.3 core context: MJPG .avi and mp4v .mp4
// read back by cv::VideoCapture with duration * fps / speed frames (within 1) of the asked size,
// the force plot strip in every frame with the playhead where the frame's time puts it; a bad
// path or format is an error that leaves no file; a PNG reads back.
#include <gtest/gtest.h>

#include <GLFW/glfw3.h>

#include <cmath>
#include <filesystem>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "gui/replay_model.h"
#include "gui/video_export.h"
#include "gui/view3d.h"
#include "recorded_session.h"

namespace pliant::app::gui {
namespace {

namespace fs = std::filesystem;
using testing::Recorded;

// One replay model, one hidden window and view for the whole suite.
class VideoExport : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const testing::RecordedSession& r = Recorded();
    ASSERT_TRUE(r.error.empty()) << r.error;
    std::unique_ptr<curriculum::Database> db;
    ASSERT_TRUE(curriculum::Database::Open(r.db_path, false, &db).ok());
    model_ = new ReplayModel();
    const core::Status s = LoadReplay(db.get(), r.session_id, {}, model_);
    ASSERT_TRUE(s.ok()) << s.message();
    window_ = testing::SharedGlWindow();
    ASSERT_NE(window_, nullptr) << "no display or no OpenGL 3.3 core (run through with_display.sh)";
    view_ = new View3D();
    const core::Status vs = view_->Init();
    ASSERT_TRUE(vs.ok()) << vs.message();
    view_->SetScenario(*model_->scenario);
    dir_ = r.dir / "export";
    fs::create_directories(dir_);
  }
  static void TearDownTestSuite() {
    delete view_;
    view_ = nullptr;
    delete model_;
    model_ = nullptr;
  }
  void SetUp() override {
    ASSERT_NE(model_, nullptr);
    ASSERT_NE(view_, nullptr);
  }

  // No hidden temporary file is left in the export folder.
  static int HiddenFiles() {
    int n = 0;
    for (const auto& e : fs::directory_iterator(dir_))
      if (e.path().filename().string().rfind('.', 0) == 0) ++n;
    return n;
  }

  static ReplayModel* model_;
  static View3D* view_;
  static GLFWwindow* window_;
  static fs::path dir_;
};
ReplayModel* VideoExport::model_ = nullptr;
View3D* VideoExport::view_ = nullptr;
GLFWwindow* VideoExport::window_ = nullptr;
fs::path VideoExport::dir_;

// The column of `frame`'s plot area where the playhead (orange: red high, blue low, green
// mid-high) is, and how many of the area's rows it fills there. The band (pale green), the limit
// (red, green low), the force line (blue) and the background (white) all fail the test; JPEG's
// halved chroma blurs the colour, hence the loose thresholds.
std::pair<int, int> FindPlayhead(const cv::Mat& frame, const ReplayFrameComposer& c) {
  const cv::Rect area(c.plot_rect().x + c.plot_layout().area.x, c.plot_rect().y + c.plot_layout().area.y,
                      c.plot_layout().area.width, c.plot_layout().area.height);
  int best_x = -1, best = 0;
  for (int x = area.x; x < area.x + area.width; ++x) {
    int n = 0;
    for (int y = area.y; y < area.y + area.height; ++y) {
      const cv::Vec3b p = frame.at<cv::Vec3b>(y, x);
      if (p[2] - p[0] > 100 && p[1] > 120 && p[2] > 180) ++n;
    }
    if (n > best) best = n, best_x = x;
  }
  return {best_x, best};
}

void ExpectFrameShowsThePlot(const cv::Mat& frame, const ReplayFrameComposer& c, double time_s, const std::string& what) {
  const cv::Mat strip = frame(c.plot_rect());
  cv::Scalar mean, dev;
  cv::meanStdDev(strip, mean, dev);
  EXPECT_GT(dev[0] + dev[1] + dev[2], 20.0) << what << ": the plot strip is one colour";
  const auto [x, rows] = FindPlayhead(frame, c);
  EXPECT_GT(rows, c.plot_layout().area.height / 2) << what << ": no playhead";
  EXPECT_NEAR(x, c.PlayheadX(time_s), 2) << what << ": playhead not at t = " << time_s;
}

// Writes a video, reads it back frame by frame; checks count, size and the plot of three frames.
void CheckVideo(const ReplayModel& model, View3D* view, const VideoExportOptions& o) {
  const core::Status s = ExportVideo(model, view, o);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_TRUE(fs::exists(o.path));
  std::unique_ptr<ReplayFrameComposer> c;
  ASSERT_TRUE(ReplayFrameComposer::Create(model, view, o.width, o.height, &c).ok());
  cv::VideoCapture cap(o.path, cv::CAP_FFMPEG);
  ASSERT_TRUE(cap.isOpened()) << o.path;
  EXPECT_EQ(cap.get(cv::CAP_PROP_FRAME_WIDTH), o.width);
  EXPECT_EQ(cap.get(cv::CAP_PROP_FRAME_HEIGHT), o.height);
  const double expected = model.duration_s() * o.fps / o.speed;
  const std::int64_t n = VideoFrameCount(model.duration_s(), o.fps, o.speed);
  const std::int64_t probes[] = {0, n / 2, n - 1};
  std::int64_t count = 0;
  cv::Mat frame;
  while (cap.read(frame)) {
    ASSERT_EQ(frame.cols, o.width);
    ASSERT_EQ(frame.rows, o.height);
    for (std::int64_t p : probes) {
      if (p == count) {
        double lo, hi;
        cv::minMaxLoc(frame.reshape(1), &lo, &hi);
        EXPECT_LT(lo + 50, hi) << "frame " << count << " is one colour";
        ExpectFrameShowsThePlot(frame, *c, static_cast<double>(count) * o.speed / o.fps,
                                o.path + " frame " + std::to_string(count));
      }
    }
    ++count;
  }
  EXPECT_NEAR(static_cast<double>(count), expected, 1.0) << o.path;
  EXPECT_EQ(count, n);
  int hidden = 0;
  for (const auto& e : fs::directory_iterator(fs::path(o.path).parent_path()))
    if (e.path().filename().string().rfind('.', 0) == 0) ++hidden;
  EXPECT_EQ(hidden, 0) << "a temporary file was left behind";
}

TEST_F(VideoExport, MjpgAviReadsBackWithTheFramesAndSizeAsked) {
  VideoExportOptions o;
  o.path = (dir_ / "replay.avi").string();
  o.fps = 25;
  o.width = 640;
  o.height = 480;
  o.speed = 4.0;
  ASSERT_NO_FATAL_FAILURE(CheckVideo(*model_, view_, o));
}

TEST_F(VideoExport, Mp4vMp4ReadsBackWithTheFramesAndSizeAsked) {
  VideoExportOptions o;
  o.path = (dir_ / "replay.mp4").string();
  o.fps = 20;
  o.width = 800;
  o.height = 450;
  o.speed = 2.5;
  ASSERT_NO_FATAL_FAILURE(CheckVideo(*model_, view_, o));
}

TEST_F(VideoExport, ViewAreaIsDrawnWhenTheViewRenders) {
  // The 3D view draws the scene above the plot.
  view_->Render(model_->FrameAt(0), 320, 200);
  const cv::Mat pixels = view_->ReadPixels();
  ASSERT_FALSE(pixels.empty()) << "the 3D view rendered no pixels";
  std::unique_ptr<ReplayFrameComposer> c;
  ASSERT_TRUE(ReplayFrameComposer::Create(*model_, view_, 640, 480, &c).ok());
  const cv::Mat frame = c->Compose(model_->duration_s() / 2);
  cv::Scalar mean, dev;
  cv::meanStdDev(frame(cv::Rect(0, 40, 640, c->plot_rect().y - 40)), mean, dev);
  EXPECT_GT(dev[0] + dev[1] + dev[2], 10.0) << "the 3D area is one colour";
}

TEST_F(VideoExport, BadPathIsAnErrorAndLeavesNoFile) {
  VideoExportOptions o;
  o.path = (dir_ / "no_such_folder" / "x.avi").string();
  core::Status s = ExportVideo(*model_, view_, o);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("does not exist"), std::string::npos) << s.message();
  EXPECT_FALSE(fs::exists(o.path));
  EXPECT_FALSE(fs::exists(dir_ / "no_such_folder"));
  // A folder as the path.
  o.path = dir_.string();
  s = ExportVideo(*model_, view_, o);
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(HiddenFiles(), 0);
}

TEST_F(VideoExport, UnknownFormatOrExtensionIsAnErrorNamingIt) {
  VideoExportOptions o;
  o.path = (dir_ / "x.mkv").string();
  core::Status s = ExportVideo(*model_, view_, o);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find(".avi or .mp4"), std::string::npos) << s.message();
  o.format = "webm";
  s = ExportVideo(*model_, view_, o);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("\"format\""), std::string::npos) << s.message();
  o.path = (dir_ / "x.avi").string();
  o.format = "mp4";
  s = ExportVideo(*model_, view_, o);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("must end in .mp4"), std::string::npos) << s.message();
  o.format = "avi";
  o.fps = 0;
  s = ExportVideo(*model_, view_, o);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("\"fps\""), std::string::npos) << s.message();
  EXPECT_FALSE(fs::exists(dir_ / "x.mkv"));
  EXPECT_FALSE(fs::exists(dir_ / "x.avi"));
  EXPECT_EQ(HiddenFiles(), 0);
}

TEST_F(VideoExport, CancelledExportLeavesNoFile) {
  VideoExportOptions o;
  o.path = (dir_ / "cancelled.avi").string();
  o.width = 320;
  o.height = 240;
  std::unique_ptr<VideoExporter> e;
  ASSERT_TRUE(VideoExporter::Start(*model_, view_, o, &e).ok());
  ASSERT_TRUE(e->Step(3).ok());
  EXPECT_EQ(e->frames_written(), 3);
  EXPECT_EQ(HiddenFiles(), 1) << "the frames go to a hidden temporary file";
  e.reset();  // destroyed unfinished: cancelled
  EXPECT_FALSE(fs::exists(o.path));
  EXPECT_EQ(HiddenFiles(), 0);
}

TEST_F(VideoExport, PngReadsBackWithThePlotAndPlayhead) {
  const std::string path = (dir_ / "frame.png").string();
  const double t = 5.0;
  const core::Status s = ExportPng(*model_, view_, t, 640, 360, path);
  ASSERT_TRUE(s.ok()) << s.message();
  const cv::Mat png = cv::imread(path, cv::IMREAD_COLOR);
  ASSERT_FALSE(png.empty());
  EXPECT_EQ(png.cols, 640);
  EXPECT_EQ(png.rows, 360);
  std::unique_ptr<ReplayFrameComposer> c;
  ASSERT_TRUE(ReplayFrameComposer::Create(*model_, view_, 640, 360, &c).ok());
  ExpectFrameShowsThePlot(png, *c, t, "png");
  // Lossless: the PNG is the composed frame exactly.
  const cv::Mat again = c->Compose(t);
  EXPECT_EQ(cv::norm(png, again, cv::NORM_INF), 0.0);
  // Bad paths: a missing folder, another extension; nothing written.
  EXPECT_FALSE(ExportPng(*model_, view_, t, 640, 360, (dir_ / "nope" / "f.png").string()).ok());
  const core::Status jpg = ExportPng(*model_, view_, t, 640, 360, (dir_ / "f.jpg").string());
  ASSERT_FALSE(jpg.ok());
  EXPECT_NE(jpg.message().find(".png"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir_ / "f.jpg"));
  EXPECT_EQ(HiddenFiles(), 0);
}

}  // namespace
}  // namespace pliant::app::gui
