#pragma once
/// \file replay_model.h
/// A recorded session made ready for playback: re-simulated in virtual time from its recorded
/// poses (curriculum::PrepareReplay, the same setup `pliant replay` verifies), keeping per tick
/// what the review screen draws: the rod's nodes, the stylus and handle poses, the contacts, the
/// commanded force; plus the scenario's force band and the session's scored events, so the
/// screen can scrub to any tick.
///
/// Design note. The recording itself has the stylus pose, force and contacts of every tick but
/// not the rod's shape (a recording stores what the device and the scorer saw); the shape comes
/// back by re-simulating, which in virtual time is bit-identical to the recorded run (the forces
/// are compared tick by tick and the mismatches counted). The shape is read from the run's
/// RodShapeFrame slot (SceneRunOptions::live.shape) inside the consumer, which in virtual time
/// runs after each tick on the same thread, so the slot holds exactly that tick's shape (its
/// stamp is the tool's step count, a fixed offset from the sample's tick).
///
/// Memory: shapes are stored as float (12 bytes per node) besides kBytesPerTickFixed (116 bytes:
/// the force as double for the bit-exact check, the stylus and handle poses as float) and 32
/// bytes per contact: 12 n + 116 bytes per tick. Measured on the shipped cavity_exploration good
/// session (25 nodes, 19 747 ticks at 1 kHz, 6 075 contacts): 8.48 MB, 429 kB per second of
/// session. Above ReplayLoadOptions::max_shape_bytes the shapes are kept every k-th tick (the
/// nearest earlier one is shown). Rejected: storing the samples as they are (a ServoSample is
/// over 400 bytes and still lacks the shape) and re-simulating on every seek (seconds of
/// simulation per scrub).
///
/// Threads: ReplayLoader runs the load on its own thread with its own database connection
/// (SQLite connections are per thread); the UI polls done() and takes the model.
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pliant/core/status.h"
#include "pliant/curriculum/classroom.h"
#include "pliant/curriculum/database.h"
#include "pliant/curriculum/scenario.h"
#include "pliant/curriculum/session_run.h"
#include "pliant/haptics/live_run.h"
#include "pliant/haptics/servo_client.h"

#include "view3d.h"

namespace pliant::app::gui {

/// A pose stored in floats: position (m) and unit quaternion (world <- body).
struct PoseF {
  Eigen::Vector3f position_m = Eigen::Vector3f::Zero();
  Eigen::Quaternionf rotation = Eigen::Quaternionf::Identity();
  static PoseF From(const core::Pose& p);
  core::Pose ToPose() const;
};

/// One tick as kept for playback (fixed part; the shape and the contacts live in pools).
struct ReplayTick {
  Eigen::Vector3d force_n = Eigen::Vector3d::Zero();  ///< commanded force after safety (N), exact.
  PoseF stylus;                  ///< world <- stylus as recorded.
  std::uint32_t contact_first = 0;  ///< index of this tick's first contact in ReplayModel::contacts.
  std::uint8_t contacts = 0;        ///< contacts of this tick (<= kMaxSampleContacts).
};

/// Bytes per tick besides the shape and the contacts: ReplayTick, the plotted |F| (float) and the
/// shape's handle pose.
inline constexpr std::size_t kBytesPerTickFixed = sizeof(ReplayTick) + sizeof(float) + sizeof(PoseF);

/// The scenario's force thresholds (N), as the plot shades them.
struct ForceBand {
  double min_n = 0.0;
  double max_n = 1.0;
  double limit_n = 1.5;
};

/// A session ready to scrub. Plain data once loaded; UI thread only.
struct ReplayModel {
  curriculum::SessionRow session;
  std::unique_ptr<curriculum::LoadedScenario> scenario;  ///< the scenario as recorded (for the view).
  double rate_hz = 1000.0;
  std::vector<ReplayTick> ticks;                 ///< (num ticks), tick k at time k / rate_hz.
  std::vector<float> force_magnitude_n;          ///< (num ticks) |force_n| for the plot (N).
  std::vector<haptics::SampleContact> contacts;  ///< pool indexed by ReplayTick::contact_first.
  int shape_stride = 1;                          ///< a shape is kept for every shape_stride-th tick.
  int shape_nodes = 0;                           ///< nodes per stored shape (<= kMaxShapeNodes).
  std::vector<PoseF> shape_handle;               ///< (num shapes) world <- handle.
  std::vector<Eigen::Vector3f> shape_nodes_m;    ///< (num shapes x shape_nodes) world (m), clamp first.
  ForceBand band;
  std::vector<curriculum::EventRow> events;      ///< the session's scored events, by time.
  /// The re-simulation against the recording: ticks whose commanded force differs bit for bit
  /// (0 for a virtual-time session), the largest difference, the first differing tick (-1: none).
  std::int64_t force_mismatches = 0;
  double max_force_error_n = 0.0;
  std::int64_t first_mismatch_tick = -1;
  /// Ticks whose shape slot held another tick's shape when read (0 expected: virtual time), by
  /// the frame's tick stamp keeping its offset from the sample's tick.
  std::int64_t shape_tick_mismatches = 0;

