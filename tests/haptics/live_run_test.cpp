// The live side of a scene run (live_run.h): a virtual hand that follows a target the UI writes,
// a stop request, and the rod's shape published for the renderer.

#include "pliant/haptics/live_run.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <chrono>
#include <thread>

#include "plate_scene.h"
#include "pliant/haptics/scene_run.h"

namespace pliant::haptics {
namespace {

core::Pose StylusAt(double z_m) {
  core::Pose p;
  p.position_m = Eigen::Vector3d(0, 0, z_m);
  return p;
}

TEST(LiveRun, ShapeFrameCopiesShortRodsAndSubsamplesLongOnesKeepingClampAndTip) {
  core::RodSolution rod;
  for (const int nodes : {2, 11, kMaxShapeNodes, kMaxShapeNodes + 1, 1001}) {
    rod.node_position_m.assign(nodes, Eigen::Vector3d::Zero());
    for (int i = 0; i < nodes; ++i) rod.node_position_m[i] = Eigen::Vector3d(i * 1e-3, 0, 0);
    RodShapeFrame f;
    FillShapeFrame(7, core::Pose(), rod, &f);
    EXPECT_EQ(f.tick, 7);
    ASSERT_LE(f.num_nodes, kMaxShapeNodes) << nodes;
    ASSERT_GE(f.num_nodes, 2) << nodes;
    if (nodes <= kMaxShapeNodes) EXPECT_EQ(f.num_nodes, nodes);
    else EXPECT_GE(f.num_nodes, kMaxShapeNodes / 2) << "subsampling keeps at least half the slots";
    EXPECT_EQ(f.node_position_m[0], rod.node_position_m[0]);
    EXPECT_EQ(f.node_position_m[f.num_nodes - 1], rod.node_position_m[nodes - 1]) << nodes;
    for (int i = 1; i < f.num_nodes; ++i)
      EXPECT_GT(f.node_position_m[i].x(), f.node_position_m[i - 1].x()) << "in order, no repeats";
  }
}

// Virtual time: the hand follows the target the "UI" moves (here the consumer, between ticks);
// pressing into the plate pushes the hand back; stop ends the run on that tick.
TEST(LiveRun, VirtualHandFollowsTheTargetAndStopEndsTheRun) {
  LoadedScene scene = PlateScene(1000.0, 0.0);
  SceneRunOptions options = DefaultRunOptions(scene.spec);
  options.device = DeviceKind::kSimulated;
  LatestValue<LiveTarget> target;
  LiveTarget above;
  above.pose = StylusAt(30e-3);  // tip 10 mm above the plate
  target.Store(above);
  LatestValue<RodShapeFrame> shape;
  std::atomic<bool> stop{false};
  options.live.target = &target;
  options.live.stop = &stop;
  options.live.shape = &shape;
  std::vector<ServoSample> samples;
  RodShapeFrame at_stop;
  options.consumer = [&](const ServoSample& s) {
    samples.push_back(s);
    if (s.tick == 100) {  // press: the stylus 1 mm lower than the tip touching
      LiveTarget press;
      press.pose = StylusAt(19e-3);
      press.buttons = 1;
      target.Store(press);
    }
    if (s.tick == 1499) {
      at_stop = shape.Load();
      stop.store(true);
    }
  };
  SceneRunResult result;
  const StylusScript unused;
  ASSERT_TRUE(RunScene(scene, unused, options, &result).ok());
  // The device never finishes by itself: the run ended on the stop, on the tick it was asked.
  ASSERT_EQ(samples.size(), 1500u);
  EXPECT_EQ(samples[50].buttons, 0u);
  EXPECT_EQ(samples[200].buttons, 1u);
  EXPECT_EQ(samples[50].contacts, 0);
  EXPECT_NEAR(samples[50].pose.position_m.z(), 30e-3, 1e-4) << "at rest at the first target";
  const ServoSample& last = samples.back();
  EXPECT_GT(last.contacts, 0);
  EXPECT_GT(last.force_n.z(), 0.05) << "the plate pushes the hand up";
  EXPECT_TRUE(last.force_n.allFinite());
  // The shape slot holds this tick's rod: clamp at the handle, tip on the plate (bent, not through).
  EXPECT_EQ(at_stop.tick, last.tick + 1) << "tool ticks count from 1";
  ASSERT_EQ(at_stop.num_nodes, 11);
  EXPECT_NEAR((at_stop.node_position_m[0] - last.pose.position_m).norm(), 0.0, 1e-12);
  const Eigen::Vector3d tip = at_stop.node_position_m[10];
  EXPECT_NEAR(tip.z(), 0.0, 0.5e-3) << "tip held near the plate";
  // Pressed straight down the rod hardly shortens; the hand is held off its target instead: the
  // hand spring (300 N/m) balances the plate's force, up to the backdrive friction (0.06 N) and
  // the 1 N s/m of damping at the residual speed.
  const double hand_n = 300.0 * (last.pose.position_m.z() - 19e-3);
  EXPECT_GT(last.pose.position_m.z(), 19.1e-3) << "held off the target";
  EXPECT_NEAR(hand_n, last.force_n.z(), 0.07);
}

// Issue 15 item 3: a GUI moves the target once per frame. The hand must move through those
// targets at the mouse's speed, not jump to each (a 0.67 mm step in one 1 ms tick is a hand
// velocity of 0.67 m/s and 2.7 N through the 4 N s/m hand damper).
TEST(LiveRun, ATargetSteppedAtFrameRateMovesTheHandSmoothlyAndPressesWithoutOvershoot) {
  LoadedScene scene = PlateScene(1000.0, 0.0);
  SceneRunOptions options = DefaultRunOptions(scene.spec);
  options.device = DeviceKind::kSimulated;
  LatestValue<LiveTarget> target;
  LiveTarget t;
  t.pose = StylusAt(30e-3);  // tip 10 mm above the plate
  target.Store(t);
  std::atomic<bool> stop{false};
  options.live.target = &target;
  options.live.stop = &stop;
  constexpr int kFrameTicks = 33;        // 30 frames a second
  constexpr double kSpeed = 0.02;        // 20 mm/s down, a hand's approach
  constexpr double kEnd = 19e-3;         // 1 mm past touching
  std::vector<ServoSample> samples;
  options.consumer = [&](const ServoSample& s) {
    samples.push_back(s);
    if (s.tick % kFrameTicks == 0) {
      const double z = std::max(kEnd, 30e-3 - kSpeed * s.time_s);
      LiveTarget next;
      next.pose = StylusAt(z);
      target.Store(next);
    }
    if (s.tick == 2999) stop.store(true);
  };
  SceneRunResult result;
  const StylusScript unused;
  ASSERT_TRUE(RunScene(scene, unused, options, &result).ok());
  ASSERT_EQ(samples.size(), 3000u);
  // The approach (0.1-0.4 s, in the air): the stylus moves at the hand's speed, without the
  // steps' velocity spikes.
  double vmax = 0.0;
  for (std::size_t k = 100; k < 400; ++k) {
    ASSERT_EQ(samples[k].contacts, 0) << k;
    vmax = std::max(vmax, samples[k].velocity_m_per_s.norm());
  }
  EXPECT_LT(vmax, 1.5 * kSpeed) << "stylus speed during the approach";
  // Held still from 0.55 s on, pressing: the force settles where the hand spring balances it,
  // and never overshoots that by more than 20 %.
  double peak = 0.0, sum = 0.0, sum2 = 0.0;
  int n = 0;
  for (const ServoSample& s : samples) {
    peak = std::max(peak, s.force_n.norm());
    if (s.time_s >= 2.0) {
      const double f = s.force_n.norm();
      sum += f;
      sum2 += f * f;
      ++n;
    }
  }
  const double mean = sum / n;
  const double sd = std::sqrt(std::max(0.0, sum2 / n - mean * mean));
  ASSERT_GT(mean, 0.1) << "pressing";
  EXPECT_LT(sd, 0.05 * mean) << "held still: the force is steady";
  EXPECT_LT(peak, 1.2 * mean) << "the approach overshoots the held force";
}

// Real time: a stop from another thread ends a run whose device never finishes.
TEST(LiveRun, RealTimeStopFromAnotherThreadEndsTheRun) {
  LoadedScene scene = PlateScene(1000.0, 0.0);
  SceneRunOptions options = DefaultRunOptions(scene.spec);
  options.device = DeviceKind::kSimulated;
  options.realtime = true;
  options.try_fifo = false;
  LatestValue<LiveTarget> target;
  LiveTarget above;
  above.pose = StylusAt(30e-3);
  target.Store(above);
  LatestValue<RodShapeFrame> shape;
  std::atomic<bool> stop{false};
  options.live.target = &target;
  options.live.stop = &stop;
  options.live.shape = &shape;
  LatestValue<ServoStats> stats;
  options.live.stats = &stats;
  std::thread ui([&] {
    // Wait until the servo has written a shape, then ask it to stop.
    while (shape.Load().tick < 20) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    stop.store(true);
  });
  SceneRunResult result;
  const StylusScript unused;
  const core::Status st = RunScene(scene, unused, options, &result);
  ui.join();
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_GE(result.summary.ticks(), 20);
  EXPECT_EQ(shape.Load().num_nodes, 11);
  // The stats slot ends holding the loop's final statistics.
  const ServoStats last = stats.Load();
  EXPECT_TRUE(last.realtime);
  EXPECT_FALSE(last.running);
  EXPECT_EQ(last.ticks, result.stats.ticks);
  EXPECT_EQ(last.total.overruns, result.stats.total.overruns);
}

TEST(LiveRun, ALiveTargetNeedsTheSimulatedDevice) {
  LoadedScene scene = PlateScene(1000.0, 0.0);
  SceneRunOptions options = DefaultRunOptions(scene.spec);
  options.device = DeviceKind::kScripted;
  LatestValue<LiveTarget> target;
  options.live.target = &target;
  SceneRunResult result;
  const core::Status st = RunScene(scene, StylusScript(), options, &result);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("live run"), std::string::npos) << st.message();
}

}  // namespace
}  // namespace pliant::haptics
