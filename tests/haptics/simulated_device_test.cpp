// The simulated PHANToM Desktop: hand tracking against the closed-form ramp lag, the equilibrium
// shift of a device force, encoder quantisation, Coulomb friction, end-stops, the passivity limit
// of a sampled virtual wall (b > K T / 2), determinism and allocation-free Read/Write.

#include "pliant/haptics/simulated_device.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "allocation_count.h"

namespace pliant::haptics {
namespace {

StylusScript Script(const std::string& text) {
  StylusScript s;
  const core::Status st = ParseStylusScriptText(text, "test.json", &s);
  EXPECT_TRUE(st.ok()) << st.message();
  return s;
}

// Hold still at `p` for `t` seconds (m, s).
StylusScript HoldAt(const Eigen::Vector3d& p, double t) {
  char buf[256];
  std::snprintf(buf, sizeof buf,
                R"({"schema": 1, "start": {"position": [%.17g, %.17g, %.17g]},
                    "segments": [{"type": "hold", "duration": %.17g}]})",
                p.x(), p.y(), p.z(), t);
  return Script(buf);
}

TEST(SimulatedDevice, DefaultDampingIsThePassivityDampingOfTheDataSheet) {
  // b = K_max T / 2 = 1480 N/m * 1 ms / 2.
  SimulatedDeviceDef def;
  EXPECT_DOUBLE_EQ(SimulatedDeviceDamping(def), 0.74);
  EXPECT_TRUE(ValidateSimulatedDeviceDef(def).ok());
  def.tip_mass_kg = 0;
  EXPECT_EQ(ValidateSimulatedDeviceDef(def).message(), "simulated device: \"tip_mass\" must be > 0 (got 0)");
  def = SimulatedDeviceDef();
  def.substep_s = 0.01;
  EXPECT_EQ(ValidateSimulatedDeviceDef(def).message(), "simulated device: \"substep\" must be in (0, 0.001] s (got 0.01)");
  def = SimulatedDeviceDef();
  def.limits.peak_force_n = -1;
  EXPECT_FALSE(ValidateSimulatedDeviceDef(def).ok());
}

TEST(SimulatedDevice, FreeHandRampLagMatchesTheClosedForm) {
  // The hand target moves at v along x; the hand damper acts on the relative velocity, so in the
  // steady state K_h e = b v + F_c: e = (0.74 * 0.05 + 0.06) / 300 = 0.3233 mm. The semi-implicit
  // Euler step samples x after the substep's advance, which shifts the measured lag by v h.
  const SimulatedDeviceDef def;
  SimulatedDevice dev(def, Script(R"({"schema": 1, "start": {"position": [-0.02, 0, 0]}, "segments": [
      {"type": "hold", "duration": 0.2},
      {"type": "move", "to": [0.03, 0, 0], "duration": 1.0, "interpolation": "linear"}]})"));
  const double v = 0.05;
  DeviceSample s;
  for (int k = 1; k <= 1000; ++k) dev.Read(k * 1e-3, &s);  // t = 1.0 s: 0.8 s into the ramp
  // Transient: the hand mode has omega = sqrt(300 / 0.045) = 81.6 rad/s and damping ratio
  // (4 + 0.74) / (2 sqrt(300 * 0.045)) = 0.645: it decays as exp(-52.6 t), e^-42 after 0.8 s.
  const double lag = dev.hand_target_m().x() - dev.true_position_m().x();
  const double expected = (0.74 * v + 0.06) / 300.0;
  EXPECT_NEAR(lag, expected - v * def.substep_s, 1e-9);
  EXPECT_NEAR(dev.true_velocity_m_per_s().x(), v, 1e-9);
  EXPECT_NEAR(dev.true_position_m().y(), 0.0, 1e-15);
  std::printf("ramp lag at 50 mm/s: %.4f mm (closed form %.4f mm - v h)\n", lag * 1e3, expected * 1e3);
}

TEST(SimulatedDevice, DeviceForceShiftsTheEquilibriumByFOverK) {
  SimulatedDeviceDef def;
  def.backdrive_friction_n = 0;  // no dead band: the equilibrium is unique
  const Eigen::Vector3d x_h(0.01, 0.0, 0.02);
  SimulatedDevice dev(def, HoldAt(x_h, 5.0));
  const Eigen::Vector3d f(0.0, 0.3, -0.15);
  DeviceSample s;
  for (int k = 1; k <= 1000; ++k) {
    dev.Write(f, Eigen::Vector3d::Zero());
    dev.Read(k * 1e-3, &s);
  }
  // x = x_h + F / K_h (1 mm, -0.5 mm); the transient decays as exp(-52.6 t), e^-52 after 1 s.
  const Eigen::Vector3d expected = x_h + f / def.hand_stiffness_n_per_m;
  EXPECT_LT((dev.true_position_m() - expected).norm(), 1e-12);
  // The reported position is that, quantised: within half a step per axis.
  for (int i = 0; i < 3; ++i) EXPECT_LE(std::abs(s.pose.position_m[i] - expected[i]), 0.5 * 0.023e-3 + 1e-15);
}

