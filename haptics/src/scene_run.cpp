#include "pliant/haptics/scene_run.h"

#include <chrono>
#include <cmath>
#include <thread>

#include "pliant/haptics/phantom_device.h"
#include "pliant/haptics/scripted_device.h"
#include "pliant/haptics/simulated_device.h"

namespace pliant::haptics {

SceneRunOptions DefaultRunOptions(const SceneSpec& spec) {
  SceneRunOptions o;
  o.device = spec.device.kind;
  o.rate_hz = spec.servo_rate_hz;
  o.client.simulation = spec.simulation;  // client.rate_hz: RunScene sets it from rate_hz
  return o;
}

namespace {

core::Status MakeDevice(const LoadedScene& scene, const StylusScript& script,
                        const SceneRunOptions& options, std::unique_ptr<HapticDevice>* out) {
  const DeviceSpec& d = scene.spec.device;
  switch (options.device) {
    case DeviceKind::kSimulated: {
      SimulatedDeviceDef def;
      def.limits = d.limits;
      def.hand_stiffness_n_per_m = d.hand_stiffness_n_per_m;
      def.hand_damping_n_s_per_m = d.hand_damping_n_s_per_m;
      def.tip_mass_kg = d.tip_mass_kg;
      def.backdrive_friction_n = d.backdrive_friction_n;
      const core::Status st = ValidateSimulatedDeviceDef(def);
      if (!st.ok()) return core::Status::Error(scene.spec.source + ": device: " + st.message());
      if (options.live.target != nullptr) *out = std::make_unique<SimulatedDevice>(def, options.live.target);
      else *out = std::make_unique<SimulatedDevice>(def, script);
      return core::Status::Ok();
    }
    case DeviceKind::kScripted:
      if (options.live.target != nullptr) return core::Status::Error("a live run needs the simulated or phantom device");
      *out = std::make_unique<ScriptedDevice>(script, d.limits);
      return core::Status::Ok();
    case DeviceKind::kReplay:
      if (options.replay.empty()) return core::Status::Error("replay device: no recorded poses");
      *out = std::make_unique<ReplayDevice>(options.replay, options.replay_interpolation, d.limits);
      return core::Status::Ok();
    case DeviceKind::kPhantom: {
      core::Status st;
      *out = MakePhantomDevice(&st);
      if (*out == nullptr) return st.ok() ? core::Status::Error("phantom device: not available") : st;
      return core::Status::Ok();
    }
  }
  return core::Status::Error("unknown device kind");
}

}  // namespace

core::Status RunScene(const LoadedScene& scene, const StylusScript& script,
                      const SceneRunOptions& options, SceneRunResult* result) {
  *result = SceneRunResult();
  result->device = options.device;
  result->rate_hz = options.rate_hz;
  result->realtime = options.realtime;
  // 1. Device, client and loop.
  std::unique_ptr<HapticDevice> device;
  core::Status st = MakeDevice(scene, script, options, &device);
  if (!st.ok()) return st;
  SceneClientDef client_def = options.client;
  client_def.rate_hz = options.rate_hz;
  if (options.live.shape != nullptr) client_def.shape_out = options.live.shape;
  std::unique_ptr<SceneClient> client;
  st = SceneClient::Create(scene, client_def, &client);
  if (!st.ok()) return st;
  ServoLoopDef loop_def;
  loop_def.rate_hz = options.rate_hz;
  loop_def.realtime = options.realtime;
  loop_def.safety = options.safety;
  loop_def.try_fifo = options.try_fifo;
  std::unique_ptr<ServoLoop> loop;
  st = ServoLoop::Create(device.get(), client.get(), loop_def, &loop);
  if (!st.ok()) return core::Status::Error(scene.spec.source + ": " + st.message());
  result->material_limits = client->material_limits();
  for (const MaterialLimit& m : result->material_limits) {
    if (m.used_stiffness_n_per_m != m.stiffness_n_per_m)
      loop->RecordSetupEvent(kSafetyStiffnessLimited, m.stiffness_n_per_m);
    if (m.used_damping_n_s_per_m != m.damping_n_s_per_m)
      loop->RecordSetupEvent(kSafetyDampingLimited, m.damping_n_s_per_m);
  }
  // 2. Where the samples go.
  TraceCsvWriter trace;
  if (!options.trace_path.empty()) {
    st = trace.Open(options.trace_path);
    if (!st.ok()) return st;
  }
  const double expected_s = std::isfinite(device->duration_s()) ? device->duration_s() : 10.0;
  RunSummary summary(static_cast<std::int64_t>(expected_s * options.rate_hz) + 16);
  auto consume = [&](const ServoSample& s) {
    // A real-time run stops a few ticks after it was asked to: those ticks are not reported.
    if (options.max_ticks >= 0 && summary.ticks() >= options.max_ticks) return;
    summary.Add(s);
    if (!options.trace_path.empty()) trace.Write(s);
    if (options.consumer) options.consumer(s);
  };
  // 3. Run: virtual time on this thread, or the real-time servo thread drained from here.
  if (!options.realtime) {
    st = loop->RunVirtual(options.max_ticks, [&](const ServoSample& s) {
      consume(s);
      return options.live.stop == nullptr || !options.live.stop->load(std::memory_order_acquire);
    });
    if (!st.ok()) {
      trace.Abandon();
      return st;
    }
  } else {
    st = loop->Start();
    if (!st.ok()) {
      trace.Abandon();
      return st;
    }
    ServoSample s;
    std::int64_t seen = 0;
    bool stop_sent = false;
    while (loop->running()) {
      if (options.live.stats != nullptr) options.live.stats->Store(loop->stats());
      if (!stop_sent && options.live.stop != nullptr && options.live.stop->load(std::memory_order_acquire)) {
        ServoCommand stop;
        stop.kind = ServoCommandKind::kStop;
        stop_sent = loop->commands().TryPush(stop);
      }
      bool any = false;
      while (loop->samples().TryPop(&s)) {
        consume(s);
        any = true;
        if (options.max_ticks >= 0 && ++seen >= options.max_ticks) {
          ServoCommand stop;
          stop.kind = ServoCommandKind::kStop;
          loop->commands().TryPush(stop);
        }
      }
      if (!any) std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    loop->Stop();
    while (loop->samples().TryPop(&s)) consume(s);
    if (options.live.stats != nullptr) options.live.stats->Store(loop->stats());
  }
  // 4. What the run measured.
  result->stats = loop->stats();
  result->safety = loop->safety_report();
  result->warnings = loop->warnings();
  if (result->stats.samples_dropped > 0)
    result->warnings.push_back(std::to_string(result->stats.samples_dropped) +
                               " samples dropped: the consumer fell behind the servo");
  result->elements = client->tool().rod_model().num_elements;
  result->collide_every_max = client->max_collide_every_used();
  result->refactor_every_max = client->max_refactor_every_used();
  result->budget_changes = client->budget_changes();
  result->summary = std::move(summary);
  if (!options.trace_path.empty()) {
    st = trace.Close();
    if (!st.ok()) return st;
  }
  return core::Status::Ok();
}

}  // namespace pliant::haptics
