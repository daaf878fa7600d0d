// Scoring (scoring.h): a stream of ServoSamples -> a ScoreBreakdown, events and a period
// histogram; the quality stamp of a run; JSON of both.
//
// Design note. Everything is streamed: Add() updates counters, per-zone/site/episode state and a
// 100 Hz block-mean series of the tip (only its last four means are kept), so Add allocates
// nothing except when it appends an event, and Score() is a pure function of that state. Geometry
// is tested in the frame of the zone's object: world points (the tip, contact points) are mapped
// with the inverse of the object's pose, x_o = R^T (x_w - p). Times of episodes come from the
// samples' time_s; time totals (in contact, in band) count ticks at the scene's nominal period,
// so virtual and real-time runs of the same motion score alike.
//
// Smoothness: log dimensionless jerk, LDLJ = -ln( D^3 / v_peak^2 * integral |d^2 v/dt^2|^2 dt )
// (Hogan & Sternad 2009, J Mot Behav 41(6); Balasubramanian et al. 2012, IEEE TBME 59(8), eq. 2),
// per movement, D its duration; the run's value is the path-length-weighted mean over its
// movements. A movement is a stretch of block speed >= 1 mm/s (pauses under 0.25 s included),
// from the last rest block before it to the first after it, with the jerk of the 0.25 s of rest
// before and after it (the onset and stopping jerk of a smooth movement come while it is slow). Rejected: one LDLJ over the whole run, which for
// an exercise of many reaches and holds measures mostly how long the holds were (the shipped
// good scripts scored -25, their bad ones -23). At 1 kHz the third finite difference of the
// tip amplifies the rod's contact vibration (hundreds of Hz) by (2 pi f)^3; the tip is therefore
// averaged over blocks of round(rate / 100) ticks (a 10 ms moving average, zeros at multiples of
// 100 Hz, sampled at 100 Hz), speed is the central difference of the block means and jerk their
// third difference; the jerk integral is the sum of |jerk|^2 h (h = 10 ms). A minimum-jerk
// movement inside rest gives the closed form to within about 5 h / T (the jerk steps at its start
// and end are smeared over a block; tests/curriculum/scoring_test.cpp). Rejected: differentiating
// at 1 kHz (the vibration dominates) and a Butterworth filter (needs state per order and a
// cut-off choice that the moving average avoids; its phase lag does not matter here).
// The same block means give path_length_m, which a 1 kHz sum would inflate by the vibration.

#include "pliant/curriculum/scoring.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

namespace pliant::curriculum {
namespace {

using core::Status;
using Json = nlohmann::json;

constexpr int kHistogramBins = 41;
// Movements for the smoothness measure (design note): moving while the 100 Hz block speed is at
// least 1 mm/s (about twice what the 0.023 mm encoder step of a PHANToM Desktop makes of a still
// hand over a 20 ms central difference); the jerk of the 0.25 s of rest before and after a
// movement belongs to it, and a pause shorter than 0.25 s does not end it (a hesitation is part of
// the movement it interrupts); movements shorter than 0.5 mm are tremor, not movements.
constexpr double kMoveSpeedMPerS = 1e-3;
constexpr int kRestJerkBlocks = 25;
constexpr double kMinMovementPathM = 0.5e-3;
constexpr double kHistogramBinUs = 50.0;
constexpr std::size_t kNoEvent = std::numeric_limits<std::size_t>::max();
/// Rate of the smoothed tip series (Hz).
constexpr double kSmoothingRateHz = 100.0;
/// Tolerance of dwell comparisons: sample times are sums of periods in floating point, so a
/// dwell of exactly k periods may come out 1 ulp short.
constexpr double kTimeEpsilonS = 1e-9;
/// The canal's reached length counts positions within this many deviation limits of the path.
constexpr double kReachDeviationFactor = 2.0;

// world <- object pose inverted.
struct Frame {
  Eigen::Matrix3d rt = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Vector3d ToLocal(const Eigen::Vector3d& x) const { return rt * (x - p); }
  Eigen::Vector3d DirectionToLocal(const Eigen::Vector3d& v) const { return rt * v; }
};

// Closest point of a polyline to x: distance, arc length from points[0], unit tangent there.
struct Projection {
  double distance_m = 0.0;
  double arc_length_m = 0.0;
  Eigen::Vector3d tangent = Eigen::Vector3d::UnitX();
};

Projection Project(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& x) {
  Projection best;
  best.distance_m = std::numeric_limits<double>::infinity();
  double start = 0.0;
  for (std::size_t i = 0; i + 1 < points.size(); ++i) {
    const Eigen::Vector3d ab = points[i + 1] - points[i];
    const double len2 = ab.squaredNorm();
    const double len = std::sqrt(len2);
    const double u = len2 > 0.0 ? std::clamp((x - points[i]).dot(ab) / len2, 0.0, 1.0) : 0.0;
    const double d = (x - (points[i] + u * ab)).norm();
    if (d < best.distance_m) {
      best.distance_m = d;
      best.arc_length_m = start + u * len;
      if (len > 0.0) best.tangent = ab / len;
    }
    start += len;
  }
  return best;
}

// A zone with its object and region resolved.
// An episode whose event is kept up to date while it lasts.
struct Episode {
  bool active = false;
  std::size_t event = kNoEvent;
  double last_on_s = 0.0;  // time of the last tick it was on
};

struct Zone {
  const ZoneSpec* spec = nullptr;
  int object = -1;  // -1: world frame
  int region = -1;  // kSurface: label, -1 = every triangle
  // Target state.
  double inside_since_s = std::numeric_limits<double>::quiet_NaN();
  bool reached = false;
  // Forbidden state.
  Episode contact;
};


// Episodes of one kind separated by less than this (s) are one episode: a contact at the edge of a
// zone, or a force at its limit, flickers for a few ticks as the rod vibrates, and the trainee
// made one mistake, not three.
constexpr double kEpisodeMergeGapS = 0.05;

}  // namespace

struct Scorer::Impl {
  const LoadedScenario* scenario = nullptr;
  const ScenarioSpec* spec = nullptr;
  double period_s = 1e-3;
  std::vector<Frame> frames;  // per scene object
  std::vector<Zone> targets;
  std::vector<Zone> forbidden;
  bool nothing_to_touch = true;
  int smoothing_block = 10;  // ticks per block mean