  std::int64_t num_ticks() const { return static_cast<std::int64_t>(ticks.size()); }
  /// Duration shown: (num ticks - 1) / rate (s); the last tick is at this time.
  double duration_s() const;
  /// The tick shown at time t: round(t * rate), clamped to [0, num ticks - 1].
  std::int64_t TickAt(double time_s) const;
  double TimeOf(std::int64_t tick) const { return static_cast<double>(tick) / rate_hz; }
  /// Index of the stored shape shown at `tick` (the nearest kept one at or before it).
  std::int64_t ShapeIndexAt(std::int64_t tick) const;
  /// The stored nodes of tick's shape (shape_nodes entries).
  const Eigen::Vector3f* ShapeAt(std::int64_t tick) const;
  /// What the 3D view draws at `tick`: rod, stylus, contacts, handle force.
  ViewFrame FrameAt(std::int64_t tick) const;
  /// Memory held by the per-tick arrays (bytes), and per second of session.
  std::size_t bytes() const;
  double bytes_per_second() const;
};

/// How to load.
struct ReplayLoadOptions {
  /// Cap of the stored shapes (bytes); above it every k-th tick's shape is kept. Default 256 MiB
  /// (a 25-node shape and its handle pose are 332 B: 13 minutes at 1 kHz with every tick).
  std::size_t max_shape_bytes = std::size_t{256} << 20;
};

/// Loads session `session_id` of `db` (blocking): PrepareReplay, the virtual-time re-simulation,
/// the events. `progress` (may be null) goes 0..1 during the run; `cancel` (may be null) ends it
/// early with an error. Errors name the session and the rule; `*out` is written only on success.
core::Status LoadReplay(curriculum::Database* db, std::int64_t session_id, const ReplayLoadOptions& options,
                        ReplayModel* out, std::atomic<double>* progress = nullptr,
                        const std::atomic<bool>* cancel = nullptr);

/// The same from a session read anywhere (the station's file, the classroom server) and its events.
core::Status LoadReplay(const curriculum::RecordedSession& recorded, const std::vector<curriculum::EventRow>& events,
                        const ReplayLoadOptions& options, ReplayModel* out, std::atomic<double>* progress = nullptr,
                        const std::atomic<bool>* cancel = nullptr);

/// LoadReplay on a worker thread with its own connection to `db_path`, or to the classroom server.
class ReplayLoader {
 public:
  ReplayLoader(std::string db_path, std::int64_t session_id, ReplayLoadOptions options = {});
  /// Session `uuid` (or a unique prefix) fetched from the classroom server as `server`'s account.
  ReplayLoader(curriculum::ServerAddress server, std::string uuid, ReplayLoadOptions options = {});
  ~ReplayLoader();  ///< cancels and joins.
  ReplayLoader(const ReplayLoader&) = delete;
  ReplayLoader& operator=(const ReplayLoader&) = delete;

  std::int64_t session_id() const { return session_id_; }  ///< 0 for a session of the server
  const std::string& uuid() const { return uuid_; }         ///< the server's session ("" for a local one)
  bool done() const { return done_.load(std::memory_order_acquire); }
  double progress() const { return progress_.load(std::memory_order_relaxed); }
  /// After done(): the load's status, and the model (moved out once; null on failure).
  const core::Status& status() const { return status_; }
  std::unique_ptr<ReplayModel> Take();
  /// Blocks until done (tests).
  void Wait();

 private:
  std::int64_t session_id_;
  std::string uuid_;
  std::atomic<bool> done_{false};
  std::atomic<bool> cancel_{false};
  std::atomic<double> progress_{0.0};
  core::Status status_;
  std::unique_ptr<ReplayModel> model_;
  std::thread thread_;
};

}  // namespace pliant::app::gui