TEST(SimulatedDevice, ReportedPositionIsQuantisedToTheEncoderStep) {
  const SimulatedDeviceDef def;
  const double q = def.limits.position_resolution_m;
  SimulatedDevice dev(def, Script(R"({"schema": 1, "start": {"position": [0, 0, 0]}, "segments": [
      {"type": "move", "to": [0.001, 0, 0], "duration": 2.0, "interpolation": "linear"}]})"));
  DeviceSample s;
  double prev = 0.0;
  int steps = 0;
  for (int k = 1; k <= 2500; ++k) {
    dev.Read(k * 1e-3, &s);
    const double x = s.pose.position_m.x();
    // A multiple of 0.023 mm (to rounding of x / q).
    EXPECT_NEAR(x / q, std::round(x / q), 1e-9);
    // At 0.5 mm/s the encoder advances at most one step per 1 ms tick (0.5 um per tick).
    const double d = std::abs(x - prev);
    EXPECT_TRUE(d < 1e-15 || std::abs(d - q) < 1e-15) << d;
    steps += d > 0;
    prev = x;
  }
  // The true position ends within F_c / K_h = 0.2 mm of 1 mm (friction dead band): the
  // quantised value is within half a step of the true one.
  EXPECT_LE(std::abs(s.pose.position_m.x() - dev.true_position_m().x()), 0.5 * q + 1e-15);
  EXPECT_GE(steps, static_cast<int>((0.001 - 0.06 / 300.0) / q) - 1);
}

TEST(SimulatedDevice, CoulombFrictionHoldsTheStylusBelowBreakaway) {
  const SimulatedDeviceDef def;  // F_c = 0.06 N, K_h = 300 N/m: breakaway at 0.2 mm of hand offset
  {
    // A hand offset of 0.1 mm pulls with 0.03 N (+ 4 N s/m * 0.1 mm/s while moving): it sticks.
    SimulatedDevice dev(def, Script(R"({"schema": 1, "start": {"position": [0, 0, 0]}, "segments": [
        {"type": "move", "to": [0.0001, 0, 0], "duration": 1.0, "interpolation": "linear"},
        {"type": "hold", "duration": 1.0}]})"));
    DeviceSample s;
    for (int k = 1; k <= 2000; ++k) dev.Read(k * 1e-3, &s);
    EXPECT_EQ(dev.true_position_m(), Eigen::Vector3d::Zero());  // exactly: the projection sticks
    EXPECT_EQ(dev.true_velocity_m_per_s(), Eigen::Vector3d::Zero());
  }
  {
    // 1 mm pulls with 0.3 N: it slides and stops where the spring no longer beats friction,
    // inside the dead band |x_h - x| <= F_c / K_h = 0.2 mm.
    SimulatedDevice dev(def, Script(R"({"schema": 1, "start": {"position": [0, 0, 0]}, "segments": [
        {"type": "move", "to": [0.001, 0, 0], "duration": 0.2, "interpolation": "linear"},
        {"type": "hold", "duration": 2.0}]})"));
    DeviceSample s;
    for (int k = 1; k <= 2200; ++k) dev.Read(k * 1e-3, &s);
    const double gap = 0.001 - dev.true_position_m().x();
    EXPECT_LE(std::abs(gap), 0.06 / 300.0 + 1e-12);
    EXPECT_GT(dev.true_position_m().x(), 0.0005);
    EXPECT_EQ(dev.true_velocity_m_per_s(), Eigen::Vector3d::Zero());  // at rest, stuck
    std::printf("friction: stopped %.4f mm short of the hand (dead band 0.2 mm)\n", gap * 1e3);
  }
}

