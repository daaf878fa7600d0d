#include "pliant/haptics/scene_client.h"

#include "pliant/haptics/parallel_for.h"

#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "pliant/haptics/safety.h"

namespace pliant::haptics {

namespace {

// CPU time of the calling thread (ns), -1 when the clock is unavailable. One clock_gettime call
// (a system call, no I/O, no lock, no allocation).
double ThreadCpuNs() noexcept {
  timespec ts;
  if (clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts) != 0) return -1.0;
  return static_cast<double>(ts.tv_sec) * 1e9 + static_cast<double>(ts.tv_nsec);
}

}  // namespace

core::Status SceneClient::Create(const LoadedScene& scene, const SceneClientDef& def,
                                 std::unique_ptr<SceneClient>* out) {
  if (!(std::isfinite(def.rate_hz) && def.rate_hz >= 500.0 && def.rate_hz <= 10000.0)) {
    return core::Status::Error(scene.spec.source + ": servo rate must be in 500..10000 Hz (got " +
                               std::to_string(def.rate_hz) + ")");
  }
  if (def.adaptive_budget &&
      !(def.budget_fraction > 0.0 && def.budget_fraction <= 1.0 && def.max_collide_every >= 1)) {
    return core::Status::Error(scene.spec.source +
                               ": budget: fraction must be in (0, 1] and max interval >= 1");
  }
  std::unique_ptr<SceneClient> client(new SceneClient());
  client->def_ = def;
  client->period_ns_ = 1e9 / def.rate_hz;
  client->collide_every_ = def.simulation.collide_every;
  client->max_used_ = def.simulation.collide_every;
  client->refactor_every_ = def.simulation.refactor_every;
  client->max_refactor_used_ = def.simulation.refactor_every;
  // The governor's ladder, from the scene's own settings up.
  {
    const int c0 = def.simulation.collide_every, r0 = def.simulation.refactor_every;
    auto add = [&](int c, int r) {
      Level l{std::max(c0, std::min(c, std::max(c0, def.max_collide_every))), std::max(r0, r)};
      const Level& last = client->levels_[client->num_levels_ - 1];
      if (client->num_levels_ == 0 || l.collide_every != last.collide_every ||
          l.refactor_every != last.refactor_every) {
        if (client->num_levels_ < kMaxLevels) client->levels_[client->num_levels_++] = l;
      }
    };
    client->levels_[0] = Level{c0, r0};
    client->num_levels_ = 1;
    int r = r0;
    if (def.simulation.model == core::ToolModelKind::kCorotational) {
      add(c0, r = 5);
      add(c0, r = 20);
    }
    for (int c = 2 * c0; c <= def.max_collide_every; c *= 2) add(c, r);
    add(def.max_collide_every, r);
  }
  if (!def.budget_schedule.empty()) {
    if (def.adaptive_budget)
      return core::Status::Error(scene.spec.source + ": budget: a recorded schedule replaces the governor (adaptive_budget must be off)");
    for (std::size_t i = 0; i < def.budget_schedule.size(); ++i) {
      if (def.budget_schedule[i] >= client->num_levels_) {
        return core::Status::Error(scene.spec.source + ": budget schedule: tick " + std::to_string(i) + " used rung " +
                                   std::to_string(def.budget_schedule[i]) + " but this scene's ladder has " +
                                   std::to_string(client->num_levels_) + " (recorded with other settings?)");
      }
    }
  }
  // 1. Materials within what the device renders passively at this rate (safety.h).
  const DeviceLimits& device = scene.spec.device.limits;
  std::vector<core::CollisionObject> objects = scene.objects;
  // Fields baked at another resolution than this run's are not this run's: the tool step bakes its
  // own (PrepareDistanceFields shares one bake between runs).
  const core::DistanceFieldOptions want =
      core::FieldOptionsForRod(def.simulation.field, scene.spec.instrument.rod, def.simulation.margin_m);
  if (!core::SameFieldResolution(scene.field_options, want)) {
    for (core::CollisionObject& o : objects) o.field = nullptr;
  }
  for (size_t i = 0; def.limit_to_passive && i < objects.size(); ++i) {
    core::ContactMaterial& m = objects[i].material;
    const PassiveMaterial passive =
        LimitToPassive(device, def.rate_hz, m.stiffness_n_per_m, m.damping_n_s_per_m);
    if (passive.events == kSafetyEventNone) continue;
    MaterialLimit limit;
    limit.object = i < scene.spec.objects.size() ? scene.spec.objects[i].name : std::to_string(i);
    limit.stiffness_n_per_m = m.stiffness_n_per_m;
    limit.damping_n_s_per_m = m.damping_n_s_per_m;
    limit.used_stiffness_n_per_m = m.stiffness_n_per_m = passive.stiffness_n_per_m;
    limit.used_damping_n_s_per_m = m.damping_n_s_per_m = passive.damping_n_s_per_m;
    client->limits_.push_back(limit);
  }
  // 2. The tool, with the guard's physical force bound (a hand pushing kHandForceOverPeak times
  //    the device's peak force, core::PhysicalForceBound) unless the caller set one.
  core::ToolStepDef sim = def.simulation;
  core::Status st;
  if (sim.force_bound_n == 0.0) {
    core::RodDef rod_def = scene.spec.instrument.rod;
    if (sim.elements > 0) rod_def.elements = sim.elements;
    core::RodModel rod_model;
    st = core::CompileRod(rod_def, &rod_model);
    if (st.ok()) sim.force_bound_n = core::PhysicalForceBound(rod_model, kHandForceOverPeak * device.peak_force_n);
  }
  client->force_bound_n_ = sim.force_bound_n;
  try {
    st = core::ToolStep::Create(scene.spec.instrument.rod, std::move(objects), sim, 1.0 / def.rate_hz,
                                &client->tool_, MachineThreads());
  } catch (const std::exception& e) {  // a bake on the machine's threads out of memory
    st = core::Status::Error(std::string("simulation: the distance field's bake failed: ") + e.what());
  }
  if (!st.ok()) return core::Status::Error(scene.spec.source + ": " + st.message());
  client->out_ = client->tool_.MakeOutput();
  client->mount_ = scene.spec.instrument.mount;
  client->torque_output_ = device.torque_output;
  // 3. The governor: its budget, this scene's ladder and the rod's element count (the seed).
  if (def.adaptive_budget) {
    BudgetGovernorDef g = def.governor;
    g.budget_ns = def.budget_fraction * client->period_ns_;
    g.num_rungs = client->num_levels_;
    g.elements = std::max(client->tool_.rod_model().num_elements, 1);
    for (int r = 0; r < client->num_levels_; ++r) {
      // Seed of a rung never run: 0.9 per rung, from the p99 ratios of one knob step in
      // docs/PERFORMANCE.md's budget table (0.65-0.97); each rung's own fit replaces it once run.
      g.rungs[r].collide_every = client->levels_[r].collide_every;
      g.rungs[r].cost_ratio = std::pow(0.9, r);
    }
    st = ValidateBudgetGovernorDef(g);
    if (!st.ok()) return core::Status::Error(scene.spec.source + ": budget: " + st.message());
    client->governor_ = BudgetGovernor(g);
    client->ApplyLevel(client->governor_.rung(), true);
  }
  *out = std::move(client);
  return core::Status::Ok();
}

