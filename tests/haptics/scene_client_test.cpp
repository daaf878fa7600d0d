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

TEST(SceneClient, BudgetGovernorGetsTheLadderTheBudgetAndTheRodsElements) {
  // The client hands the governor (budget_governor.h, tested on synthetic costs there) its budget
  // (fraction x period), this scene's ladder and the rod's element count, and feeds it every tick.
  LoadedScene scene = PlateScene(1000.0, 0.0);
  SceneClientDef def;
  def.adaptive_budget = true;
  def.budget_fraction = 0.5;
  def.max_collide_every = 8;
  std::unique_ptr<SceneClient> client;
  ASSERT_TRUE(SceneClient::Create(scene, def, &client).ok());
  const BudgetGovernorDef& g = client->governor().def();
  EXPECT_DOUBLE_EQ(g.budget_ns, 0.5e6);
  EXPECT_EQ(g.elements, client->tool().rod_model().num_elements);
  ASSERT_EQ(g.num_rungs, 4);  // linear: collide every 1, 2, 4, 8
  for (int r = 0; r < 4; ++r) EXPECT_EQ(g.rungs[r].collide_every, 1 << r);
  EXPECT_EQ(client->governor().rung(), 0) << "a 20 mm rod's seed is well within 0.5 ms";
  ServoClientOutput out;
  for (int i = 0; i < 20; ++i) client->Tick(StylusAt(Eigen::Vector3d(0, 0, 20.1e-3)), 1e-3, &out);
  EXPECT_EQ(client->governor().ticks(), 20);
  EXPECT_TRUE(client->governor().observed(client->governor().rung()));
  EXPECT_TRUE(std::isfinite(client->governor().Predict(0)));
  // The co-rotational ladder re-factors less often first: (1, 1) (1, 5) (1, 20) (2, 20) (4, 20) (8, 20).
  def.simulation.model = core::ToolModelKind::kCorotational;
  ASSERT_TRUE(SceneClient::Create(scene, def, &client).ok());
  EXPECT_EQ(client->governor().def().num_rungs, 6);
  EXPECT_EQ(client->governor().def().rungs[2].collide_every, 1);
  EXPECT_EQ(client->governor().def().rungs[5].collide_every, 8);
}

TEST(SceneClient, BudgetGovernorStartsAtTheTopWhenEvenItsSeedIsOverBudget) {
  // A budget of 1e-9 of the period (1 ps) is under every rung's seed: the client starts at the top
  // rung (collide every 8) and stays there; no tick can move it.
  LoadedScene scene = PlateScene(1000.0, 0.0);
  SceneClientDef def;
  def.adaptive_budget = true;
  def.budget_fraction = 1e-9;
  def.max_collide_every = 8;
  std::unique_ptr<SceneClient> client;
  ASSERT_TRUE(SceneClient::Create(scene, def, &client).ok());
  EXPECT_EQ(client->collide_every(), 8);
  ServoClientOutput out;
  for (int i = 0; i < 100; ++i) {
    client->Tick(StylusAt(Eigen::Vector3d(0, 0, 20.1e-3)), 1e-3, &out);
    EXPECT_EQ(out.budget_level, 3);
  }
  EXPECT_EQ(client->collide_every(), 8);
  EXPECT_EQ(client->max_collide_every_used(), 8);
  EXPECT_EQ(client->budget_changes(), 0);
  EXPECT_LE(client->tool().full_updates(), 13);
  // Reset starts there again.
  client->Reset();
  EXPECT_EQ(client->collide_every(), 8);
  // The co-rotational model's top rung: re-factor every 20 iterations, collide every 8 ticks.
  def.simulation.model = core::ToolModelKind::kCorotational;
  ASSERT_TRUE(SceneClient::Create(scene, def, &client).ok());
  for (int i = 0; i < 10; ++i) client->Tick(StylusAt(Eigen::Vector3d(0, 0, 20.1e-3)), 1e-3, &out);
  EXPECT_EQ(client->refactor_every(), 20);
  EXPECT_EQ(client->collide_every(), 8);
  EXPECT_EQ(client->budget_changes(), 0);
  EXPECT_TRUE(out.force_n.allFinite());
  // Bad governor settings are named.
  def.budget_fraction = 0.0;
  EXPECT_NE(SceneClient::Create(scene, def, &client).message().find("budget"), std::string::npos);
  def.budget_fraction = 0.5;
  def.governor.down_hold_ticks = 0;
  EXPECT_NE(SceneClient::Create(scene, def, &client).message().find("down_hold_ticks"), std::string::npos);
}

TEST(SceneClient, BudgetGovernorTickAllocatesNothing) {
  LoadedScene scene = PlateScene(1000.0, 0.5);
  SceneClientDef def;
  def.adaptive_budget = true;
  std::unique_ptr<SceneClient> client;
  ASSERT_TRUE(SceneClient::Create(scene, def, &client).ok());
  ServoClientOutput out;
  client->Tick(StylusAt(Eigen::Vector3d(0, 0, 20.1e-3)), 1e-3, &out);
  const long n = test::CountAllocations([&] {
    for (int i = 0; i < 200; ++i)
      client->Tick(StylusAt(Eigen::Vector3d(1e-5 * i, 0, 20.1e-3 - 1e-6 * i)), 1e-3, &out);
  });
  EXPECT_EQ(n, 0);
}

TEST(SceneClient, RecordedBudgetScheduleReplacesTheGovernor) {
  // A replay of a governed run: tick k runs at the rung the recording kept for it, the last rung
  // past the schedule's end; the governor does not run.
  LoadedScene scene = PlateScene(1000.0, 0.0);
  SceneClientDef def;
  def.budget_schedule = {0, 0, 3, 3, 1};
  std::unique_ptr<SceneClient> client;
  ASSERT_TRUE(SceneClient::Create(scene, def, &client).ok());
  ServoClientOutput out;
  const int want[] = {0, 0, 3, 3, 1, 1, 1};
  for (int k : want) {
    client->Tick(StylusAt(Eigen::Vector3d(0, 0, 20.1e-3)), 1e-3, &out);
    EXPECT_EQ(out.budget_level, k);
  }
  EXPECT_EQ(client->tool().def().collide_every, 2);
  EXPECT_EQ(client->budget_changes(), 0);
  EXPECT_EQ(client->governor().ticks(), 0);
  // With the governor on, or with a rung this ladder does not have: refused.
  def.adaptive_budget = true;
  EXPECT_NE(SceneClient::Create(scene, def, &client).message().find("schedule"), std::string::npos);
  def.adaptive_budget = false;
  def.budget_schedule = {0, 4};
  EXPECT_NE(SceneClient::Create(scene, def, &client).message().find("rung 4"), std::string::npos);
}

}  // namespace
}  // namespace pliant::haptics