  // Stream state.
  std::int64_t samples = 0;
  double first_time_s = 0.0;
  double last_time_s = 0.0;
  std::int64_t contact_ticks = 0;
  std::int64_t band_ticks = 0;
  int overshoot_count = 0;
  double peak_force_n = 0.0;
  double peak_apical_n = 0.0;
  Episode force_episode;
  Episode apical_episode;
  Episode deviation_episode;
  int forbidden_episodes = 0;
  // Path.
  double deviation_sq_sum = 0.0;
  std::int64_t deviation_ticks = 0;
  double max_deviation_m = 0.0;
  double reached_length_m = 0.0;
  bool working_length_reached = false;
  std::size_t working_length_event = kNoEvent;
  // Sites.
  std::vector<SiteResult> sites;
  std::vector<int> site_object;
  std::vector<std::size_t> site_event;
  int sites_probed = 0;
  int targets_reached = 0;
  // Completion and time.
  bool completed = false;
  double completion_time_s = 0.0;
  bool time_limit_passed = false;
  // Safety.
  std::uint32_t previous_safety = 0;
  std::array<std::size_t, haptics::kSafetyEventKinds> safety_event{};
  // Smoothness: block means at 100 Hz.
  Eigen::Vector3d block_sum = Eigen::Vector3d::Zero();
  int block_count = 0;
  std::int64_t blocks = 0;
  std::array<Eigen::Vector3d, 4> last_means{};  // last_means[3] newest
  double path_length_m = 0.0;
  // Movements (design note, "Smoothness"): the current one and the path-weighted sum of the LDLJ
  // of those that ended.
  bool in_move = false;
  std::int64_t move_start_block = 0;     // block index of the last rest block before it
  double move_peak_speed = 0.0;          // m/s
  double move_jerk_sq_sum = 0.0;         // sum |jerk|^2 (m^2/s^6)
  double move_path_m = 0.0;
  int move_rest_blocks = 0;              // rest blocks since the movement last moved
  std::int64_t move_end_block = 0;       // first rest block after it last moved
  std::array<double, kRestJerkBlocks> rest_jerk{};  // |jerk|^2 of the last rest blocks
  int rest_jerk_next = 0;
  double weighted_ldlj_sum = 0.0;        // sum over movements of path x LDLJ
  double ldlj_weight_sum = 0.0;          // sum of their paths (m)
  int movements = 0;

  std::array<std::int64_t, kHistogramBins> histogram{};
  double startup_window_s = 0.0;
  std::uint32_t previous_safety_bits = 0;
  Scorer::Startup startup;
  std::vector<ScoreEvent> events;

  int ObjectIndex(const std::string& name) const {
    if (name.empty()) return -1;
    const auto& objects = spec->scene.objects;
    for (std::size_t i = 0; i < objects.size(); ++i) {
      if (objects[i].name == name) return static_cast<int>(i);
    }
    return -2;
  }

  Eigen::Vector3d ToLocal(int object, const Eigen::Vector3d& x) const {
    return object < 0 ? x : frames[static_cast<std::size_t>(object)].ToLocal(x);
  }

