#pragma once
/// \file run_trace.h
/// What a run leaves behind, built from the servo's per-tick samples on the consumer side (never in
/// the tick): a summary (tick cost and period percentiles, force while in contact, contacts, the
/// trace hash) and the per-tick CSV trace of `pliant run --trace`.
///
/// The trace hash is FNV-1a (64 bit) over the IEEE-754 bit patterns of every tick's commanded force
/// (x, y, z), in tick order: two runs have the same hash exactly when every rendered force is the
/// same to the last bit. A virtual-time run is deterministic, so its hash is a regression check.

#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "pliant/core/status.h"
#include "pliant/haptics/servo_client.h"

namespace pliant::haptics {

/// Percentiles of a set of durations (ns).
struct DurationPercentiles {
  std::int64_t p50_ns = 0;
  std::int64_t p99_ns = 0;
  std::int64_t max_ns = 0;
  std::int64_t count = 0;
};

/// Nearest-rank percentiles of `values` (sorted copy; empty gives zeros).
DurationPercentiles ComputePercentiles(std::vector<std::int64_t> values);

/// Accumulated over a run's samples.
class RunSummary {
 public:
  /// Reserves room for `expected_ticks` samples (the costs are kept for exact percentiles).
  explicit RunSummary(std::int64_t expected_ticks = 0);

  /// Adds one tick's sample.
  void Add(const ServoSample& sample);

  std::int64_t ticks() const { return ticks_; }
  /// Tick cost (the work of the tick: device, safety, simulation) percentiles.
  DurationPercentiles tick_cost() const { return ComputePercentiles(costs_); }
  /// |period - nominal| percentiles (real time only; empty in virtual time).
  DurationPercentiles period_jitter(double rate_hz) const;
  /// FNV-1a 64 of the commanded forces (see the file comment).
  std::uint64_t trace_hash() const { return hash_; }
  /// Ticks with at least one pressing contact, and the most contacts in one tick.
  std::int64_t contact_ticks() const { return contact_ticks_; }
  int max_contacts() const { return max_contacts_; }
  /// Peak and mean commanded force magnitude over the ticks in contact (N); 0 without contact.
  double peak_force_n() const { return peak_force_n_; }
  double mean_force_in_contact_n() const {
    return contact_ticks_ > 0 ? force_sum_n_ / static_cast<double>(contact_ticks_) : 0.0;
  }
  /// Deepest penetration seen (m).
  double max_penetration_m() const { return max_penetration_m_; }
  /// Ticks that ran the full collision, and approximate (tangent-plane) ticks.
  std::int64_t full_updates() const { return full_updates_; }
  /// Duration covered (s): last sample time - first sample time + one period is the caller's.
  double first_time_s() const { return first_time_s_; }
  double last_time_s() const { return last_time_s_; }

 private:
  std::int64_t ticks_ = 0;
  std::vector<std::int64_t> costs_;
  std::vector<std::int64_t> periods_;
  std::uint64_t hash_ = 14695981039346656037ull;  // FNV-1a offset basis
  std::int64_t contact_ticks_ = 0;
  int max_contacts_ = 0;
  double peak_force_n_ = 0.0;
  double force_sum_n_ = 0.0;
  double max_penetration_m_ = 0.0;
  std::int64_t full_updates_ = 0;
  double first_time_s_ = 0.0;
  double last_time_s_ = 0.0;
};

/// "0123456789abcdef": 16 hex digits.
std::string HashHex(std::uint64_t hash);

/// Writes the per-tick trace as CSV, one row per tick, numbers in the shortest form that reads back
/// to the same double (std::to_chars: locale-independent). Columns:
///   t_s, px_m, py_m, pz_m, qw, qx, qy, qz          stylus pose (ReplayDevice reads these)
///   fx_n, fy_n, fz_n                               commanded handle force (after safety)
///   raw_fx_n, raw_fy_n, raw_fz_n                   the simulation's force (before safety)
///   tip_x_m, tip_y_m, tip_z_m, contacts, max_penetration_m, full_update, force_scale,
///   safety_events, tick_cost_ns
/// Open() writes to a temporary file beside the target; Close() renames it into place, so a
/// failed run leaves no partial trace.
class TraceCsvWriter {
 public:
  TraceCsvWriter() = default;
  ~TraceCsvWriter();
  TraceCsvWriter(const TraceCsvWriter&) = delete;
  TraceCsvWriter& operator=(const TraceCsvWriter&) = delete;

  /// Opens `path` (its temporary) and writes the header. Errors name the path.
  core::Status Open(const std::string& path);
  /// Appends one row.
  void Write(const ServoSample& sample);
  /// Flushes, checks for write errors and moves the file into place.
  core::Status Close();
  /// Drops the temporary file (on a failed run).
  void Abandon();

 private:
  std::FILE* file_ = nullptr;
  std::string path_, temp_path_;
  std::string row_;
};

}  // namespace pliant::haptics