core::Pose SceneClient::HandlePose(const core::Pose& stylus) const {
  core::Pose handle;
  handle.rotation = stylus.rotation * mount_.rotation;
  handle.position_m = stylus.position_m + stylus.rotation * mount_.position_m;
  return handle;
}

void SceneClient::Tick(const DeviceSample& sample, double /*dt_s*/, ServoClientOutput* out) noexcept {
  // The tool runs at the period it was built for: in real time a late tick is the watchdog's
  // business, not a reason to change the contact dampers' dt.
  const core::Pose stylus = sample.pose;
  const core::Pose handle = HandlePose(stylus);
  if (!def_.budget_schedule.empty()) {
    // A replay of a governed run: this tick's rung as recorded (set before the step, as the
    // governor's change after tick k applied from tick k + 1 on).
    const std::size_t i = std::min(scheduled_tick_, def_.budget_schedule.size() - 1);
    ++scheduled_tick_;
    const int want = def_.budget_schedule[i];
    if (want != level_) ApplyLevel(want, false);
  }
  out->budget_level = static_cast<std::uint8_t>(level_);
  const auto start = std::chrono::steady_clock::now();
  tool_.Step(handle, &out_);
  if (def_.shape_out != nullptr) {
    FillShapeFrame(tool_.ticks(), handle, out_.solve.rod, &shape_frame_);
    def_.shape_out->Store(shape_frame_);
  }
  if (def_.adaptive_budget) {
    // The budget governor (budget_governor.h): this tick's cost and contacts in, the next tick's
    // rung out. The cost is the step's wall time, or the thread's CPU time since the last tick
    // ended when that is smaller (a preempted tick did no more work).
    const double wall_ns =
        std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - start).count();
    const double cpu_now = ThreadCpuNs();
    double cost_ns = wall_ns;
    if (cpu_now >= 0.0 && last_cpu_ns_ >= 0.0) cost_ns = std::min(wall_ns, cpu_now - last_cpu_ns_);
    last_cpu_ns_ = cpu_now;
    governor_.Observe(cost_ns, static_cast<int>(out_.contacts.size()), out_.full_update, level_);
    const int next = governor_.Decide();
    if (next != level_) {
      ApplyLevel(next, true);
      budget_changes_.fetch_add(1, std::memory_order_relaxed);
    }
  }
  out->force_n = out_.handle_force_n;
  // Torque about the stylus origin: the clamp moment plus the lever of the clamp offset.
  out->torque_nm = torque_output_ ? Eigen::Vector3d(out_.handle_moment_nm +
                                                    (handle.position_m - stylus.position_m).cross(out_.handle_force_n))
                                  : Eigen::Vector3d(Eigen::Vector3d::Zero());
  out->tip_position_m = out_.solve.rod.tip_position_m;
  int pressing = 0;
  double deepest = 0.0;
  out->contact.fill(SampleContact());
  const int listed = static_cast<int>(out_.contacts.size());
  for (std::size_t i = 0; i < out_.solve.contacts.size(); ++i) {
    const core::ContactForce& c = out_.solve.contacts[i];
    if (!(c.normal_force_n > 0.0)) continue;
    ++pressing;
    deepest = std::max(deepest, c.penetration_m);
    // Keep the strongest kMaxSampleContacts, strongest first (insertion into a sorted array).
    int slot = kMaxSampleContacts;
    while (slot > 0 && out->contact[slot - 1].normal_force_n < static_cast<float>(c.normal_force_n))
      --slot;
    if (slot >= kMaxSampleContacts) continue;
    for (int k = kMaxSampleContacts - 1; k > slot; --k) out->contact[k] = out->contact[k - 1];
    SampleContact& sc = out->contact[slot];
    sc = SampleContact();
    sc.normal_force_n = static_cast<float>(c.normal_force_n);
    sc.penetration_m = static_cast<float>(c.penetration_m);
    // The collider's contacts and the solve's forces are index-aligned; the key confirms it.
    if (static_cast<int>(i) < listed && out_.contacts[i].key == c.key) {
      const core::RodContact& rc = out_.contacts[i];
      sc.object = rc.object;
      sc.triangle = rc.triangle;
      sc.arc_length_m = static_cast<float>(rc.arc_length_m);
      sc.point_m = rc.point_on_mesh_m.cast<float>();
    } else {
      // Pressing, object unknown (object and triangle stay -1).
      sc.point_m = c.point_m.cast<float>();
    }
  }
  out->contacts = pressing;
  out->max_penetration_m = deepest;
  out->full_update = out_.full_update;
  out->flags = out_.solve.flags;
  out->implausible = (out_.solve.flags & core::kContactFlagImplausible) != 0;
  out->collision_ns = out_.collision_ns;
  out->solve_ns = out_.solve_ns;
  out->force_bound_n = force_bound_n_;
  out->ok = out_.handle_force_n.allFinite() && out_.handle_moment_nm.allFinite();
}

