// Speed against accuracy against a converged reference (tune.h): the reference's convergence by
// doubling, every option replaying its poses, the Pareto front, the choice, and the scene file
// rewritten with it.

#include "tune.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "pliant/core/rod_model.h"
#include "pliant/haptics/safety.h"
#include "pliant/haptics/scene_run.h"

namespace pliant::app {
namespace {

namespace fs = std::filesystem;
using core::Status;
using haptics::LoadedScene;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kContactsPerElement = 8;
constexpr double kPi = 3.14159265358979323846;

std::int64_t Median(std::vector<std::int64_t> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// The scene's run options with the option's knobs; everything else as the scene says. Virtual
// time, no budget governor: the run must not depend on this machine's speed.
haptics::SceneRunOptions OptionRun(const LoadedScene& scene, const TuneOption& o) {
  haptics::SceneRunOptions run = haptics::DefaultRunOptions(scene.spec);
  run.realtime = false;
  run.client.adaptive_budget = false;
  ApplyOption(o, &run.client.simulation);
  // Contact capacity (not physics): at least kContactsPerElement per element, so a fine
  // reference level is not cut off (canal_niti at 800 elements with the scene's 256 made no
  // contact at all, with 4096 up to 107 contacts on 1403 ticks). Options up to 32 elements keep
  // the scene's 256.
  run.client.simulation.max_contacts =
      std::max(run.client.simulation.max_contacts, kContactsPerElement * o.elements);
  return run;
}

// The physical bound, tick by tick: the most contacts so far times the per-contact bound.
struct BoundCheck {
  double per_contact_n = 0.0;
  int max_contacts = 0;
  double max_ratio = 0.0;
  std::int64_t first_violation = -1;
  double first_force_n = 0.0;
  double first_bound_n = 0.0;
  // Records tick `tick` with `contacts` and force `f`; false when |F| is out of the bound.
  bool Add(std::int64_t tick, int contacts, double f) {
    max_contacts = std::max(max_contacts, contacts);
    const double bound = max_contacts * per_contact_n + kBoundRoundOffN;
    const double ratio = std::isfinite(f) ? f / bound : kInf;
    max_ratio = std::max(max_ratio, ratio);
    if (ratio <= 1.0) return true;
    if (first_violation < 0) {
      first_violation = tick;
      first_force_n = f;
      first_bound_n = bound;
    }
    return false;
  }
};

// One scripted run of the reference model: poses, forces, contacts, the bound kept.
struct LevelRun {
  std::vector<haptics::TimedPose> poses;
  std::vector<Eigen::Vector3d> forces;
  std::int64_t contact_ticks = 0;
  double rms_force_n = 0.0;
  double peak_force_n = 0.0;
  std::string error;  // failed or diverged
};

std::string Num(double v) {
  std::ostringstream s;
  s.precision(4);
  s << v;
  return s.str();
}

LevelRun RunLevel(const LoadedScene& scene, const haptics::StylusScript& script, const TuneOption& o,
                  std::int64_t max_ticks, double per_contact_n) {
  LevelRun level;
  haptics::SceneRunOptions run = OptionRun(scene, o);
  run.device = haptics::DeviceKind::kScripted;
  run.max_ticks = max_ticks;
  BoundCheck bound{per_contact_n};
  double sum_sq = 0.0;
  std::int64_t faults = 0, first_fault = -1;
  run.consumer = [&](const haptics::ServoSample& x) {
    if ((x.safety_events & haptics::kSafetyImplausibleForce) != 0) {
      if (first_fault < 0) first_fault = x.tick;
      ++faults;
    }
    haptics::TimedPose p;
    p.time_s = x.time_s;
    p.pose = x.pose;
    level.poses.push_back(p);
    level.forces.push_back(x.client_force_n);
    const double f = x.client_force_n.norm();
    bound.Add(x.tick, x.contacts, f);
    if (std::isfinite(f)) {
      sum_sq += f * f;
      level.peak_force_n = std::max(level.peak_force_n, f);
    }
    if (x.contacts > 0) ++level.contact_ticks;
  };
  haptics::SceneRunResult r;
  if (Status s = haptics::RunScene(scene, script, run, &r); !s.ok()) {
    level.error = s.message();
    return level;
  }
  if (level.poses.empty()) {
    level.error = "the run produced no ticks";
    return level;
  }
  level.rms_force_n = std::sqrt(sum_sq / static_cast<double>(level.poses.size()));
  if (bound.first_violation >= 0) {
    level.error = "diverged: |F| = " + Num(bound.first_force_n) + " N at tick " +
                  std::to_string(bound.first_violation) + ", above the physical bound " +
                  Num(bound.first_bound_n) + " N";
  } else if (faults > 0) {
    // The tool's guard fired (implausible_force: the solver could not bring the state back; the
    // force is zeroed, held and ramped): not a force the model computed, so not a reference.
    level.error = "guard fault (implausible_force) from tick " + std::to_string(first_fault) + " (" +
                  std::to_string(faults) + " ticks flagged)";
  }
  return level;
}

// An option replaying recorded poses, compared tick by tick with recorded forces.
struct ReplayStats {
  std::int64_t ticks = 0;
  std::int64_t p50_ns = 0, p99_ns = 0;
  double rms_error_n = 0.0, max_error_n = 0.0, peak_force_n = 0.0;
  bool finite = true;
  BoundCheck bound;
  std::string error;
};

ReplayStats Replay(const LoadedScene& scene, const haptics::StylusScript& script, const TuneOption& o,
                   const std::vector<haptics::TimedPose>& poses,
                   const std::vector<Eigen::Vector3d>& forces, double per_contact_n) {
  ReplayStats st;
  st.bound.per_contact_n = per_contact_n;
  haptics::SceneRunOptions run = OptionRun(scene, o);
  run.device = haptics::DeviceKind::kReplay;
  run.replay = poses;
  run.replay_interpolation = haptics::ReplayInterpolation::kHold;
  run.max_ticks = static_cast<std::int64_t>(poses.size());
  double sum_sq = 0.0;
  run.consumer = [&](const haptics::ServoSample& x) {
    const std::size_t i = static_cast<std::size_t>(st.ticks++);
    const double f = x.client_force_n.norm();
    if (!std::isfinite(f)) st.finite = false;
    else st.peak_force_n = std::max(st.peak_force_n, f);
    st.bound.Add(x.tick, x.contacts, f);
    if (i < forces.size()) {
      const double e = (x.client_force_n - forces[i]).norm();
      if (std::isfinite(e)) {
        st.max_error_n = std::max(st.max_error_n, e);
        sum_sq += e * e;
      } else {
        st.max_error_n = kInf;
        sum_sq = kInf;
      }
    }
  };
  haptics::SceneRunResult rr;
  if (Status s = haptics::RunScene(scene, script, run, &rr); !s.ok()) {
    st.error = s.message();
    return st;
  }
  if (st.ticks != static_cast<std::int64_t>(forces.size())) {
    st.error = "the replay ran " + std::to_string(st.ticks) + " ticks of " + std::to_string(forces.size());
    return st;
  }
  st.rms_error_n = st.ticks > 0 ? std::sqrt(sum_sq / static_cast<double>(st.ticks)) : 0.0;
  const haptics::DurationPercentiles d = rr.summary.tick_cost();
  st.p50_ns = d.p50_ns;
  st.p99_ns = d.p99_ns;
  return st;
}

// `scene` without friction (mu_static = mu_dynamic = 0 on every object), sharing its collision
// bodies (the view's objects point into `scene`'s bodies, so `scene` must outlive it). True when
// `scene` had friction on some object.
bool FrictionlessView(const LoadedScene& scene, LoadedScene* view) {
  view->spec = scene.spec;
  view->objects = scene.objects;
  view->triangles = scene.triangles;
  bool had = false;
  for (core::CollisionObject& o : view->objects) {
    had = had || o.material.mu_static != 0.0 || o.material.mu_dynamic != 0.0;
    o.material.mu_static = o.material.mu_dynamic = 0.0;
  }
  for (haptics::SceneObjectSpec& o : view->spec.objects) {
    o.material.mu_static = o.material.mu_dynamic = 0.0;
  }
  return had;
}

// The change between two levels (tune.h, step 1): `rs` the coarser model on `level`'s poses.
void LevelChange(const ReplayStats& rs, const LevelRun& level, double* rms_change, double* peak_change,
                 double* change) {
  if (!rs.error.empty() || !rs.finite) {
    *rms_change = *peak_change = *change = kInf;
    return;
  }
  *rms_change = level.rms_force_n > 0.0 ? rs.rms_error_n / level.rms_force_n : kInf;
  *peak_change = level.peak_force_n > 0.0 ? std::abs(rs.peak_force_n - level.peak_force_n) / level.peak_force_n : kInf;
  *change = std::max(*rms_change, *peak_change);
}

// The next element count after n: doubled, capped, the largest that compiles.
int NextElements(const core::RodDef& rod, int n) {
  int m = std::min(2 * n, kMaxReferenceElements);
  for (; m > n; --m) {
    core::RodDef d = rod;
    d.elements = m;
    core::RodModel model;
    if (core::CompileRod(d, &model).ok()) return m;
  }
  return n;
}

TuneOption ReferenceOptionAt(int elements) {
  TuneOption o;
  o.elements = elements;
  o.model = core::ToolModelKind::kCorotational;
  o.collide_every = 1;
  o.refactor_every = 1;
  o.newton_iterations = kReferenceNewtonIterations;
  return o;
}

// ---- JSON layout of the scene files --------------------------------------------------------------

using OJson = nlohmann::ordered_json;

bool HoldsObject(const OJson& j) {
  if (j.is_object()) return true;
  if (!j.is_array()) return false;
  for (const OJson& e : j) {
    if (HoldsObject(e)) return true;
  }
  return false;
}

// Objects two-space indented, one key a line; arrays without objects on one line, ", " between
// elements (as the shipped scenes are written); scalars as nlohmann prints them (shortest
// round-trip numbers, UTF-8 strings).
void Print(const OJson& j, int indent, std::string* out) {
  const std::string pad(static_cast<std::size_t>(indent) + 2, ' ');
  if (j.is_object()) {
    if (j.empty()) {
      *out += "{}";
      return;
    }
    *out += "{\n";
    std::size_t k = 0;
    for (auto it = j.begin(); it != j.end(); ++it, ++k) {
      *out += pad + OJson(it.key()).dump() + ": ";
      Print(it.value(), indent + 2, out);
      *out += k + 1 < j.size() ? ",\n" : "\n";
    }
    *out += std::string(static_cast<std::size_t>(indent), ' ') + "}";
  } else if (j.is_array()) {
    if (j.empty()) {
      *out += "[]";
      return;
    }
    if (HoldsObject(j)) {
      *out += "[\n";
      for (std::size_t k = 0; k < j.size(); ++k) {
        *out += pad;
        Print(j[k], indent + 2, out);
        *out += k + 1 < j.size() ? ",\n" : "\n";
      }
      *out += std::string(static_cast<std::size_t>(indent), ' ') + "]";
    } else {
      *out += "[";
      for (std::size_t k = 0; k < j.size(); ++k) {
        if (k > 0) *out += ", ";
        Print(j[k], indent, out);
      }
      *out += "]";
    }
  } else {
    *out += j.dump();
  }
}

// `v` to 4 significant digits (a stored measurement, not a computation).
double Significant4(double v) {
  if (!std::isfinite(v) || v == 0.0) return v;
  const double scale = std::pow(10.0, 3 - static_cast<int>(std::floor(std::log10(std::abs(v)))));
  return std::round(v * scale) / scale;
}

}  // namespace

// ---- Options ----------------------------------------------------------------------------------

TuneOption Normalized(TuneOption o) {
  if (o.model == core::ToolModelKind::kLinear) {
    o.refactor_every = 1;
    o.newton_iterations = core::ToolStepDef().newton_iterations;
  }
  return o;
}

std::string TuneOptionText(const TuneOption& o) {
  std::string s = std::string(core::ToolModelKindName(o.model)) + " " + std::to_string(o.elements) +
                  " el, collide " + std::to_string(o.collide_every);
  if (o.model == core::ToolModelKind::kCorotational) {
    s += ", refactor " + std::to_string(o.refactor_every) + ", newton " + std::to_string(o.newton_iterations);
  }
  if (o.collision == core::CollisionMethod::kDistanceField) s += ", distance field";
  return s;
}

TuneOption SceneOption(const haptics::SceneSpec& spec) {
  TuneOption o;
  const core::ToolStepDef& d = spec.simulation;
  o.model = d.model;
  o.elements = d.elements > 0 ? d.elements : spec.instrument.rod.elements;
  o.collide_every = d.collide_every;
  o.refactor_every = d.refactor_every;
  o.newton_iterations = d.newton_iterations;
  o.collision = d.collision;
  return Normalized(o);
}

void ApplyOption(const TuneOption& o, core::ToolStepDef* def) {
  def->model = o.model;
  def->elements = o.elements;
  def->collide_every = o.collide_every;
  def->refactor_every = o.model == core::ToolModelKind::kCorotational ? o.refactor_every : 1;
  if (o.model == core::ToolModelKind::kCorotational) def->newton_iterations = o.newton_iterations;
  def->collision = o.collision;
}

int MinimumElements(const core::RodDef& rod) {
  for (int e = 1; e <= core::kMaxRodElements; ++e) {
    core::RodDef d = rod;
    d.elements = e;
    core::RodModel model;
    if (core::CompileRod(d, &model).ok()) return e;
  }
  return 0;
}

std::vector<TuneOption> StandardTuneOptions(int min_elements) {
  std::vector<int> counts;
  for (const int e : {std::max(1, min_elements), 10, 20, 40}) {
    if (e >= min_elements && std::find(counts.begin(), counts.end(), e) == counts.end()) counts.push_back(e);
  }
  std::sort(counts.begin(), counts.end());
  std::vector<TuneOption> options;
  for (const int e : counts) {
    for (const int c : {1, 2, 4}) options.push_back(Normalized({e, core::ToolModelKind::kLinear, 1, c, 2}));
    for (const int c : {1, 2, 4})
      for (const int r : {1, 5, 20})
        for (const int n : {1, 2, 3}) options.push_back({e, core::ToolModelKind::kCorotational, r, c, n});
    constexpr core::CollisionMethod kField = core::CollisionMethod::kDistanceField;
    options.push_back(Normalized({e, core::ToolModelKind::kLinear, 1, 1, 2, kField}));
    options.push_back({e, core::ToolModelKind::kCorotational, 1, 1, 2, kField});
  }
  return options;
}

// ---- The physical bound -----------------------------------------------------------------------

ContactForceBound ContactBound(const LoadedScene& scene) {
  ContactForceBound b;
  // d_max = L + D/2: the rod's rest arc length and its largest section diameter.
  const core::RodDef& rod = scene.spec.instrument.rod;
  const core::SectionDef& sec = rod.section;
  b.diameter_m = sec.kind == core::SectionDef::Kind::kCircle
                     ? 2.0 * std::max(sec.radius_base_m, sec.radius_tip_m)
                     : 2.0 * std::sqrt(std::max(0.0, sec.area_m2) / kPi);
  core::RodModel model;
  if (core::CompileRod(rod, &model).ok()) b.rod_length_m = model.length_m;
  b.depth_m = b.rod_length_m + 0.5 * b.diameter_m;
  const double rate = scene.spec.servo_rate_hz;
  b.speed_m_per_s = b.depth_m * rate;
  // The largest per-contact force over the objects, materials as rendered (SceneClient's limit).
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const core::ContactMaterial& m = scene.objects[i].material;
    const haptics::PassiveMaterial p =
        haptics::LimitToPassive(scene.spec.device.limits, rate, m.stiffness_n_per_m, m.damping_n_s_per_m);
    const double f = std::sqrt(1.0 + m.mu_static * m.mu_static) *
                     (p.stiffness_n_per_m * b.depth_m + p.damping_n_s_per_m * b.speed_m_per_s);
    if (f > b.per_contact_n || b.object.empty()) {
      b.per_contact_n = f;
      b.object = i < scene.spec.objects.size() ? scene.spec.objects[i].name : std::to_string(i);
      b.stiffness_n_per_m = p.stiffness_n_per_m;
      b.damping_n_s_per_m = p.damping_n_s_per_m;
      b.mu_static = m.mu_static;
    }
  }
  return b;
}

double PhysicalForceBound(const LoadedScene& scene, int contacts) {
  return std::max(0, contacts) * ContactBound(scene).per_contact_n + kBoundRoundOffN;
}

// ---- The reference ----------------------------------------------------------------------------

Status ComputeReference(const LoadedScene& scene, const TuneSettings& settings, Reference* out,
                        const std::function<void(double)>& progress, const std::atomic<bool>* cancel) {
  try {
    const std::string where = scene.spec.source + ": reference: ";
    if (settings.script == nullptr) return Status::Error(where + "no stylus script");
    if (!(settings.tolerance > 0.0)) return Status::Error(where + "the tolerance must be > 0");
    const core::RodDef& rod = scene.spec.instrument.rod;
    if (rod.torsion == core::TorsionMode::kOff) {
      return Status::Error(where + "the instrument's rod has \"torsion\": false; the co-rotational "
                                   "reference needs torsion");
    }
    const int min_e = MinimumElements(rod);
    if (min_e == 0) return Status::Error(where + "the instrument's rod does not compile");
    const double per_contact = ContactBound(scene).per_contact_n;
    const double rod_length_m = ContactBound(scene).rod_length_m;
    const double patch_m = scene.spec.simulation.contact_patch_m;
    Reference ref;
    // The doubling runs without friction (file comment in tune.h: the path-dependent part of
    // Coulomb friction does not converge tick by tick in the element count); the reference is
    // then the scene with its friction at the converged count.
    LoadedScene frictionless;
    ref.frictionless_sequence = FrictionlessView(scene, &frictionless);
    const LoadedScene& seq_scene = ref.frictionless_sequence ? frictionless : scene;
    int prev_prev_elements = 0;
    int n = std::max(min_e, std::min(SceneOption(scene.spec).elements, kMaxReferenceElements));
    LevelRun prev;
    int prev_elements = 0;
    // Levels to expect (for the progress): from n doubling to the cap.
    int expected = 1;
    for (int m = n; m < kMaxReferenceElements; m *= 2) ++expected;
    int done = 0;
    for (;;) {
      if (cancel != nullptr && cancel->load()) return Status::Error(where + "cancelled");
      // 1. The script on the scripted device at n elements.
      LevelRun level = RunLevel(seq_scene, *settings.script, ReferenceOptionAt(n), settings.max_ticks, per_contact);
      ReferenceLevel row;
      row.elements = n;
      row.ticks = static_cast<std::int64_t>(level.poses.size());
      row.rms_force_n = level.rms_force_n;
      row.peak_force_n = level.peak_force_n;
      row.contact_ticks = level.contact_ticks;
      row.error = level.error;
      if (!level.error.empty()) {
        ref.sequence.push_back(row);
        if (prev_elements == 0) {
          *out = std::move(ref);  // the sequence, for the report
          return Status::Error(where + "co-rotational, " + std::to_string(n) + " elements: " + level.error);
        }
        ref.note = "the run at " + std::to_string(n) + " elements failed (" + level.error +
                   "): the reference is the run at " + std::to_string(prev_elements) +
                   " elements, not converged";
        break;
      }
      if (prev_elements > 0 && level.contact_ticks == 0) {
        // The coarser levels touched, this one never did: the collider lost the rod (canal_niti at
        // 800 elements, 0.03 mm capsules), not a converging level.
        row.error = "no contact in " + std::to_string(row.ticks) + " ticks where " +
                    std::to_string(prev_elements) + " elements touched";
        ref.sequence.push_back(row);
        ref.note = "the run at " + std::to_string(n) + " elements failed (" + row.error +
                   "): the reference is the run at " + std::to_string(prev_elements) + " elements, not converged";
        break;
      }
      if (prev_elements == 0 && level.rms_force_n <= 0.0) {
        ref.sequence.push_back(row);
        *out = std::move(ref);
        return Status::Error(where + "the script made no contact in " + std::to_string(row.ticks) +
                             " ticks (the reference's force is 0: errors relative to it are undefined; "
                             "give more ticks)");
      }
      // 2. The previous level's model on this level's poses: the change. Convergence counts only
      //    across a doubling: a step shortened by the cap (768 -> 800) changes the force by a
      //    fraction of what halving h would, so a small change there shows nothing (cavity_molar:
      //    384 -> 768 changed 3.97 %, 768 -> 800 then 0.64 %, which this rule took for convergence
      //    until 2026-12-25).
      bool converged = false;
      const bool doubled = prev_elements > 0 && n >= 2 * prev_elements;
      if (prev_elements > 0) {
        if (cancel != nullptr && cancel->load()) return Status::Error(where + "cancelled");
        const ReplayStats rs = Replay(seq_scene, *settings.script, ReferenceOptionAt(prev_elements), level.poses,
                                      level.forces, per_contact);
        LevelChange(rs, level, &row.rms_change, &row.peak_change, &row.change);
        // Not before the elements are shorter than half the contact patch: above P each contact
        // keeps the full spring (K / h per metre of a line contact), so two coarse levels can
        // agree on a plateau that the contact law leaves once h < P (cavity_exploration: 24 -> 48
        // elements changed 0.16 %, 64 -> 128 then 7.5 %).
        const double h = rod_length_m / static_cast<double>(n);
        converged = doubled && row.change < settings.tolerance && !(h > 0.5 * patch_m);
      }
      ref.sequence.push_back(row);
      prev = std::move(level);
      prev_prev_elements = prev_elements;
      prev_elements = n;
      ++done;
      if (progress) progress(std::min(1.0, static_cast<double>(done) / expected));
      if (converged) {
        ref.converged = true;
        break;
      }
      // 3. Double (capped; the largest count that compiles).
      const int next = NextElements(rod, n);
      if (next <= n) {
        ref.note = "the force still changed by " + Num(100.0 * row.change) + " % at " + std::to_string(n) +
                   " elements, the cap (" + std::to_string(kMaxReferenceElements) + "): not converged";
        if (row.change < settings.tolerance && !doubled) {
          ref.note = "the force changed by " + Num(100.0 * row.change) + " % from " +
                     std::to_string(prev_prev_elements) + " to " + std::to_string(n) +
                     " elements, a step shortened by the cap (" + std::to_string(kMaxReferenceElements) +
                     "), not a doubling: not converged";
        }
        if (ref.sequence.size() < 2) {
          ref.note = "only one level ran below the cap of " + std::to_string(kMaxReferenceElements) +
                     " elements: not converged";
        } else if (!std::isfinite(row.change)) {
          ref.note = "the change at " + std::to_string(n) + " elements is not finite (the coarser replay failed "
                     "or diverged): not converged";
        }
        break;
      }
      n = next;
    }
    ref.option = ReferenceOptionAt(prev_elements);
    if (ref.frictionless_sequence) {
      // 4. The scene with its friction at the converged count: the reference. Its change against
      //    the level before (the same metric, on its own poses) is the friction's path change.
      if (cancel != nullptr && cancel->load()) return Status::Error(where + "cancelled");
      LevelRun level = RunLevel(scene, *settings.script, ref.option, settings.max_ticks, per_contact);
      if (!level.error.empty()) {
        *out = std::move(ref);
        return Status::Error(where + "co-rotational with friction, " + std::to_string(prev_elements) +
                             " elements: " + level.error);
      }
      if (prev_prev_elements > 0) {
        const ReplayStats rs = Replay(scene, *settings.script, ReferenceOptionAt(prev_prev_elements), level.poses,
                                      level.forces, per_contact);
        double rms_change = 0.0, peak_change = 0.0;
        LevelChange(rs, level, &rms_change, &peak_change, &ref.friction_change);
        ref.friction_compare_elements = prev_prev_elements;
      }
      prev = std::move(level);
    } else if (ref.sequence.size() >= 2) {
      ref.friction_change = ref.sequence.back().change;
      ref.friction_compare_elements = prev_prev_elements;
    }
    ref.poses = std::move(prev.poses);
    ref.forces = std::move(prev.forces);
    ref.rms_force_n = prev.rms_force_n;
    ref.peak_force_n = prev.peak_force_n;
    ref.contact_ticks = prev.contact_ticks;
    if (progress) progress(1.0);
    *out = std::move(ref);
    return Status::Ok();
  } catch (const std::exception& e) {
    return Status::Error(scene.spec.source + ": reference: " + e.what());
  }
}

bool ReferenceResolves(const Reference& ref, double target) {
  return ref.converged && (std::isnan(ref.friction_change) || ref.friction_change <= 0.5 * target);
}

// ---- Pareto front and choice ------------------------------------------------------------------

std::vector<int> ParetoFront(const std::vector<TuneRow>& rows) {
  std::vector<int> front;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const TuneRow& a = rows[i];
    if (!a.eligible()) continue;
    bool dominated = false;
    for (std::size_t j = 0; j < rows.size() && !dominated; ++j) {
      const TuneRow& b = rows[j];
      if (j == i || !b.eligible()) continue;
      dominated = b.tick_cost_p99_ns <= a.tick_cost_p99_ns && b.rms_force_error <= a.rms_force_error &&
                  (b.tick_cost_p99_ns < a.tick_cost_p99_ns || b.rms_force_error < a.rms_force_error);
    }
    if (!dominated) front.push_back(static_cast<int>(i));
  }
  std::sort(front.begin(), front.end(), [&](int x, int y) {
    const TuneRow& a = rows[static_cast<std::size_t>(x)];
    const TuneRow& b = rows[static_cast<std::size_t>(y)];
    if (a.tick_cost_p99_ns != b.tick_cost_p99_ns) return a.tick_cost_p99_ns < b.tick_cost_p99_ns;
    if (a.rms_force_error != b.rms_force_error) return a.rms_force_error < b.rms_force_error;
    return x < y;
  });
  return front;
}

