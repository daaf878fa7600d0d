// MachineThreads (haptics/parallel_for.h): the threads behind core::ParallelFor. Every item runs
// exactly once, an item's exception reaches the caller after all threads stop, and a distance
// field baked on them is the in-order bake to the bit.

#include "pliant/haptics/parallel_for.h"

#include <gtest/gtest.h>

#include <atomic>
#include <random>
#include <stdexcept>
#include <vector>

#include "../core/procedural_meshes.h"
#include "pliant/core/distance_field.h"
#include "pliant/core/rod_collision.h"

namespace pliant::haptics {
namespace {

TEST(MachineThreads, RunsEveryItemExactlyOnce) {
  for (int count : {0, 1, 2, 7, 1000}) {
    std::vector<std::atomic<int>> runs(count);
    MachineThreads()(count, [&](int i) { runs[i]++; });
    for (int i = 0; i < count; ++i) EXPECT_EQ(runs[i].load(), 1) << count << " items, item " << i;
  }
}

TEST(MachineThreads, AnItemsExceptionReachesTheCaller) {
  // A thrown item must not terminate the program from a worker thread: the call rethrows it once
  // every thread has joined (items taken after the failure are skipped).
  std::atomic<int> ran{0}, finished{0};
  try {
    MachineThreads()(200, [&](int i) {
      ++ran;
      if (i == 3) throw std::runtime_error("item 3");
      ++finished;
    });
    ADD_FAILURE() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "item 3");
  }
  const int when_returned = ran.load();
  EXPECT_GE(when_returned, 4);  // items are taken in order: 0..3 ran before item 3 threw
  EXPECT_LE(when_returned, 200);
  // Every item that started had finished when the call returned (the threads were joined):
  // all but the one that threw.
  EXPECT_EQ(finished.load(), when_returned - 1);
}

TEST(MachineThreads, AFieldBakedOnThemIsTheInOrderBakeToTheBit) {
  constexpr double kMm = 1e-3;
  core::CollisionBody body;
  ASSERT_TRUE(core::MakeCollisionBody(core::test::Icosphere(4, 3 * kMm), true, &body).ok());
  core::DistanceFieldOptions o;
  o.voxel_m = 0.1 * kMm;
  o.band_m = 0.3 * kMm;
  core::DistanceField serial, threaded;
  ASSERT_TRUE(core::DistanceField::Bake(body.mesh, body.bvh, o, &serial).ok());
  ASSERT_TRUE(core::DistanceField::Bake(body.mesh, body.bvh, o, &threaded, MachineThreads()).ok());
  ASSERT_EQ(threaded.num_samples(), serial.num_samples());
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-3.4 * kMm, 3.4 * kMm);
  for (int i = 0; i < 20000; ++i) {
    const Eigen::Vector3d p(u(rng), u(rng), u(rng));
    core::DistanceSample a, b;
    ASSERT_EQ(serial.Sample(p, &a, true), threaded.Sample(p, &b, true)) << i;
    ASSERT_EQ(a.distance_m, b.distance_m) << i;
    ASSERT_EQ(a.normal, b.normal) << i;
    ASSERT_EQ(a.triangle, b.triangle) << i;
  }
}

}  // namespace
}  // namespace pliant::haptics
