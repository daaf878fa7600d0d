#pragma once
/// \file scoring.h
/// Scores a run of a scenario from its servo samples, one sample at a time (the recorder's
/// consumer thread calls Add for every tick; replay and tests do the same from a recording).
///
/// Components (each in [0, 1], 1 best), weighted by ScoringWeights into a total of 0..100:
/// - coverage: targets reached / targets (kExploration, kNavigation), sites probed / sites
///   (kProbing), arc length reached along the path / working length (kCanal, capped at 1);
/// - force_band: ticks in contact (|F| >= contact_threshold) with |F| inside [band_min, band_max],
///   over ticks in contact (1 when never in contact and there is nothing to touch);
/// - overshoot: 1 / (1 + count) x clamp(1 - (peak - limit) / limit, 0, 1); an overshoot is an
///   episode of |F| > limit (rising edge; also the apical component over apical_limit for kCanal);
/// - forbidden: 1 / (1 + episodes) of contact with (or tip inside) a forbidden zone;
/// - time: 1 at or under time.target_s, linear to 0 at time.limit_s (completion time: when the last
///   target/site/working length was reached, else the end of the run; incomplete runs get 0);
/// - path: 1 - (rms tip deviation from the path / deviation_limit), clamped (when a path is given;
///   otherwise its weight is ignored);
/// - smoothness: log dimensionless jerk of the tip path (Hogan & Sternad 2009, J Mot Behav 41(6)),
///   mapped linearly from smoothness_poor (0) to smoothness_good (1); per movement (speed >= 1 mm/s)
///   and weighted by each movement's path length (scoring.cpp's design note).
/// Episodes (overshoots, forbidden contacts, deviations) of one kind less than 50 ms apart are one
/// episode (flicker at a zone's edge or at the limit). Deterministic: the same samples give the
/// same score, bit for bit.

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "pliant/core/status.h"
#include "pliant/curriculum/scenario.h"
#include "pliant/haptics/device.h"
#include "pliant/haptics/servo_client.h"
#include "pliant/haptics/servo_loop.h"
#include "pliant/haptics/safety.h"