int ChooseRow(const std::vector<TuneRow>& rows, double target) {
  int best = -1;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const TuneRow& r = rows[i];
    // Within the servo period at its p99: a scene must run its option at its rate (tune.h).
    if (!r.eligible() || !(r.rms_force_error <= target) || r.p99_fraction_of_tick > 1.0) continue;
    if (best < 0) {
      best = static_cast<int>(i);
      continue;
    }
    const TuneRow& b = rows[static_cast<std::size_t>(best)];
    // Cheapest by p99, the cost the servo must budget for (ties: p50, then the smaller error).
    if (r.tick_cost_p99_ns < b.tick_cost_p99_ns ||
        (r.tick_cost_p99_ns == b.tick_cost_p99_ns &&
         (r.tick_cost_p50_ns < b.tick_cost_p50_ns ||
          (r.tick_cost_p50_ns == b.tick_cost_p50_ns && r.rms_force_error < b.rms_force_error)))) {
      best = static_cast<int>(i);
    }
  }
  return best;
}

// ---- The measurement --------------------------------------------------------------------------

Status MeasureTune(const LoadedScene& scene, const TuneSettings& settings, TuneResult* out,
                   const std::function<void(double)>& progress, const std::atomic<bool>* cancel) {
  try {
    TuneResult result;
    result.rate_hz = scene.spec.servo_rate_hz;
    result.target = settings.target > 0.0 ? settings.target : scene.spec.accuracy.rms_force_error;
    result.bound = ContactBound(scene);
    if (settings.script != nullptr) result.script = "script: " + settings.script->source;
    const int runs = std::max(1, settings.runs);
    // 1. The reference (a third of the progress).
    auto ref_progress = [&](double f) {
      if (progress) progress(f / 3.0);
    };
    if (Status s = ComputeReference(scene, settings, &result.reference, ref_progress, cancel); !s.ok()) {
      *out = std::move(result);
      return s;
    }
    const Reference& ref = result.reference;
    result.ticks = static_cast<std::int64_t>(ref.forces.size());
    result.reference_peak_force_n = ref.peak_force_n;
    result.reference_rms_force_n = ref.rms_force_n;
    result.reference_contact_ticks = ref.contact_ticks;
    // 2. The options: given, or the standard grid and the scene's own; the reference last.
    const TuneOption current = SceneOption(scene.spec);
    std::vector<TuneOption> list;
    const std::vector<TuneOption> given =
        settings.options.empty() ? StandardTuneOptions(MinimumElements(scene.spec.instrument.rod)) : settings.options;
    for (const TuneOption& o : given) {
      const TuneOption n = Normalized(o);
      if (std::find(list.begin(), list.end(), n) == list.end()) list.push_back(n);
    }
    if (settings.options.empty() && std::find(list.begin(), list.end(), current) == list.end()) {
      list.push_back(current);
    }
    if (std::find(list.begin(), list.end(), ref.option) == list.end()) list.push_back(ref.option);
    // 3. Every option replays the reference's poses.
    const double period_ns = 1e9 / result.rate_hz;
    const double rms_ref = ref.rms_force_n;
    const double peak_ref = ref.peak_force_n;
    for (std::size_t k = 0; k < list.size(); ++k) {
      if (cancel != nullptr && cancel->load()) {
        *out = std::move(result);
        return Status::Error(scene.spec.source + ": tune: cancelled");
      }
      TuneRow row;
      row.option = list[k];
      row.reference = list[k] == ref.option;
      row.current = list[k] == current;
      std::vector<std::int64_t> p50, p99;
      for (int r = 0; r < runs && row.error.empty(); ++r) {
        const ReplayStats st =
            Replay(scene, *settings.script, row.option, ref.poses, ref.forces, result.bound.per_contact_n);
        if (!st.error.empty()) {
          row.error = st.error;
          break;
        }
        p50.push_back(st.p50_ns);
        p99.push_back(st.p99_ns);
        row.force_error_n = st.rms_error_n;
        row.max_force_error_n = st.max_error_n;
        row.peak_force_n = st.peak_force_n;
        row.finite = st.finite && std::isfinite(st.rms_error_n);
        row.out_of_bound = st.bound.first_violation >= 0;
        row.first_out_of_bound_tick = st.bound.first_violation;
        row.max_bound_ratio = st.bound.max_ratio;
      }
      row.tick_cost_p50_ns = Median(p50);
      row.tick_cost_p99_ns = Median(p99);
      row.fraction_of_tick = static_cast<double>(row.tick_cost_p50_ns) / period_ns;
      row.p99_fraction_of_tick = static_cast<double>(row.tick_cost_p99_ns) / period_ns;
      if (row.error.empty()) {
        row.rms_force_error = row.force_error_n / rms_ref;
        row.max_force_error = row.max_force_error_n / rms_ref;
        row.peak_force_error = peak_ref > 0.0 ? (row.peak_force_n - peak_ref) / peak_ref : 0.0;
        if (!row.finite) {
          row.rms_force_error = row.max_force_error = row.peak_force_error = kInf;
        }
      }
      if (row.reference) result.reference_row = static_cast<int>(result.rows.size());
      if (row.current) result.current_row = static_cast<int>(result.rows.size());
      result.rows.push_back(row);
      if (progress) progress(1.0 / 3.0 + 2.0 / 3.0 * static_cast<double>(k + 1) / static_cast<double>(list.size()));
    }
    // 4. The front and the choice.
    result.pareto = ParetoFront(result.rows);
    for (const int i : result.pareto) result.rows[static_cast<std::size_t>(i)].pareto = true;
    // Against a reference that did not converge every error is against an unconverged answer (and
    // the reference row itself has error 0): nothing is chosen.
    result.chosen_row = result.reference.converged ? ChooseRow(result.rows, result.target) : -1;
    if (result.chosen_row >= 0) result.rows[static_cast<std::size_t>(result.chosen_row)].chosen = true;
    *out = std::move(result);
    return Status::Ok();
  } catch (const std::exception& e) {
    return Status::Error(scene.spec.source + ": tune: " + e.what());
  }
}

