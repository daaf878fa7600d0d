#include "pliant/haptics/scene_client.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "pliant/haptics/safety.h"

namespace pliant::haptics {

core::Status SceneClient::Create(const LoadedScene& scene, const SceneClientDef& def,
                                 std::unique_ptr<SceneClient>* out) {
  if (!(std::isfinite(def.rate_hz) && def.rate_hz >= 500.0 && def.rate_hz <= 10000.0)) {
    return core::Status::Error(scene.spec.source + ": servo rate must be in 500..10000 Hz (got " +
                               std::to_string(def.rate_hz) + ")");
  }
  if (def.adaptive_budget &&
      !(def.budget_fraction > 0.0 && def.budget_fraction <= 1.0 && def.budget_window_ticks >= 1 &&
        def.max_collide_every >= 1)) {
    return core::Status::Error(scene.spec.source +
                               ": budget: fraction must be in (0, 1], window and max interval >= 1");
  }
  std::unique_ptr<SceneClient> client(new SceneClient());
  client->def_ = def;
  client->period_ns_ = 1e9 / def.rate_hz;
  client->collide_every_ = def.simulation.collide_every;
  client->max_used_ = def.simulation.collide_every;
  // 1. Materials within what the device renders passively at this rate (safety.h).
  const DeviceLimits& device = scene.spec.device.limits;
  std::vector<core::CollisionObject> objects = scene.objects;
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
  // 2. The tool.
  core::Status st = core::ToolStep::Create(scene.spec.instrument.rod, std::move(objects),
                                           def.simulation, 1.0 / def.rate_hz, &client->tool_);
  if (!st.ok()) return core::Status::Error(scene.spec.source + ": " + st.message());
  client->out_ = client->tool_.MakeOutput();
  client->mount_ = scene.spec.instrument.mount;
  client->torque_output_ = device.torque_output;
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
  const auto start = std::chrono::steady_clock::now();
  tool_.Step(handle, &out_);
  if (def_.adaptive_budget) {
    // The budget governor: the worst tick of each window decides the next window's interval.
    const double cost_ns =
        std::chrono::duration<double, std::nano>(std::chrono::steady_clock::now() - start).count();
    window_max_ns_ = std::max(window_max_ns_, cost_ns);
    if (++window_ticks_ >= def_.budget_window_ticks) {
      const double budget_ns = def_.budget_fraction * period_ns_;
      int k = collide_every_.load(std::memory_order_relaxed);
      const int before = k;
      if (window_max_ns_ > budget_ns) k = std::min(2 * k, def_.max_collide_every);
      else if (window_max_ns_ < 0.25 * budget_ns && k > def_.simulation.collide_every) k -= 1;
      if (k != before) {
        tool_.set_collide_every(k);
        collide_every_.store(k, std::memory_order_relaxed);
        if (k > max_used_.load(std::memory_order_relaxed)) max_used_.store(k, std::memory_order_relaxed);
        budget_changes_.fetch_add(1, std::memory_order_relaxed);
      }
      window_ticks_ = 0;
      window_max_ns_ = 0.0;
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
  for (const core::ContactForce& c : out_.solve.contacts) {
    if (c.normal_force_n > 0.0) {
      ++pressing;
      deepest = std::max(deepest, c.penetration_m);
    }
  }
  out->contacts = pressing;
  out->max_penetration_m = deepest;
  out->full_update = out_.full_update;
  out->flags = out_.solve.flags;
  out->ok = out_.handle_force_n.allFinite() && out_.handle_moment_nm.allFinite();
}

void SceneClient::Reset() {
  tool_.Reset();
  tool_.set_collide_every(def_.simulation.collide_every);
  collide_every_ = def_.simulation.collide_every;
  window_ticks_ = 0;
  window_max_ns_ = 0.0;
}

}  // namespace pliant::haptics