namespace pliant::curriculum {

/// Kinds of scored events.
enum class EventKind {
  kTargetReached,    ///< a target zone was reached (detail: zone name).
  kSiteProbed,       ///< a probing site was probed (detail: site name; value: depth reached, m).
  kWorkingLength,    ///< the canal's working length was reached (value: arc length, m).
  kForceViolation,   ///< |F| went over the limit (value: the episode's peak, N; duration).
  kApicalViolation,  ///< the apical force went over its limit (value: peak, N).
  kForbiddenContact, ///< contact with a forbidden zone began (detail: zone name).
  kDeviation,        ///< the tip left the path's deviation limit (value: largest deviation, m).
  kSafetyEvent,      ///< a safety event episode began (detail: SafetyEventName).
  kTimeLimit,        ///< the time limit passed.
};
/// "target_reached", "site_probed", "working_length", "force_violation", "apical_violation",
/// "forbidden_contact", "deviation", "safety_event", "time_limit".
const char* EventKindName(EventKind kind);

/// One scored event.
struct ScoreEvent {
  EventKind kind = EventKind::kTargetReached;
  double time_s = 0.0;       ///< start of the event (s, run time).
  double duration_s = 0.0;   ///< episodes: how long it lasted (s); 0 for instants.
  double value = 0.0;        ///< kind-dependent (see EventKind), SI.
  std::string detail;        ///< zone, site or safety event name.
};

/// Per probing site: what the trainee reached.
struct SiteResult {
  std::string name;
  bool probed = false;
  double depth_m = 0.0;         ///< deepest insertion past the entry along the direction (m).
  double force_at_depth_n = 0.0;  ///< |F| when that depth was reached (N).
  bool force_in_band = false;   ///< that force was inside the band.
};

/// The score and how it was made.
struct ScoreBreakdown {
  // Components in [0, 1].
  double coverage = 0.0;
  double force_band = 0.0;
  double overshoot = 0.0;
  double forbidden = 0.0;
  double time = 0.0;
  double path = 0.0;
  double smoothness = 0.0;
  double total = 0.0;  ///< 0..100, weighted mean of the components.
  // The measurements behind them.
  int targets_total = 0;
  int targets_reached = 0;
  std::vector<std::string> targets_missed;  ///< names of targets/sites not reached.
  double time_in_band_s = 0.0;
  double time_in_contact_s = 0.0;
  int overshoot_count = 0;
  double peak_force_n = 0.0;
  double peak_apical_force_n = 0.0;
  int forbidden_contacts = 0;
  bool completed = false;       ///< every target/site/working length reached.
  double completion_time_s = 0.0;  ///< when it was completed (or the run's length when not).
  double path_length_m = 0.0;   ///< length of the tip's path (m).
  double rms_deviation_m = 0.0; ///< rms tip distance from the path (m); 0 without a path.
  double max_deviation_m = 0.0;
  double reached_length_m = 0.0;  ///< kCanal: arc length reached along the path (m).
  double log_dimensionless_jerk = 0.0;  ///< path-weighted mean over the movements.
  int movements = 0;                    ///< movements of >= 0.5 mm the smoothness measured.
  std::vector<SiteResult> sites;  ///< kProbing: one per site, in scenario order.
};

/// How trustworthy the run behind a score is.
struct QualityStamp {
  std::string pliant_version;     ///< PROJECT_VERSION.
  std::string scenario_hash;      ///< ScenarioSpec::content_hash.
  std::string device;             ///< haptics::DeviceKindName.
  bool realtime = false;
  double rate_hz = 1000.0;        ///< nominal servo rate.
  std::int64_t ticks = 0;
  std::int64_t overruns = 0;      ///< ticks over their deadline.
  std::int64_t safety_events = 0; ///< safety episodes (all kinds).
  /// Safety fault episodes by kind (haptics::SafetyEventName, kinds in kSafetyFaultMask with at
  /// least one episode, in bit order): what `reasons` says in English, for a UI to say in words.
  std::vector<std::pair<std::string, std::int64_t>> safety_faults;
  std::int64_t samples_dropped = 0;  ///< samples the recorder lost.
  /// Tick period histogram (real time): counts per bin of `period_bin_us` (µs), from 0.
  std::vector<std::int64_t> period_histogram;
  double period_bin_us = 50.0;
  /// Of `overruns` and `safety_faults`: those in the start-up window (Scorer::SetStartupWindow,
  /// the safety layer's force ramp-in), while the servo thread, the caches and the device settle
  /// and the force is still ramping up from zero. Still faults (zero force, logged), but not the
  /// trainee's doing: they do not make the score untrustworthy (issue 15, item 2).
  std::int64_t startup_overruns = 0;
  std::int64_t startup_faults = 0;
  /// false when the run missed deadlines, lost samples or had safety faults after start-up.
  bool trustworthy = true;
  std::vector<std::string> reasons;  ///< why not trustworthy ("12 overruns").
};

/// Scores one run. Create() allocates; Add() allocates only when it appends an event.
class Scorer {
 public:
  /// `scenario` must outlive the scorer.
  static core::Status Create(const LoadedScenario& scenario, std::unique_ptr<Scorer>* out);
  ~Scorer();
  /// One sample, in tick order.
  void Add(const haptics::ServoSample& sample);
  /// True once everything is reached (the run may stop), or the time limit passed.
  bool done() const;
  /// The score of the samples so far (callable at any time; the final one after the last Add).
  ScoreBreakdown Score() const;
  /// Events so far, in time order.
  const std::vector<ScoreEvent>& events() const;
  /// Histogram of the samples' period_ns in bins of 50 µs from 0 (the last bin holds the rest,
  /// 41 bins: 0..2 ms); all zero in virtual time (period_ns = 0 goes to bin 0).
  std::vector<std::int64_t> period_histogram() const;
  /// The start-up window (s from the first sample), >= 0: deadline misses and fault episodes that
  /// begin in it are counted apart (startup()). 0 (the default): none.
  void SetStartupWindow(double seconds);
  /// Deadline-miss ticks, and fault episodes by SafetyEvent bit, that began in the start-up window.
  struct Startup {
    std::int64_t overrun_ticks = 0;
    std::array<std::int64_t, haptics::kSafetyEventKinds> fault_episodes{};
  };
  const Startup& startup() const;

 private:
  Scorer();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Builds the quality stamp of a run from the loop's statistics and safety report.
QualityStamp MakeQualityStamp(const LoadedScenario& scenario, haptics::DeviceKind device,
                              bool realtime, double rate_hz, const haptics::ServoStats& stats,
                              const haptics::SafetyReport& safety,
                              const std::vector<std::int64_t>& period_histogram,
                              const std::string& pliant_version,
                              const Scorer::Startup& startup = Scorer::Startup());

/// JSON text of a breakdown / stamp / events (the database stores these; `pliant run --json`
/// prints them). Numbers are locale-independent.
std::string BreakdownToJson(const ScoreBreakdown& breakdown);
std::string QualityStampToJson(const QualityStamp& stamp);

}  // namespace pliant::curriculum