// ---- Writing the choice -----------------------------------------------------------------------

Status TunedSceneText(const std::string& scene_text, const TuneResult& result, const TuneRow& chosen,
                      const std::string& tuned, std::string* out) {
  OJson doc = OJson::parse(scene_text, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded() || !doc.is_object()) return Status::Error("the scene is not a JSON object");
  if (doc.contains("simulation") && !doc["simulation"].is_object())
    return Status::Error("the scene's \"simulation\" is not an object");
  OJson& sim = doc["simulation"];
  if (sim.is_null()) sim = OJson::object();
  const TuneOption& o = chosen.option;
  const bool corot = o.model == core::ToolModelKind::kCorotational;
  // The knobs: existing keys keep their place, new ones follow "model" (the first key when new).
  OJson knobs = OJson::object();
  knobs["model"] = corot ? "corotational" : "linear";
  knobs["elements"] = o.elements;
  knobs["collide_every"] = o.collide_every;
  if (corot) {
    knobs["refactor_every"] = o.refactor_every;
    knobs["newton_iterations"] = o.newton_iterations;
  }
  const bool field = o.collision == core::CollisionMethod::kDistanceField;
  if (field || sim.contains("collision")) knobs["collision"] = core::CollisionMethodName(o.collision);
  OJson rebuilt = OJson::object();
  auto add_new_knobs = [&]() {
    for (auto it = knobs.begin(); it != knobs.end(); ++it)
      if (!sim.contains(it.key()) || it.key() == "model") rebuilt[it.key()] = it.value();
  };
  if (!sim.contains("model")) add_new_knobs();
  for (auto it = sim.begin(); it != sim.end(); ++it) {
    const std::string& key = it.key();
    if (key == "model") {
      add_new_knobs();
    } else if (knobs.contains(key)) {
      rebuilt[key] = knobs[key];
    } else if (key != "refactor_every" && key != "newton_iterations" &&
               !(key == "field_voxel" && !field)) {
      // Everything else as it was (the linear model drops those two, the exact query the voxel).
      rebuilt[key] = it.value();
    }
  }
  sim = std::move(rebuilt);
  OJson acc = OJson::object();
  acc["rms_force_error"] = result.target;
  acc["measured_rms_force_error"] = Significant4(chosen.rms_force_error);
  acc["measured_tick_p50_us"] = Significant4(1e-3 * static_cast<double>(chosen.tick_cost_p50_ns));
  acc["measured_tick_p99_us"] = Significant4(1e-3 * static_cast<double>(chosen.tick_cost_p99_ns));
  acc["reference_elements"] = result.reference.option.elements;
  acc["tuned"] = tuned;
  sim["accuracy"] = acc;
  out->clear();
  Print(doc, 0, out);
  *out += "\n";
  return Status::Ok();
}