  static bool InVolume(const ZoneSpec& z, const Eigen::Vector3d& x) {
    switch (z.shape) {
      case ZoneShape::kSphere:
        return (x - z.center_m).norm() <= z.radius_m;
      case ZoneShape::kBox:
        return (x.array() >= z.min_m.array()).all() && (x.array() <= z.max_m.array()).all();
      case ZoneShape::kTube:
        return Project(z.path_m, x).distance_m <= z.radius_m;
      case ZoneShape::kSurface:
        break;
    }
    return false;
  }

  // True when the sample has the rod in `zone` (file comment of scenario.h).
  bool InZone(const Zone& zone, const haptics::ServoSample& s) const {
    const ZoneSpec& z = *zone.spec;
    if (z.shape != ZoneShape::kSurface && z.probe == ZoneProbe::kTip) {
      return InVolume(z, ToLocal(zone.object, s.tip_position_m));
    }
    const int n = std::min(s.contacts, haptics::kMaxSampleContacts);
    for (int k = 0; k < n; ++k) {
      const haptics::SampleContact& c = s.contact[static_cast<std::size_t>(k)];
      if (!(c.normal_force_n > 0.0f) || static_cast<double>(c.normal_force_n) < z.min_force_n) {
        continue;
      }
      const Eigen::Vector3d local = ToLocal(zone.object, c.point_m.cast<double>());
      if (z.shape != ZoneShape::kSurface) {
        if (InVolume(z, local)) return true;
        continue;
      }
      if (c.object != zone.object) continue;
      if (zone.region >= 0) {
        const auto& labels = scenario->triangle_region;
        if (static_cast<std::size_t>(zone.object) >= labels.size()) continue;
        const std::vector<int>& l = labels[static_cast<std::size_t>(zone.object)];
        if (c.triangle < 0 || static_cast<std::size_t>(c.triangle) >= l.size() ||
            l[static_cast<std::size_t>(c.triangle)] != zone.region) {
          continue;
        }
      }
      if (z.has_clip && !((local.array() >= z.clip_min_m.array()).all() &&
                          (local.array() <= z.clip_max_m.array()).all())) {
        continue;
      }
      return true;
    }
    return false;
  }

  std::size_t Begin(EventKind kind, double t, double value, const std::string& detail) {
    ScoreEvent e;
    e.kind = kind;
    e.time_s = t;
    e.value = value;
    e.detail = detail;
    events.push_back(std::move(e));
    return events.size() - 1;
  }

  // Starts, continues or ends an episode; while active its duration covers this tick and its
  // value is the peak of `value`.
  void Track(Episode* ep, bool on, EventKind kind, double t, double value,
             const std::string& detail, int* count) {
    if (on && !ep->active) {
      ep->active = true;
      if (ep->event == kNoEvent || t - ep->last_on_s > kEpisodeMergeGapS) {
        ep->event = Begin(kind, t, value, detail);
        if (count != nullptr) ++*count;
      }
    }
    if (on) ep->last_on_s = t;
    if (!on) ep->active = false;
    if (ep->active) {
      ScoreEvent& e = events[ep->event];
      e.duration_s = t + period_s - e.time_s;
      e.value = std::max(e.value, value);
    }
  }

  void AddSmoothness(const Eigen::Vector3d& tip) {
    block_sum += tip;
    if (++block_count < smoothing_block) return;
    const Eigen::Vector3d mean = block_sum / static_cast<double>(smoothing_block);
    block_sum.setZero();
    block_count = 0;
    std::rotate(last_means.begin(), last_means.begin() + 1, last_means.end());
    last_means[3] = mean;
    ++blocks;
    const double h = static_cast<double>(smoothing_block) * period_s;
    const double step = blocks >= 2 ? (last_means[3] - last_means[2]).norm() : 0.0;
    path_length_m += step;
    if (blocks < 4) return;
    // Speed at the block of last_means[2] (central difference) and the jerk of the four means.
    const double speed = (last_means[3] - last_means[1]).norm() / (2.0 * h);
    const double jerk_sq =
        ((last_means[3] - 3.0 * last_means[2] + 3.0 * last_means[1] - last_means[0]) / (h * h * h))
            .squaredNorm();
    const std::int64_t block = blocks - 2;
    if (!in_move) {
      if (speed < kMoveSpeedMPerS) {
        rest_jerk[static_cast<std::size_t>(rest_jerk_next)] = jerk_sq;
        rest_jerk_next = (rest_jerk_next + 1) % kRestJerkBlocks;
        return;
      }
      // A movement starts: from the last rest block, with the jerk of the rest just before it
      // (a movement's onset jerk comes while its speed is still below the threshold).
      in_move = true;
      move_start_block = block - 1;
      move_peak_speed = 0.0;
      move_jerk_sq_sum = 0.0;
      for (double j : rest_jerk) move_jerk_sq_sum += j;
      rest_jerk.fill(0.0);
      move_path_m = 0.0;
      move_rest_blocks = 0;
    }
    move_jerk_sq_sum += jerk_sq;
    move_peak_speed = std::max(move_peak_speed, speed);
    move_path_m += step;
    if (speed >= kMoveSpeedMPerS) {
      move_rest_blocks = 0;
    } else if (move_rest_blocks++ == 0) {
      move_end_block = block;
    }
    if (move_rest_blocks >= kRestJerkBlocks) {
      EndMovement(move_end_block, h);
      in_move = false;
    }
  }

