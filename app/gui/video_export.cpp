// Replay video and PNG export: the composed frame (3D view + force plot strip), VideoWriter on a
// temporary file renamed into place.
#include "video_export.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <system_error>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "../number_text.h"
#include "force_plot.h"
#include "replay_model.h"
#include "view3d.h"

namespace pliant::app::gui {

using core::Status;
namespace fs = std::filesystem;

namespace {

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// A hidden file beside `path` with the same extension (the writer picks the container from it).
std::string TempPathFor(const std::string& path) {
  const fs::path p(path);
  const std::string name = "." + p.stem().string() + ".partial-" + std::to_string(::getpid()) + p.extension().string();
  return (p.parent_path() / name).string();
}

void RemoveQuietly(const std::string& path) {
  std::error_code ec;
  fs::remove(path, ec);
}

Status RenameInto(const std::string& temp, const std::string& path, const std::string& what) {
  std::error_code ec;
  fs::rename(temp, path, ec);
  if (ec) {
    RemoveQuietly(temp);
    return Status::Error(what + ": cannot write \"" + path + "\": " + ec.message());
  }
  return Status::Ok();
}

}  // namespace

Status CheckOutputPath(const std::string& path, const std::string& what) {
  if (path.empty()) return Status::Error(what + ": \"path\" must not be empty");
  const fs::path p(path);
  std::error_code ec;
  const fs::path dir = p.parent_path().empty() ? fs::path(".") : p.parent_path();
  if (!fs::is_directory(dir, ec))
    return Status::Error(what + ": cannot write \"" + path + "\": the folder \"" + dir.string() + "\" does not exist");
  if (fs::is_directory(p, ec)) return Status::Error(what + ": \"" + path + "\" is a folder, not a file");
  return Status::Ok();
}

Status ValidateVideoOptions(VideoExportOptions* o) {
  const std::string what = "export_video";
  if (Status s = CheckOutputPath(o->path, what); !s.ok()) return s;
  const std::string ext = Lower(fs::path(o->path).extension().string());
  std::string format = Lower(o->format);
  if (format.empty()) {
    if (ext == ".avi") format = "avi";
    else if (ext == ".mp4") format = "mp4";
    else
      return Status::Error(what + ": \"path\" must end in .avi or .mp4 to choose the format (got \"" + ext +
                           "\"), or give \"format\"");
  }
  if (format != "avi" && format != "mp4")
    return Status::Error(what + ": \"format\" must be \"avi\" (MJPG) or \"mp4\" (mp4v) (got \"" + o->format + "\")");
  if (ext != "." + format)
    return Status::Error(what + ": \"path\" must end in ." + format + " for format \"" + format + "\" (got \"" +
                         o->path + "\")");
  o->format = format;
  if (!(o->fps >= 1.0 && o->fps <= 120.0))
    return Status::Error(what + ": \"fps\" must be in 1..120 (got " + Significant(o->fps, 6) + ")");
  if (o->width < 320 || o->width > 3840 || o->width % 2 != 0)
    return Status::Error(what + ": \"width\" must be even and in 320..3840 (got " + std::to_string(o->width) + ")");
  if (o->height < 240 || o->height > 2160 || o->height % 2 != 0)
    return Status::Error(what + ": \"height\" must be even and in 240..2160 (got " + std::to_string(o->height) + ")");
  if (!(o->speed >= 0.0625 && o->speed <= 16.0))
    return Status::Error(what + ": \"speed\" must be in 0.0625..16 (got " + Significant(o->speed, 6) + ")");
  return Status::Ok();
}

std::int64_t VideoFrameCount(double duration_s, double fps, double speed) {
  const double n = std::round(std::max(duration_s, 0.0) * fps / speed);
  return std::max<std::int64_t>(1, static_cast<std::int64_t>(n));
}

// ---------------------------------------------------------------------------------------------
// Frames

Status ReplayFrameComposer::Create(const ReplayModel& model, View3D* view, int width, int height,
                                   std::unique_ptr<ReplayFrameComposer>* out) {
  if (width < 200 || height < 240) return Status::Error("frame size must be at least 200 x 240 px");
  if (model.ticks.empty()) return Status::Error("the replay has no tick to draw");
  std::unique_ptr<ReplayFrameComposer> c(new ReplayFrameComposer());
  c->model_ = &model;
  c->view_ = view;
  c->width_ = width;
  c->height_ = height;
  // The strip: 40 % of the height (RenderPlot's axes and labels take about 100 px of it), at
  // least the 150 px RenderPlot needs.
  const int plot_h = std::max(150, (height * 4 / 10) & ~1);
  c->view_rect_ = cv::Rect(0, 0, width, height - plot_h);
  c->plot_rect_ = cv::Rect(0, height - plot_h, width, plot_h);
  // The static plot: |F| reduced per pixel column, the band, the limit, the events.
  PlotSpec spec;
  spec.width = width;
  spec.height = plot_h;
  spec.x_label = "t (s)";
  spec.y_label = "|F| (N)";
  spec.fixed_x = true;
  spec.x_min = 0.0;
  spec.x_max = std::max(model.duration_s(), 1e-3);
  spec.y_from_zero = true;
  const ForcePlotInput in = UniformForceInput(model.force_magnitude_n, model.rate_hz);
  PlotSeries line;
  for (const auto& p : ReduceForColumns(in, width)) {
    line.x.push_back(p.first);
    line.y.push_back(p.second);
  }
  line.thickness = 1;
  line.color = {31, 119, 180};
  spec.series.push_back(std::move(line));
  PlotBand band;
  band.y_min = model.band.min_n;
  band.y_max = model.band.max_n;
  spec.bands.push_back(band);
  PlotHLine limit;
  limit.y = model.band.limit_n;
  spec.hlines.push_back(limit);
  for (const curriculum::EventRow& e : model.events) {
    PlotMarker m;
    m.x = std::clamp(e.time_s, spec.x_min, spec.x_max);
    spec.markers.push_back(m);
  }
  if (Status s = RenderPlot(spec, &c->plot_base_, &c->layout_); !s.ok()) return Status::Error("force plot: " + s.message());
  *out = std::move(c);
  return Status::Ok();
}

int ReplayFrameComposer::PlayheadX(double time_s) const {
  const double u = (time_s - layout_.x_min) / (layout_.x_max - layout_.x_min);
  return plot_rect_.x + layout_.area.x + static_cast<int>(std::lround(std::clamp(u, 0.0, 1.0) * (layout_.area.width - 1)));
}

cv::Mat ReplayFrameComposer::Compose(double time_s) {
  cv::Mat frame(height_, width_, CV_8UC3, cv::Scalar(46, 42, 40));
  const std::int64_t tick = model_->TickAt(time_s);
  // 1. The 3D view at the tick, scaled into its area when the view returned another size.
  if (view_ != nullptr) {
    view_->Render(model_->FrameAt(tick), view_rect_.width, view_rect_.height);
    cv::Mat pixels = view_->ReadPixels();
    if (!pixels.empty() && pixels.type() == CV_8UC3) {
      if (pixels.cols != view_rect_.width || pixels.rows != view_rect_.height)
        cv::resize(pixels, pixels, view_rect_.size());
      pixels.copyTo(frame(view_rect_));
    }
  }
  // 2. The time, in the view's corner (numbers only: locale-independent text).
  const std::string label = "t = " + Fixed(model_->TimeOf(tick), 2) + " s";
  cv::putText(frame, label, cv::Point(12, 28), cv::FONT_HERSHEY_SIMPLEX, 0.7, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
  cv::putText(frame, label, cv::Point(12, 28), cv::FONT_HERSHEY_SIMPLEX, 0.7, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  // 3. The plot strip with the playhead.
  plot_base_.copyTo(frame(plot_rect_));
  const int x = PlayheadX(model_->TimeOf(tick));
  const int y0 = plot_rect_.y + layout_.area.y, y1 = y0 + layout_.area.height - 1;
  cv::line(frame, cv::Point(x, y0), cv::Point(x, y1), PlayheadColor(), 2, cv::LINE_8);
  return frame;
}

// ---------------------------------------------------------------------------------------------
// Video

Status VideoExporter::Start(const ReplayModel& model, View3D* view, const VideoExportOptions& options,
                            std::unique_ptr<VideoExporter>* out) {
  std::unique_ptr<VideoExporter> e(new VideoExporter());
  e->options_ = options;
  if (Status s = ValidateVideoOptions(&e->options_); !s.ok()) return s;
  const VideoExportOptions& o = e->options_;
  if (Status s = ReplayFrameComposer::Create(model, view, o.width, o.height, &e->composer_); !s.ok())
    return Status::Error("export_video: " + s.message());
  e->frames_ = VideoFrameCount(model.duration_s(), o.fps, o.speed);
  e->temp_path_ = TempPathFor(o.path);
  const int fourcc = o.format == "avi" ? cv::VideoWriter::fourcc('M', 'J', 'P', 'G')
                                       : cv::VideoWriter::fourcc('m', 'p', '4', 'v');
  bool opened = false;
  try {
    opened = e->writer_.open(e->temp_path_, cv::CAP_FFMPEG, fourcc, o.fps, cv::Size(o.width, o.height), true);
  } catch (const cv::Exception& ex) {
    RemoveQuietly(e->temp_path_);
    return Status::Error("export_video: cannot write \"" + o.path + "\": " + ex.what());
  }
  if (!opened) {
    RemoveQuietly(e->temp_path_);
    return Status::Error("export_video: cannot write \"" + o.path + "\": OpenCV's FFMPEG writer did not open (" +
                         (o.format == "avi" ? "MJPG in .avi" : "mp4v in .mp4") + ")");
  }
  *out = std::move(e);
  return Status::Ok();
}

VideoExporter::~VideoExporter() {
  if (!done_) Cancel();
}

void VideoExporter::Cancel() {
  if (writer_.isOpened()) writer_.release();
  if (!temp_path_.empty()) RemoveQuietly(temp_path_);
  done_ = true;
}

Status VideoExporter::Step(int max_frames) {
  if (done_) return Status::Ok();
  for (int i = 0; i < max_frames && next_ < frames_; ++i, ++next_) {
    const double t = static_cast<double>(next_) * options_.speed / options_.fps;
    const cv::Mat frame = composer_->Compose(t);
    try {
      writer_.write(frame);
    } catch (const cv::Exception& ex) {
      Cancel();
      return Status::Error("export_video: writing \"" + options_.path + "\" failed: " + ex.what());
    }
  }
  if (next_ < frames_) return Status::Ok();
  writer_.release();
  std::error_code ec;
  const auto size = fs::file_size(temp_path_, ec);
  if (ec || size == 0) {
    Cancel();
    return Status::Error("export_video: writing \"" + options_.path + "\" failed: the encoder wrote nothing");
  }
  done_ = true;
  return RenameInto(temp_path_, options_.path, "export_video");
}

Status ExportVideo(const ReplayModel& model, View3D* view, const VideoExportOptions& options) {
  std::unique_ptr<VideoExporter> e;
  if (Status s = VideoExporter::Start(model, view, options, &e); !s.ok()) return s;
  while (!e->done()) {
    if (Status s = e->Step(16); !s.ok()) return s;
  }
  return Status::Ok();
}

// ---------------------------------------------------------------------------------------------
// PNG

Status ExportPng(const ReplayModel& model, View3D* view, double time_s, int width, int height,
                 const std::string& path) {
  const std::string what = "export_png";
  if (Status s = CheckOutputPath(path, what); !s.ok()) return s;
  if (Lower(fs::path(path).extension().string()) != ".png")
    return Status::Error(what + ": \"path\" must end in .png (got \"" + path + "\")");
  std::unique_ptr<ReplayFrameComposer> c;
  if (Status s = ReplayFrameComposer::Create(model, view, width, height, &c); !s.ok())
    return Status::Error(what + ": " + s.message());
  const cv::Mat frame = c->Compose(time_s);
  const std::string temp = TempPathFor(path);
  bool ok = false;
  try {
    ok = cv::imwrite(temp, frame);
  } catch (const cv::Exception& ex) {
    ok = false;
  }
  if (!ok) {
    RemoveQuietly(temp);
    return Status::Error(what + ": cannot write \"" + path + "\" (PNG encoder failed)");
  }
  return RenameInto(temp, path, what);
}

}  // namespace pliant::app::gui