TEST(SimulatedDevice, WorkspaceEndStopClampsThePosition) {
  const SimulatedDeviceDef def;
  SimulatedDevice dev(def, Script(R"({"schema": 1, "start": {"position": [0.07, 0, 0]}, "segments": [
      {"type": "move", "to": [0.2, 0, 0], "duration": 0.5}, {"type": "hold", "duration": 0.5}]})"));
  DeviceSample s;
  for (int k = 1; k <= 1000; ++k) dev.Read(k * 1e-3, &s);
  EXPECT_EQ(dev.true_position_m().x(), def.limits.workspace_max_m.x());  // 80 mm
  EXPECT_EQ(dev.true_velocity_m_per_s().x(), 0.0);
  EXPECT_NEAR(s.pose.position_m.x(), 0.08, 0.5 * 0.023e-3);
}

TEST(SimulatedDevice, ForcesAboveThePeakAreClippedAndNonFiniteOnesRejected) {
  SimulatedDevice dev(SimulatedDeviceDef(), HoldAt(Eigen::Vector3d::Zero(), 1.0));
  dev.Write(Eigen::Vector3d(0, 0, 10.0), Eigen::Vector3d::Zero());
  EXPECT_EQ(dev.force_clips(), 1);
  dev.Write(Eigen::Vector3d(0, NAN, 0), Eigen::Vector3d::Zero());
  EXPECT_EQ(dev.rejected_forces(), 1);
  DeviceSample s;
  dev.Read(0.01, &s);
  EXPECT_TRUE(s.pose.position_m.allFinite());
}

TEST(SimulatedDevice, ScriptFaultsShowOnTheSample) {
  SimulatedDevice dev(SimulatedDeviceDef(), Script(R"({"schema": 1, "start": {"position": [0, 0, 0]}, "segments": [
      {"type": "fault", "kind": "device_error", "duration": 0.01},
      {"type": "fault", "kind": "nan_pose", "duration": 0.01},
      {"type": "hold", "duration": 0.01}]})"));
  DeviceSample s;
  dev.Read(0.005, &s);
  EXPECT_EQ(s.error, kDeviceErrorInjected);
  dev.Read(0.015, &s);
  EXPECT_EQ(s.error, kDeviceErrorNone);
  EXPECT_TRUE(std::isnan(s.pose.position_m.x()));
  dev.Read(0.025, &s);
  EXPECT_TRUE(s.pose.position_m.allFinite());
  EXPECT_FALSE(dev.finished());
  dev.Read(0.031, &s);
  EXPECT_TRUE(dev.finished());
}

// A one-sided virtual wall z >= 0 of stiffness K rendered at 1 kHz from the sampled position and
// held (zero-order hold) until the next tick; the hand pushes 2 mm into it and holds. Returns the
// peak-to-peak of the true z over [t0, t0 + 0.5 s] for t0 = 0.5 s and t0 = 2.5 s.
struct WallRun {
  double early_p2p = 0, late_p2p = 0;
};
WallRun RunWall(const SimulatedDeviceDef& def, double k_wall) {
  SimulatedDevice dev(def, Script(R"({"schema": 1, "start": {"position": [0, 0, 0.001]}, "segments": [
      {"type": "move", "to": [0, 0, -0.002], "duration": 0.1, "interpolation": "linear"},
      {"type": "hold", "duration": 3.0}]})"));
  DeviceSample s;
  WallRun r;
  double lo[2] = {1e9, 1e9}, hi[2] = {-1e9, -1e9};
  for (int k = 1; k <= 3000; ++k) {
    const double t = k * 1e-3;
    dev.Read(t, &s);
    const double z = s.pose.position_m.z();
    dev.Write(Eigen::Vector3d(0, 0, z < 0 ? -k_wall * z : 0.0), Eigen::Vector3d::Zero());
    const int w = t > 0.5 && t <= 1.0 ? 0 : (t > 2.5 ? 1 : -1);
    if (w >= 0) {
      lo[w] = std::min(lo[w], dev.true_position_m().z());
      hi[w] = std::max(hi[w], dev.true_position_m().z());
    }
  }
  r.early_p2p = hi[0] - lo[0];
  r.late_p2p = hi[1] - lo[1];
  return r;
}