  // LDLJ of the movement from move_start_block to `end_block`, into the weighted sum.
  void EndMovement(std::int64_t end_block, double h) {
    double sum = 0.0, weight = 0.0;
    int count = 0;
    MovementLdlj(end_block, h, &sum, &weight, &count);
    weighted_ldlj_sum += sum;
    ldlj_weight_sum += weight;
    movements += count;
  }
  void MovementLdlj(std::int64_t end_block, double h, double* sum, double* weight, int* count) const {
    const double duration = static_cast<double>(end_block - move_start_block) * h;
    if (move_path_m < kMinMovementPathM || !(move_peak_speed > 0.0) || !(duration > 0.0)) return;
    const double dlj = duration * duration * duration / (move_peak_speed * move_peak_speed) * (move_jerk_sq_sum * h);
    if (!(dlj > 0.0)) return;
    *sum += move_path_m * -std::log(dlj);
    *weight += move_path_m;
    ++*count;
  }

  void Add(const haptics::ServoSample& s) {
    const double t = s.time_s;
    if (samples == 0) first_time_s = t;
    last_time_s = t;
    ++samples;
    const ForceSpec& fs = spec->force;
    const double force = s.force_n.norm();

    // Start-up: deadline misses and the fault episodes that begin in the window.
    if (t - first_time_s < startup_window_s) {
      const std::uint32_t bits = s.safety_events;
      if ((bits & haptics::kSafetyDeadlineMiss) != 0) ++startup.overrun_ticks;
      for (int b = 0; b < haptics::kSafetyEventKinds; ++b) {
        const std::uint32_t bit = 1u << b;
        if ((bit & haptics::kSafetyFaultMask) != 0 && (bits & bit) != 0 && (previous_safety_bits & bit) == 0)
          ++startup.fault_episodes[static_cast<std::size_t>(b)];
      }
    }
    previous_safety_bits = s.safety_events;

    // Period histogram.
    const std::int64_t bin =
        s.period_ns <= 0 ? 0 : std::min<std::int64_t>(kHistogramBins - 1, s.period_ns / static_cast<std::int64_t>(kHistogramBinUs * 1000.0));
    ++histogram[static_cast<std::size_t>(bin)];

    // Force band and overshoot.
    if (force >= fs.contact_threshold_n) {
      ++contact_ticks;
      if (force >= fs.band_min_n && force <= fs.band_max_n) ++band_ticks;
    }
    peak_force_n = std::max(peak_force_n, force);
    Track(&force_episode, force > fs.limit_n, EventKind::kForceViolation, t, force, "",
          &overshoot_count);

    // Targets: reached after dwell_s inside, continuously.
    for (Zone& z : targets) {
      if (z.reached) continue;
      if (!InZone(z, s)) {
        z.inside_since_s = std::numeric_limits<double>::quiet_NaN();
        continue;
      }
      if (std::isnan(z.inside_since_s)) z.inside_since_s = t;
      if (t - z.inside_since_s >= z.spec->dwell_s - kTimeEpsilonS) {
        z.reached = true;
        ++targets_reached;
        Begin(EventKind::kTargetReached, t, 0.0, z.spec->name);
      }
    }
    // Forbidden zones: episodes of being inside.
    for (Zone& z : forbidden) {
      Track(&z.contact, InZone(z, s), EventKind::kForbiddenContact, t, 0.0, z.spec->name,
            &forbidden_episodes);
    }

    // Probing sites.
    for (std::size_t i = 0; i < spec->sites.size(); ++i) {
      const ProbingSiteSpec& site = spec->sites[i];
      const Eigen::Vector3d v = ToLocal(site_object[i], s.tip_position_m) - site.entry_m;
      const double depth = v.dot(site.direction);
      const double lateral = (v - depth * site.direction).norm();
      if (lateral > site.capture_radius_m) continue;
      SiteResult& r = sites[i];
      if (depth > r.depth_m) {
        r.depth_m = depth;
        r.force_at_depth_n = force;
        r.force_in_band = force >= fs.band_min_n && force <= fs.band_max_n;
        if (site_event[i] != kNoEvent) events[site_event[i]].value = depth;
      }
      if (!r.probed && depth >= site.min_depth_m && force <= fs.limit_n) {
        r.probed = true;
        ++sites_probed;
        site_event[i] = Begin(EventKind::kSiteProbed, t, r.depth_m, site.name);
      }
    }

    // Path: deviation, reached length, apical force.
    if (spec->has_path) {
      const PathSpec& path = spec->path;
      const int object = ObjectIndex(path.object);
      const Projection p = Project(path.points_m, ToLocal(object, s.tip_position_m));
      const bool along = p.arc_length_m > 0.0;
      if (along) {
        deviation_sq_sum += p.distance_m * p.distance_m;
        ++deviation_ticks;
        max_deviation_m = std::max(max_deviation_m, p.distance_m);
      }
      Track(&deviation_episode, along && p.distance_m > path.deviation_limit_m,
            EventKind::kDeviation, t, p.distance_m, "", nullptr);
      if (p.distance_m <= kReachDeviationFactor * path.deviation_limit_m) {
        reached_length_m = std::max(reached_length_m, p.arc_length_m);
      }
      if (spec->type == ExerciseType::kCanal) {
        const Eigen::Vector3d f_local =
            object < 0 ? s.force_n : frames[static_cast<std::size_t>(object)].DirectionToLocal(s.force_n);
        const double apical = std::max(0.0, -f_local.dot(p.tangent));
        peak_apical_n = std::max(peak_apical_n, apical);
        Track(&apical_episode, fs.apical_limit_n > 0.0 && apical > fs.apical_limit_n,
              EventKind::kApicalViolation, t, apical, "", &overshoot_count);
        if (!working_length_reached &&
            reached_length_m >= path.working_length_m - path.working_length_tolerance_m) {
          working_length_reached = true;
          working_length_event = Begin(EventKind::kWorkingLength, t, reached_length_m, "");
        }
        if (working_length_event != kNoEvent) {
          events[working_length_event].value = reached_length_m;
        }
      }
    }

    // Safety events: one episode per rising edge of each bit.
    const std::uint32_t bits = s.safety_events;
    for (int b = 0; b < haptics::kSafetyEventKinds; ++b) {
      const std::uint32_t bit = 1u << b;
      if ((bits & bit) == 0) continue;
      std::size_t& index = safety_event[static_cast<std::size_t>(b)];
      if ((previous_safety & bit) == 0) {
        index = Begin(EventKind::kSafetyEvent, t, 0.0,
                      haptics::SafetyEventName(static_cast<haptics::SafetyEvent>(bit)));
      }
      events[index].duration_s = t + period_s - events[index].time_s;
    }
    previous_safety = bits;

    // Completion and the time limit.
    if (!completed) {
      bool all = false;
      switch (spec->type) {
        case ExerciseType::kExploration:
        case ExerciseType::kNavigation:
          all = !targets.empty() && targets_reached == static_cast<int>(targets.size());
          break;
        case ExerciseType::kProbing:
          all = !sites.empty() && sites_probed == static_cast<int>(sites.size());
          break;
        case ExerciseType::kCanal:
          all = working_length_reached;
          break;
      }
      if (all) {
        completed = true;
        completion_time_s = t;
      }
    }
    if (!time_limit_passed && t >= spec->time.limit_s) {
      time_limit_passed = true;
      Begin(EventKind::kTimeLimit, t, spec->time.limit_s, "");
    }

    AddSmoothness(s.tip_position_m);
  }

