#pragma once
/// \file video_export.h
/// The replay as a video (OpenCV VideoWriter: MJPG in .avi, mp4v in .mp4) and a frame as a PNG.
/// A frame is the 3D view rendered offscreen (View3D::Render + ReadPixels) on top and the force
/// plot (app/plot.h, drawn with OpenCV) with a playhead in a strip at the bottom (40 % of the
/// height, at least 150 px).
///
/// Design note. Rendering needs the UI thread's GL context, so a VideoExporter writes a few frames
/// per Step() and the screen calls it once per UI frame (Busy until done); ExportVideo loops Step
/// for callers that may block (tests, a command line). The plot strip is rendered once
/// (RenderPlot) and each frame copies it and draws the playhead from the returned layout. The
/// writer writes a hidden temporary file in the destination's folder with the same extension
/// (VideoWriter picks the container from it) and renames it on success, so a failure or a cancel
/// leaves nothing at the path. Text in the frame is unit symbols and numbers only: OpenCV's
/// Hershey fonts have no glyphs beyond ASCII, so no translated words go into a frame.
/// Frame i shows replay time i * speed / fps; frames = max(1, round(duration * fps / speed)).
#include <cstdint>
#include <memory>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "../plot.h"
#include "pliant/core/status.h"

namespace pliant::app::gui {

class View3D;
struct ReplayModel;

/// What to export. Sizes in pixels (even, for the mp4 encoder).
struct VideoExportOptions {
  std::string path;           ///< destination; its extension must match the format.
  std::string format;         ///< "avi" (MJPG) or "mp4" (mp4v); empty: from the path's extension.
  double fps = 30.0;          ///< frames per second of the video, 1..120.
  int width = 960;            ///< frame width (px), even, 320..3840.
  int height = 540;           ///< frame height (px), even, 240..2160.
  double speed = 1.0;         ///< replay seconds per video second, 0.0625..16.
};

/// Checks `options` (fills an empty format from the extension). Errors name the field and rule.
core::Status ValidateVideoOptions(VideoExportOptions* options);
/// Frames of a video of `duration_s` of replay: max(1, round(duration * fps / speed)).
std::int64_t VideoFrameCount(double duration_s, double fps, double speed);

/// Composes frames of a replay at one size: 3D view above, force plot strip below.
class ReplayFrameComposer {
 public:
  /// `view` may be null (the 3D area is then left background grey). `model` and `view` must
  /// outlive the composer.
  static core::Status Create(const ReplayModel& model, View3D* view, int width, int height,
                             std::unique_ptr<ReplayFrameComposer>* out);
  /// The frame at replay time `time_s` (BGR, width x height). Renders the view (UI thread, GL).
  cv::Mat Compose(double time_s);
  /// Where the plot strip is in a frame (px), and its data area and range.
  cv::Rect plot_rect() const { return plot_rect_; }
  const PlotLayout& plot_layout() const { return layout_; }  ///< area relative to plot_rect().
  /// The playhead's colour in the frame (BGR) and its x (frame px) at `time_s`.
  static cv::Scalar PlayheadColor() { return cv::Scalar(0, 200, 255); }
  int PlayheadX(double time_s) const;

 private:
  ReplayFrameComposer() = default;
  const ReplayModel* model_ = nullptr;
  View3D* view_ = nullptr;
  int width_ = 0, height_ = 0;
  cv::Rect view_rect_, plot_rect_;
  cv::Mat plot_base_;
  PlotLayout layout_;
};

/// A video being written, a few frames per Step.
class VideoExporter {
 public:
  /// Validates, opens the writer on the temporary file. Errors: bad options, a folder that does
  /// not exist, a writer OpenCV cannot open (named with the codec and the path).
  static core::Status Start(const ReplayModel& model, View3D* view, const VideoExportOptions& options,
                            std::unique_ptr<VideoExporter>* out);
  ~VideoExporter();  ///< an unfinished export is cancelled (its temporary file removed).

  /// Writes up to `max_frames` frames; after the last one closes the writer and renames the file
  /// into place. An error cancels the export.
  core::Status Step(int max_frames);
  bool done() const { return done_; }
  std::int64_t frames_written() const { return next_; }
  std::int64_t frame_count() const { return frames_; }
  double progress() const { return frames_ > 0 ? static_cast<double>(next_) / static_cast<double>(frames_) : 1.0; }
  const VideoExportOptions& options() const { return options_; }
  /// Stops and removes the temporary file (nothing at the path).
  void Cancel();

 private:
  VideoExporter() = default;
  VideoExportOptions options_;
  std::string temp_path_;
  std::unique_ptr<ReplayFrameComposer> composer_;
  cv::VideoWriter writer_;
  std::int64_t frames_ = 0, next_ = 0;
  bool done_ = false;
};

/// Start + Step until done (blocking; UI thread for the view).
core::Status ExportVideo(const ReplayModel& model, View3D* view, const VideoExportOptions& options);

/// The frame at `time_s`, `width` x `height` (as a video frame), written as a PNG at `path`
/// (must end in .png) through a temporary file. Errors name the path and the rule.
core::Status ExportPng(const ReplayModel& model, View3D* view, double time_s, int width, int height,
                       const std::string& path);

/// The PNG/video rule shared by both: `path`'s folder exists and `path` is not a folder.
core::Status CheckOutputPath(const std::string& path, const std::string& what);

}  // namespace pliant::app::gui