TEST(SimulatedDevice, SampledVirtualWallBuzzesAboveThePassivityLimitAndSettlesBelow) {
  // Isolate the device damping b: no hand damper, no friction, no quantisation (each adds
  // dissipation or its own limit cycle). Passivity (Colgate and Schenkel 1997): b > K T / 2, i.e.
  // K < 2 b / T = 1480 N/m. With m / (b T) = 61 the stability boundary of the coupled mass is
  // close to that passivity bound (Gillespie and Cutkosky 1996).
  SimulatedDeviceDef def;
  def.hand_damping_n_s_per_m = 0;
  def.backdrive_friction_n = 0;
  def.quantize_position = false;
  const double k_max = 2 * SimulatedDeviceDamping(def) / 1e-3;
  ASSERT_DOUBLE_EQ(k_max, 1480.0);

  const WallRun soft = RunWall(def, 0.5 * k_max);
  const WallRun stiff = RunWall(def, 2.0 * k_max);
  // Below: the contact mode decays at (b - K T / 2) / (2 m) = 4.1 1/s, so 2 s later the
  // oscillation is e^-8 = 3e-4 of the early one; 1e-2 leaves room for the hand spring's mode.
  EXPECT_LT(soft.late_p2p, 1e-2 * soft.early_p2p);
  // Above: the wall injects energy (net damping b - K T / 2 = -0.74 N s/m); the one-sided wall turns
  // the growth into a limit cycle that bounces off the surface (buzz): it does not decay and its
  // amplitude is macroscopic (> 0.1 mm).
  EXPECT_GT(stiff.late_p2p, stiff.early_p2p * 0.5);
  EXPECT_GT(stiff.late_p2p, 1e-4);

  // Measure the boundary: bisect on K between settling and not settling (late < early / 10).
  double lo = 0.5 * k_max, hi = 2.0 * k_max;
  for (int i = 0; i < 10; ++i) {
    const double mid = 0.5 * (lo + hi);
    const WallRun r = RunWall(def, mid);
    (r.late_p2p < 0.1 * r.early_p2p ? lo : hi) = mid;
  }
  std::printf("virtual wall stability boundary: %.0f N/m (passivity bound 2 b / T = %.0f N/m)\n", lo, k_max);
  // The boundary of the coupled system sits near the passivity bound (the bound is sufficient;
  // the hand spring and the mass move it by a few percent): within 20 %.
  EXPECT_GT(lo, 0.8 * k_max);
  EXPECT_LT(lo, 1.2 * k_max);
}

TEST(SimulatedDevice, HandDampingRaisesTheStableWallStiffness) {
  // A held hand adds its damper to b: 2 (b + B_h) / T = 9480 N/m, so the wall that buzzed at
  // 2 K_max = 2960 N/m settles in the hand (the default device, friction and encoders included).
  const SimulatedDeviceDef def;
  const WallRun r = RunWall(def, 2.0 * 1480.0);
  EXPECT_LT(r.late_p2p, 0.1 * r.early_p2p + def.limits.position_resolution_m);
}

std::vector<double> RunTrace() {
  SimulatedDevice dev(SimulatedDeviceDef(), Script(R"({"schema": 1, "start": {"position": [0, 0, 0.005]}, "segments": [
      {"type": "move", "to": [0.01, 0, -0.002], "duration": 0.4},
      {"type": "press", "direction": [0, 0, -1], "force": 0.5, "speed": 0.005, "hold": 0.3},
      {"type": "slide", "path": [[0.01, 0, 0], [0.02, 0.005, 0]], "speed": 0.01, "force": 0.4,
       "direction": [0, 0, -1]}]})"));
  std::vector<double> trace;
  DeviceSample s;
  for (int k = 1; k <= 3000; ++k) {
    dev.Read(k * 1e-3, &s);
    const double z = s.pose.position_m.z();
    dev.Write(Eigen::Vector3d(0, 0, z < 0 ? -1000.0 * z - 0.5 * s.velocity_m_per_s.z() : 0.0), Eigen::Vector3d::Zero());
    trace.insert(trace.end(), s.pose.position_m.data(), s.pose.position_m.data() + 3);
    trace.insert(trace.end(), s.velocity_m_per_s.data(), s.velocity_m_per_s.data() + 3);
  }
  return trace;
}

TEST(SimulatedDevice, RepeatedRunsAreBitIdentical) {
  const std::vector<double> a = RunTrace(), b = RunTrace();
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(double)), 0);
}

TEST(SimulatedDevice, ReadAndWriteAllocateNothing) {
  SimulatedDevice dev(SimulatedDeviceDef(), HoldAt(Eigen::Vector3d(0, 0, 0.01), 10.0));
  DeviceSample s;
  const long n = test::CountAllocations([&] {
    for (int k = 1; k <= 2000; ++k) {
      dev.Read(k * 1e-3, &s);
      dev.Write(Eigen::Vector3d(0, 0, 0.1), Eigen::Vector3d::Zero());
    }
  });
  EXPECT_EQ(n, 0);
  EXPECT_EQ(dev.substeps(), 20000);  // 10 substeps per 1 ms tick
}

}  // namespace
}  // namespace pliant::haptics