Status WriteTunedScene(const std::string& path, const TuneResult& result, const TuneRow& chosen,
                       const std::string& tuned) {
  try {
    std::ifstream in(path, std::ios::binary);
    if (!in) return Status::Error(path + ": cannot read the scene file");
    std::stringstream buf;
    buf << in.rdbuf();
    std::string text;
    if (Status s = TunedSceneText(buf.str(), result, chosen, tuned, &text); !s.ok()) {
      return Status::Error(path + ": " + s.message());
    }
    // The new text must parse as a scene before it replaces the old one.
    const std::string dir = fs::path(path).parent_path().string();
    haptics::SceneSpec check;
    if (Status s = haptics::ParseSceneText(text, path, dir.empty() ? "." : dir, &check); !s.ok()) {
      return Status::Error(path + ": the tuned scene does not parse: " + s.message());
    }
    const std::string tmp = path + ".tune-" + std::to_string(getpid()) + ".tmp";
    {
      std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
      f << text;
      f.flush();
      if (!f) {
        std::error_code ec;
        fs::remove(tmp, ec);
        return Status::Error(path + ": cannot write " + tmp);
      }
    }
    std::error_code ec;
    fs::rename(tmp, path, ec);
    if (ec) {
      fs::remove(tmp, ec);
      return Status::Error(path + ": cannot replace the scene file (" + ec.message() + ")");
    }
    return Status::Ok();
  } catch (const std::exception& e) {
    return Status::Error(path + ": " + e.what());
  }
}

}  // namespace pliant::app
