#pragma once
/// \file live_run.h
/// What an interactive front end exchanges with a real-time run, all wait-free: the hand's target
/// pose the user steers (a mouse/keyboard virtual stylus driving the simulated device), a stop
/// request, and the rod's deformed shape for drawing. The servo tick only reads the target and
/// writes the shape (a fixed-size seqlock copy each); the renderer never blocks it.
#include <array>
#include <atomic>
#include <cstdint>

#include <Eigen/Core>

#include "pliant/core/rod_solution.h"
#include "pliant/haptics/servo_loop.h"
#include "pliant/haptics/spsc_queue.h"

namespace pliant::haptics {

/// The pose a live user wants the stylus at (world <- stylus) and the buttons held.
struct LiveTarget {
  core::Pose pose;            ///< world <- stylus target (m).
  std::uint32_t buttons = 0;  ///< bit i: button i held.
};

/// Largest number of rod nodes a shape frame carries; a longer rod is drawn through every k-th
/// node (k = ceil((nodes - 1) / (kMaxShapeNodes - 1))) and always its tip.
inline constexpr int kMaxShapeNodes = 128;

/// The rod as the last tick left it, for drawing (plain data; LatestValue-safe).
struct RodShapeFrame {
  std::int64_t tick = -1;     ///< servo tick that wrote it (-1: none yet).
  core::Pose handle;          ///< world <- handle (the clamp).
  int num_nodes = 0;          ///< nodes in node_position_m, <= kMaxShapeNodes.
  std::array<Eigen::Vector3d, kMaxShapeNodes> node_position_m{};  ///< world (m), clamp first.
};

/// Fills `frame` from a solved rod (clamp first, tip last; subsampled when longer). Allocation-free.
void FillShapeFrame(std::int64_t tick, const core::Pose& handle, const core::RodSolution& rod,
                    RodShapeFrame* frame) noexcept;

/// The live side of a scene run (SceneRunOptions::live). Pointers are not owned and must outlive
/// the run; any may be null.
struct LiveRun {
  /// DeviceKind::kSimulated: the virtual hand follows this target instead of the script, and the
  /// device never finishes (the run ends on `stop`, max_ticks or the scenario's time limit).
  const LatestValue<LiveTarget>* target = nullptr;
  /// Real time: set to true to end the run (checked by the draining thread every 2 ms).
  const std::atomic<bool>* stop = nullptr;
  /// Written by the servo tick with the rod's shape (SceneClientDef::shape_out).
  LatestValue<RodShapeFrame>* shape = nullptr;
  /// Real time: the loop's own statistics (rate, jitter, overruns, SCHED_FIFO), copied here by
  /// the draining thread every 2 ms and once at the end (never by the tick).
  LatestValue<ServoStats>* stats = nullptr;
};

}  // namespace pliant::haptics
