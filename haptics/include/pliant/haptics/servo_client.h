#pragma once
/// \file servo_client.h
/// What the servo loop (servo_loop.h) runs every tick, and what it publishes about each tick.
/// The loop owns timing, the device and safety; the client owns the simulation (the tool and the
/// scene, tool_step.h in core). Keeping them apart lets the loop's tests drive safety with a tiny
/// client and lets the scene tick be benchmarked without a thread.

#include <Eigen/Core>
#include <array>
#include <cstdint>

#include "pliant/core/rod_solution.h"
#include "pliant/haptics/device.h"

namespace pliant::haptics {

/// Pressing contacts a tick reports individually (the strongest first); the rest are counted only.
constexpr int kMaxSampleContacts = 4;

/// One pressing contact of a tick, for scoring and the recording (which object and triangle the
/// rod pressed, where and how hard). Fixed size.
struct SampleContact {
  std::int32_t object = -1;    ///< index into the scene's objects; -1: unknown or unused slot.
  std::int32_t triangle = -1;  ///< triangle of that object's (loaded) mesh; -1: unknown.
  float normal_force_n = 0.0f;  ///< normal force on the rod (N), > 0; 0: unused slot.
  float penetration_m = 0.0f;   ///< depth at the solved shape (m).
  float arc_length_m = 0.0f;    ///< rest arc length of the contact from the clamp (m).
  Eigen::Vector3f point_m = Eigen::Vector3f::Zero();  ///< point on the mesh surface, world (m).
};

/// What the simulation computed in one tick (world frame).
struct ServoClientOutput {
  Eigen::Vector3d force_n = Eigen::Vector3d::Zero();     ///< force to render on the hand (N).
  Eigen::Vector3d torque_nm = Eigen::Vector3d::Zero();   ///< torque to render (N m); 3-DOF devices ignore it.
  Eigen::Vector3d tip_position_m = Eigen::Vector3d::Zero();  ///< rod tip, world (m).
  int contacts = 0;                  ///< contacts pressing this tick.
  double max_penetration_m = 0.0;    ///< deepest contact this tick (m), 0 without contact.
  /// The strongest min(contacts, kMaxSampleContacts) pressing contacts, strongest first.
  std::array<SampleContact, kMaxSampleContacts> contact{};
  bool full_update = true;           ///< false: an approximate (intermediate-model) tick.
  /// Rung of the budget governor's ladder this tick ran at (0: the scene's own settings).
  std::uint8_t budget_level = 0;
  std::uint32_t flags = 0;           ///< client warning bits (core flags); non-zero is counted.
  std::int64_t collision_ns = 0;     ///< the tool tick's collision cost (ns), for the benchmark.
  std::int64_t solve_ns = 0;         ///< the rest of the tool tick (ns).
  /// The client's own guard found its state implausible (core kContactFlagImplausible): a fault.
  bool implausible = false;
  /// The largest force the scene can physically produce (N, core::PhysicalForceBound); a request
  /// above it is a fault (kSafetyImplausibleForce). 0: no bound.
  double force_bound_n = 0.0;
  bool ok = true;                    ///< false: the client could not compute a force (zero it).
};

/// The simulation side of the servo tick. Tick() is called from the servo thread: it must allocate
/// nothing, lock nothing, do no I/O and throw nothing.
class ServoClient {
 public:
  virtual ~ServoClient() = default;
  /// One tick with the device sample of this tick and the servo period `dt_s` (s).
  virtual void Tick(const DeviceSample& sample, double dt_s, ServoClientOutput* out) noexcept = 0;
};

/// Fixed-size record of one tick, published through the loop's wait-free queues (for the recorder
/// and the trace) and its latest-value slot (for the renderer).
struct ServoSample {
  std::int64_t tick = 0;       ///< tick index from 0.
  double time_s = 0.0;         ///< time of the tick (virtual or monotonic since start, s).
  core::Pose pose;             ///< stylus pose read this tick (world <- stylus).
  Eigen::Vector3d velocity_m_per_s = Eigen::Vector3d::Zero();
  std::uint32_t buttons = 0;
  Eigen::Vector3d client_force_n = Eigen::Vector3d::Zero();  ///< what the simulation asked for (N).
  Eigen::Vector3d force_n = Eigen::Vector3d::Zero();         ///< what was commanded after safety (N).
  Eigen::Vector3d torque_nm = Eigen::Vector3d::Zero();       ///< commanded torque after safety (N m).
  Eigen::Vector3d tip_position_m = Eigen::Vector3d::Zero();
  int contacts = 0;
  double max_penetration_m = 0.0;
  std::array<SampleContact, kMaxSampleContacts> contact{};  ///< as ServoClientOutput::contact.
  bool full_update = true;
  std::uint8_t budget_level = 0;     ///< as ServoClientOutput::budget_level.
  double force_scale = 1.0;          ///< safety ramp times the user force scale this tick, [0, 1].
  std::uint32_t safety_events = 0;   ///< SafetyEvent bits raised this tick (safety.h).
  std::uint32_t device_error = 0;    ///< DeviceError bits read this tick.
  std::int64_t tick_cost_ns = 0;     ///< wall time of the tick's work (ns).
  std::int64_t collision_ns = 0;     ///< of it, the tool tick's collision (ns; ServoClientOutput).
  std::int64_t solve_ns = 0;         ///< of it, the rest of the tool tick (ns).
  std::int64_t period_ns = 0;        ///< wall time since the previous tick started (ns); 0 in virtual time.
};

}  // namespace pliant::haptics