void SceneClient::ApplyLevel(int level, bool publish) {
  level_ = std::clamp(level, 0, num_levels_ - 1);
  const Level& l = levels_[level_];
  tool_.set_collide_every(l.collide_every);
  tool_.set_refactor_every(l.refactor_every);
  if (!publish) return;
  collide_every_.store(l.collide_every, std::memory_order_relaxed);
  refactor_every_.store(l.refactor_every, std::memory_order_relaxed);
  if (l.collide_every > max_used_.load(std::memory_order_relaxed))
    max_used_.store(l.collide_every, std::memory_order_relaxed);
  if (l.refactor_every > max_refactor_used_.load(std::memory_order_relaxed))
    max_refactor_used_.store(l.refactor_every, std::memory_order_relaxed);
}

void SceneClient::Reset() {
  tool_.Reset();
  tool_.set_collide_every(def_.simulation.collide_every);
  tool_.set_refactor_every(def_.simulation.refactor_every);
  collide_every_ = def_.simulation.collide_every;
  refactor_every_ = def_.simulation.refactor_every;
  level_ = 0;
  scheduled_tick_ = 0;
  last_cpu_ns_ = -1.0;
  if (def_.adaptive_budget) {
    governor_.Reset();
    ApplyLevel(governor_.rung(), true);
  }
}

}  // namespace pliant::haptics
