// The scene's servo client: the mount between stylus and clamp, the passivity limit on the
// materials, the force it hands to the loop, an allocation-free tick, and the budget governor.

#include "pliant/haptics/scene_client.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <memory>

#include "allocation_count.h"
#include "plate_scene.h"
#include "pliant/haptics/safety.h"

namespace pliant::haptics {
namespace {

DeviceSample StylusAt(const Eigen::Vector3d& p, const Eigen::Matrix3d& r = Eigen::Matrix3d::Identity()) {
  DeviceSample s;
  s.pose.position_m = p;
  s.pose.rotation = r;
  return s;
}

TEST(SceneClient, PressingThroughTheMountGivesTheSeriesSpringForce) {
  // The tip pressed 0.1 mm into the plate end-on: the rod is axially rigid next to the contact
  // spring (EA/L = 200 GPa * 0.196 mm^2 / 20 mm ~ 2e6 N/m against K = 1000 N/m), so the force is
  // K * depth to 1e-3 relative, pointing up (+z) onto the hand.
  LoadedScene scene = PlateScene(1000.0, 0.0);
  scene.spec.instrument.mount.position_m = Eigen::Vector3d(0, 0, -5e-3);  // clamp 5 mm below the stylus
  SceneClientDef def;
  def.simulation.filter.kind = core::ForceFilterKind::kNone;
  std::unique_ptr<SceneClient> client;
  ASSERT_TRUE(SceneClient::Create(scene, def, &client).ok());
  EXPECT_TRUE(client->material_limits().empty());  // 1000 N/m is passive on a PHANToM Desktop at 1 kHz
  const double depth = 0.1e-3;
  // Stylus origin such that tip (5 mm mount + 20 mm rod + 0.25 mm radius) sits depth into z = 0.
  const DeviceSample s = StylusAt(Eigen::Vector3d(0, 0, 25e-3 + 0.25e-3 - depth));
  const core::Pose handle = client->HandlePose(s.pose);
  EXPECT_NEAR(handle.position_m.z(), 20e-3 + 0.25e-3 - depth, 1e-15);
  ServoClientOutput out;
  for (int i = 0; i < 5; ++i) client->Tick(s, 1e-3, &out);
  EXPECT_TRUE(out.ok);
  EXPECT_EQ(out.contacts, 1);
  EXPECT_NEAR(out.force_n.z(), 1000.0 * depth, 1e-3 * 1000.0 * depth);
  EXPECT_NEAR(out.force_n.head<2>().norm(), 0.0, 1e-9);
  EXPECT_NEAR(out.tip_position_m.z(), 0.25e-3 - depth, 2e-6);
  EXPECT_TRUE(out.torque_nm.isZero());  // a 3-DOF device gets no torque
}

TEST(SceneClient, MaterialsAreLimitedToWhatTheDeviceRendersPassively) {
  // 5000 N/m is over the PHANToM Desktop's 1480 N/m at 1 kHz: lowered to the passive limit, and
  // reported. At 4 kHz the limit is higher (b > K T / 2: K < 2 b rate), capped by the device's
  // stated maximum.
  LoadedScene scene = PlateScene(5000.0, 0.0);
  SceneClientDef def;
  std::unique_ptr<SceneClient> client;
  ASSERT_TRUE(SceneClient::Create(scene, def, &client).ok());
  ASSERT_EQ(client->material_limits().size(), 1u);
  const MaterialLimit& m = client->material_limits()[0];
  EXPECT_EQ(m.object, "plate");
  EXPECT_EQ(m.stiffness_n_per_m, 5000.0);
  EXPECT_DOUBLE_EQ(m.used_stiffness_n_per_m, MaxPassiveStiffness(scene.spec.device.limits, 1000.0, 0.0));
  EXPECT_LE(m.used_stiffness_n_per_m, scene.spec.device.limits.max_stiffness_n_per_m);
  // Without the limit the material stays as authored.
  def.limit_to_passive = false;
  ASSERT_TRUE(SceneClient::Create(scene, def, &client).ok());
  EXPECT_TRUE(client->material_limits().empty());
}

TEST(SceneClient, TickAllocatesNothingAndSurvivesANonFinitePose) {
  LoadedScene scene = PlateScene(1000.0, 0.5);
  std::unique_ptr<SceneClient> client;
  ASSERT_TRUE(SceneClient::Create(scene, SceneClientDef(), &client).ok());
  ServoClientOutput out;
  client->Tick(StylusAt(Eigen::Vector3d(0, 0, 20.1e-3)), 1e-3, &out);
  const long n = test::CountAllocations([&] {
    for (int i = 0; i < 200; ++i)
      client->Tick(StylusAt(Eigen::Vector3d(1e-5 * i, 0, 20.1e-3 - 1e-6 * i)), 1e-3, &out);
  });
  EXPECT_EQ(n, 0);
  EXPECT_GT(out.contacts, 0);
  // A NaN pose: the core step flags the tick and renders no force; the client says so.
  client->Tick(StylusAt(Eigen::Vector3d(std::nan(""), 0, 0)), 1e-3, &out);
  EXPECT_TRUE(out.force_n.allFinite());
  EXPECT_NE(out.flags, 0u);
}

TEST(SceneClient, BudgetRuleClimbsOverBudgetStepsDownBelowAQuarterAndHoldsBetween) {
  const double budget = 500e3;  // ns
  EXPECT_EQ(NextBudgetLevel(0, 4, 40e3, budget), 0) << "well under budget at the scene's settings";
  EXPECT_EQ(NextBudgetLevel(0, 4, 500e3, budget), 0) << "exactly the budget is not over it";
  EXPECT_EQ(NextBudgetLevel(0, 4, 500.001e3, budget), 1);
  EXPECT_EQ(NextBudgetLevel(3, 4, 900e3, budget), 3) << "no rung above the top";
  EXPECT_EQ(NextBudgetLevel(2, 4, 124.9e3, budget), 1) << "below a quarter: one rung down";
  EXPECT_EQ(NextBudgetLevel(2, 4, 125e3, budget), 2) << "a quarter holds (hysteresis)";
  EXPECT_EQ(NextBudgetLevel(2, 4, 300e3, budget), 2);
  EXPECT_EQ(NextBudgetLevel(0, 1, 1e9, budget), 0) << "a one-rung ladder never moves";
}

TEST(SceneClient, BudgetGovernorClimbsItsLadderWhenAlwaysOverBudget) {
  // A budget of 1e-9 of the period (1 ps) is always exceeded: the interval doubles every window
  // up to the cap.
  LoadedScene scene = PlateScene(1000.0, 0.0);
  SceneClientDef def;
  def.adaptive_budget = true;
  def.budget_fraction = 1e-9;
  def.budget_window_ticks = 10;
  def.max_collide_every = 8;
  std::unique_ptr<SceneClient> client;
  ASSERT_TRUE(SceneClient::Create(scene, def, &client).ok());
  ServoClientOutput out;
  for (int i = 0; i < 100; ++i) client->Tick(StylusAt(Eigen::Vector3d(0, 0, 20.1e-3)), 1e-3, &out);
  EXPECT_EQ(client->collide_every(), 8);  // 1 -> 2 -> 4 -> 8 in three windows, then capped
  EXPECT_EQ(client->max_collide_every_used(), 8);
  EXPECT_EQ(client->budget_changes(), 3);
  EXPECT_LT(client->tool().full_updates(), 40);
  // (Staying put under budget is the rule's business, tested on synthetic costs below: a real
  // tick's wall time can exceed any budget when the thread is preempted.)
  // The co-rotational model climbs the re-factoring interval first (5, then 20), then collides
  // less often: six rungs from (collide 1, refactor 1) to (8, 20).
  def.budget_fraction = 1e-9;
  def.simulation.model = core::ToolModelKind::kCorotational;
  ASSERT_TRUE(SceneClient::Create(scene, def, &client).ok());
  for (int i = 0; i < 10; ++i) client->Tick(StylusAt(Eigen::Vector3d(0, 0, 20.1e-3)), 1e-3, &out);
  EXPECT_EQ(client->refactor_every(), 5);
  EXPECT_EQ(client->collide_every(), 1);
  for (int i = 0; i < 10; ++i) client->Tick(StylusAt(Eigen::Vector3d(0, 0, 20.1e-3)), 1e-3, &out);
  EXPECT_EQ(client->refactor_every(), 20);
  EXPECT_EQ(client->collide_every(), 1);
  for (int i = 0; i < 100; ++i) client->Tick(StylusAt(Eigen::Vector3d(0, 0, 20.1e-3)), 1e-3, &out);
  EXPECT_EQ(client->refactor_every(), 20);
  EXPECT_EQ(client->collide_every(), 8);
  EXPECT_EQ(client->budget_changes(), 5);
  EXPECT_TRUE(out.force_n.allFinite());
  // Bad governor settings are named.
  def.budget_fraction = 0.0;
  EXPECT_NE(SceneClient::Create(scene, def, &client).message().find("budget"), std::string::npos);
}

}  // namespace
}  // namespace pliant::haptics