  ScoreBreakdown Score() const {
    ScoreBreakdown b;
    const ScenarioSpec& sp = *spec;
    // Coverage and the measurements behind it.
    switch (sp.type) {
      case ExerciseType::kExploration:
      case ExerciseType::kNavigation:
        b.targets_total = static_cast<int>(targets.size());
        b.targets_reached = targets_reached;
        for (const Zone& z : targets) {
          if (!z.reached) b.targets_missed.push_back(z.spec->name);
        }
        b.coverage = b.targets_total > 0 ? static_cast<double>(b.targets_reached) / b.targets_total
                                         : 0.0;
        break;
      case ExerciseType::kProbing:
        b.targets_total = static_cast<int>(sites.size());
        b.targets_reached = sites_probed;
        for (const SiteResult& r : sites) {
          if (!r.probed) b.targets_missed.push_back(r.name);
        }
        b.coverage = b.targets_total > 0 ? static_cast<double>(sites_probed) / b.targets_total
                                         : 0.0;
        break;
      case ExerciseType::kCanal:
        b.targets_total = 1;
        b.targets_reached = working_length_reached ? 1 : 0;
        if (!working_length_reached) b.targets_missed.push_back("working length");
        b.coverage = std::min(1.0, reached_length_m / sp.path.working_length_m);
        break;
    }
    b.sites = sites;
    b.reached_length_m = reached_length_m;
    // Force band.
    b.time_in_contact_s = static_cast<double>(contact_ticks) * period_s;
    b.time_in_band_s = static_cast<double>(band_ticks) * period_s;
    b.force_band = contact_ticks > 0
                       ? static_cast<double>(band_ticks) / static_cast<double>(contact_ticks)
                       : (nothing_to_touch ? 1.0 : 0.0);
    // Overshoot: count x the worse relative excess of the peak over its limit.
    b.overshoot_count = overshoot_count;
    b.peak_force_n = peak_force_n;
    b.peak_apical_force_n = peak_apical_n;
    double excess = (peak_force_n - sp.force.limit_n) / sp.force.limit_n;
    if (sp.type == ExerciseType::kCanal && sp.force.apical_limit_n > 0.0) {
      excess = std::max(excess, (peak_apical_n - sp.force.apical_limit_n) / sp.force.apical_limit_n);
    }
    b.overshoot = 1.0 / (1.0 + overshoot_count) * std::clamp(1.0 - excess, 0.0, 1.0);
    // Forbidden.
    b.forbidden_contacts = forbidden_episodes;
    b.forbidden = 1.0 / (1.0 + forbidden_episodes);
    // Time.
    b.completed = completed;
    b.completion_time_s = completed ? completion_time_s : (samples > 0 ? last_time_s : 0.0);
    if (completed) {
      const double ct = completion_time_s;
      b.time = ct <= sp.time.target_s ? 1.0
               : ct >= sp.time.limit_s
                   ? 0.0
                   : (sp.time.limit_s - ct) / (sp.time.limit_s - sp.time.target_s);
    }
    // Path.
    if (sp.has_path) {
      b.rms_deviation_m =
          deviation_ticks > 0 ? std::sqrt(deviation_sq_sum / static_cast<double>(deviation_ticks))
                              : 0.0;
      b.max_deviation_m = max_deviation_m;
      b.path = std::clamp(1.0 - b.rms_deviation_m / sp.path.deviation_limit_m, 0.0, 1.0);
    }
    // Smoothness.
    b.path_length_m = path_length_m;
    double ldlj_sum = weighted_ldlj_sum, ldlj_weight = ldlj_weight_sum;
    int moves = movements;
    if (in_move) {  // the run ended while moving: that movement counts up to here
      MovementLdlj(move_rest_blocks > 0 ? move_end_block : blocks - 2,
                   static_cast<double>(smoothing_block) * period_s, &ldlj_sum, &ldlj_weight, &moves);
    }
    b.movements = moves;
    if (moves > 0 && ldlj_weight > 0.0) {
      b.log_dimensionless_jerk = ldlj_sum / ldlj_weight;
      b.smoothness = std::clamp((b.log_dimensionless_jerk - sp.smoothness_poor) /
                                    (sp.smoothness_good - sp.smoothness_poor),
                                0.0, 1.0);
    } else {
      // No movement: nothing to call smooth.
      b.log_dimensionless_jerk = sp.smoothness_poor;
      b.smoothness = 0.0;
    }
    // Total: weighted mean of the components that apply.
    const ScoringWeights& w = sp.weights;
    const double path_weight = sp.has_path ? w.path : 0.0;
    const double sum_w = w.coverage + w.force_band + w.overshoot + w.forbidden + w.time +
                         path_weight + w.smoothness;
    if (sum_w > 0.0) {
      b.total = 100.0 *
                (w.coverage * b.coverage + w.force_band * b.force_band +
                 w.overshoot * b.overshoot + w.forbidden * b.forbidden + w.time * b.time +
                 path_weight * b.path + w.smoothness * b.smoothness) /
                sum_w;
    }
    return b;
  }
};

const char* EventKindName(EventKind kind) {
  switch (kind) {
    case EventKind::kTargetReached:
      return "target_reached";
    case EventKind::kSiteProbed:
      return "site_probed";
    case EventKind::kWorkingLength:
      return "working_length";
    case EventKind::kForceViolation:
      return "force_violation";
    case EventKind::kApicalViolation:
      return "apical_violation";
    case EventKind::kForbiddenContact:
      return "forbidden_contact";
    case EventKind::kDeviation:
      return "deviation";
    case EventKind::kSafetyEvent:
      return "safety_event";
    case EventKind::kTimeLimit:
      return "time_limit";
  }
  return "unknown";
}

Scorer::Scorer() : impl_(std::make_unique<Impl>()) {}
Scorer::~Scorer() = default;

Status Scorer::Create(const LoadedScenario& scenario, std::unique_ptr<Scorer>* out) {
  if (out == nullptr) return Status::Error("Scorer::Create: out must not be null");
  const ScenarioSpec& spec = scenario.spec;
  const std::string where = spec.source + ": scoring: ";
  const double rate = spec.scene.servo_rate_hz;
  if (!(rate > 0.0) || !std::isfinite(rate)) {
    return Status::Error(where + "the scene's servo rate must be > 0 (got " + std::to_string(rate) + ")");
  }
  if (spec.type == ExerciseType::kCanal && !(spec.has_path && spec.path.working_length_m > 0.0)) {
    return Status::Error(where + "a canal exercise needs a path with a working length > 0");
  }
  if (spec.has_path && spec.path.points_m.size() < 2) {
    return Status::Error(where + "path.points must hold >= 2 points");
  }
  std::unique_ptr<Scorer> scorer(new Scorer());
  Impl& im = *scorer->impl_;
  im.scenario = &scenario;
  im.spec = &scenario.spec;
  im.period_s = 1.0 / rate;
  im.smoothing_block = std::max(1, static_cast<int>(std::lround(rate / kSmoothingRateHz)));
  im.safety_event.fill(kNoEvent);
  for (const haptics::SceneObjectSpec& o : spec.scene.objects) {
    Frame f;
    f.rt = o.pose.rotation.transpose();
    f.p = o.pose.position_m;
    im.frames.push_back(f);
  }
  if (spec.has_path && im.ObjectIndex(spec.path.object) == -2) {
    return Status::Error(where + "path.object \"" + spec.path.object + "\" is not a scene object");
  }
  // Zones with their objects and regions.
  struct List {
    const char* key;
    const std::vector<ZoneSpec>* specs;
    std::vector<Zone>* zones;
  };
  for (const List& list : {List{"targets", &spec.targets, &im.targets},
                           List{"forbidden", &spec.forbidden, &im.forbidden}}) {
    for (std::size_t i = 0; i < list.specs->size(); ++i) {
      const ZoneSpec& zs = (*list.specs)[i];
      const std::string field = std::string(list.key) + "[" + std::to_string(i) + "] (\"" +
                                zs.name + "\")";
      Zone z;
      z.spec = &zs;
      z.object = im.ObjectIndex(zs.object);
      if (z.object == -2 || (zs.shape == ZoneShape::kSurface && z.object < 0)) {
        return Status::Error(where + field + ": object \"" + zs.object +
                             "\" is not a scene object");
      }
      if (zs.shape == ZoneShape::kSurface && !zs.region.empty()) {
        const auto& names_all = scenario.region_names;
        const std::vector<std::string> none;
        const std::vector<std::string>& names =
            static_cast<std::size_t>(z.object) < names_all.size()
                ? names_all[static_cast<std::size_t>(z.object)]
                : none;
        const auto it = std::find(names.begin(), names.end(), zs.region);
        if (it == names.end()) {
          return Status::Error(where + field + ": region \"" + zs.region +
                               "\" is not a region of object \"" + zs.object + "\"");
        }
        z.region = static_cast<int>(it - names.begin());
      }
      if (list.zones == &im.targets &&
          (zs.shape == ZoneShape::kSurface || zs.probe == ZoneProbe::kContact)) {
        im.nothing_to_touch = false;
      }
      list.zones->push_back(z);
    }
  }
  for (const ProbingSiteSpec& site : spec.sites) {
    const int object = im.ObjectIndex(site.object);
    if (object == -2) {
      return Status::Error(where + "site \"" + site.name + "\": object \"" + site.object +
                           "\" is not a scene object");
    }
    SiteResult r;
    r.name = site.name;
    im.sites.push_back(r);
    im.site_object.push_back(object);
    im.site_event.push_back(kNoEvent);
    im.nothing_to_touch = false;
  }
  *out = std::move(scorer);
  return Status::Ok();
}

void Scorer::Add(const haptics::ServoSample& sample) { impl_->Add(sample); }

bool Scorer::done() const { return impl_->completed || impl_->time_limit_passed; }

ScoreBreakdown Scorer::Score() const { return impl_->Score(); }

const std::vector<ScoreEvent>& Scorer::events() const { return impl_->events; }

std::vector<std::int64_t> Scorer::period_histogram() const {
  return std::vector<std::int64_t>(impl_->histogram.begin(), impl_->histogram.end());
}

void Scorer::SetStartupWindow(double seconds) { impl_->startup_window_s = std::max(0.0, seconds); }

const Scorer::Startup& Scorer::startup() const { return impl_->startup; }

QualityStamp MakeQualityStamp(const LoadedScenario& scenario, haptics::DeviceKind device,
                              bool realtime, double rate_hz, const haptics::ServoStats& stats,
                              const haptics::SafetyReport& safety,
                              const std::vector<std::int64_t>& period_histogram,
                              const std::string& pliant_version, const Scorer::Startup& startup) {
  QualityStamp q;
  q.pliant_version = pliant_version;
  q.scenario_hash = scenario.spec.content_hash;
  q.device = haptics::DeviceKindName(device);
  q.realtime = realtime;
  q.rate_hz = rate_hz;
  q.ticks = stats.ticks;
  q.overruns = stats.total.overruns;
  q.samples_dropped = static_cast<std::int64_t>(stats.samples_dropped);
  q.period_histogram = period_histogram;
  q.period_bin_us = kHistogramBinUs;
  std::int64_t faults = 0;
  std::string fault_kinds;
  for (int b = 0; b < haptics::kSafetyEventKinds; ++b) {
    const std::int64_t n = safety.episode_count[static_cast<std::size_t>(b)];
    q.safety_events += n;
    const std::uint32_t bit = 1u << b;
    if ((bit & haptics::kSafetyFaultMask) == 0 || n <= 0) continue;
    // Episodes that began in the start-up window are counted apart (QualityStamp).
    const std::int64_t at_start = std::min(n, startup.fault_episodes[static_cast<std::size_t>(b)]);
    q.startup_faults += at_start;
    const std::int64_t counted = n - at_start;
    if (counted <= 0) continue;
    faults += counted;
    q.safety_faults.emplace_back(haptics::SafetyEventName(static_cast<haptics::SafetyEvent>(bit)), counted);
    fault_kinds += std::string(fault_kinds.empty() ? "" : ", ") +
                   haptics::SafetyEventName(static_cast<haptics::SafetyEvent>(bit)) + " " + std::to_string(counted);
  }
  q.startup_overruns = std::min(q.overruns, startup.overrun_ticks);
  const std::int64_t overruns = q.overruns - q.startup_overruns;
  if (overruns > 0) q.reasons.push_back(std::to_string(overruns) + " overruns");
  if (q.samples_dropped > 0) {
    q.reasons.push_back(std::to_string(q.samples_dropped) + " samples dropped");
  }
  if (faults > 0) {
    q.reasons.push_back(std::to_string(faults) + " safety faults (" + fault_kinds + ")");
  }
  q.trustworthy = q.reasons.empty();
  return q;
}

std::string BreakdownToJson(const ScoreBreakdown& b) {
  Json sites = Json::array();
  for (const SiteResult& s : b.sites) {
    sites.push_back({{"name", s.name},
                     {"probed", s.probed},
                     {"depth_m", s.depth_m},
                     {"force_at_depth_n", s.force_at_depth_n},
                     {"force_in_band", s.force_in_band}});
  }
  const Json j = {
      {"total", b.total},
      {"components",
       {{"coverage", b.coverage},
        {"force_band", b.force_band},
        {"overshoot", b.overshoot},
        {"forbidden", b.forbidden},
        {"time", b.time},
        {"path", b.path},
        {"smoothness", b.smoothness}}},
      {"targets_total", b.targets_total},
      {"targets_reached", b.targets_reached},
      {"targets_missed", b.targets_missed},
      {"time_in_band_s", b.time_in_band_s},
      {"time_in_contact_s", b.time_in_contact_s},
      {"overshoot_count", b.overshoot_count},
      {"peak_force_n", b.peak_force_n},
      {"peak_apical_force_n", b.peak_apical_force_n},
      {"forbidden_contacts", b.forbidden_contacts},
      {"completed", b.completed},
      {"completion_time_s", b.completion_time_s},
      {"path_length_m", b.path_length_m},
      {"rms_deviation_m", b.rms_deviation_m},
      {"max_deviation_m", b.max_deviation_m},
      {"reached_length_m", b.reached_length_m},
      {"log_dimensionless_jerk", b.log_dimensionless_jerk},
      {"movements", b.movements},
      {"sites", sites}};
  return j.dump();
}

std::string QualityStampToJson(const QualityStamp& q) {
  Json faults = Json::object();
  for (const auto& [kind, n] : q.safety_faults) faults[kind] = n;
  const Json j = {{"pliant_version", q.pliant_version},
                  {"scenario_hash", q.scenario_hash},
                  {"device", q.device},
                  {"realtime", q.realtime},
                  {"rate_hz", q.rate_hz},
                  {"ticks", q.ticks},
                  {"overruns", q.overruns},
                  {"safety_events", q.safety_events},
                  {"safety_faults", faults},
                  {"startup_overruns", q.startup_overruns},
                  {"startup_faults", q.startup_faults},
                  {"samples_dropped", q.samples_dropped},
                  {"period_histogram", q.period_histogram},
                  {"period_bin_us", q.period_bin_us},
                  {"trustworthy", q.trustworthy},
                  {"reasons", q.reasons}};
  return j.dump();
}

}  // namespace pliant::curriculum
