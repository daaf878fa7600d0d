// The scripted stylus device: the pose is the player's target exactly, velocities by finite
// difference, the last written force drives the press, faults show on the sample, no allocation.

#include "pliant/haptics/scripted_device.h"

#include <gtest/gtest.h>

#include <cmath>

#include "allocation_count.h"

namespace pliant::haptics {
namespace {

StylusScript Script(const std::string& text) {
  StylusScript s;
  const core::Status st = ParseStylusScriptText(text, "test.json", &s);
  EXPECT_TRUE(st.ok()) << st.message();
  return s;
}

const char* const kScript = R"({"schema": 1, "units": "mm", "start": {"position": [0, 0, 5]}, "segments": [
  {"type": "move", "to": [10, 0, 5], "rotation": [0.9238795325112867, 0, 0.3826834323650898, 0],
   "duration": 0.5, "interpolation": "linear"},
  {"type": "press", "direction": [0, 0, -1], "force": 0.4, "speed": 10, "hold": 0.5},
  {"type": "fault", "kind": "device_error", "duration": 0.01},
  {"type": "fault", "kind": "nan_pose", "duration": 0.01},
  {"type": "hold", "duration": 0.1}]})";

TEST(ScriptedDevice, PoseIsThePlayersTargetAndVelocityItsFiniteDifference) {
  const StylusScript script = Script(kScript);
  ScriptedDevice dev(script);
  StylusScriptPlayer ref;
  ref.Reset(script);
  EXPECT_EQ(dev.kind(), DeviceKind::kScripted);
  EXPECT_DOUBLE_EQ(dev.limits().peak_force_n, 7.9);  // PHANToM Desktop by default
  DeviceSample s, prev;
  for (int k = 1; k <= 400; ++k) {
    const double t = k * 1e-3;
    dev.Read(t, &s);
    core::Pose target;
    ref.Update(t, Eigen::Vector3d::Zero(), &target, nullptr);
    EXPECT_EQ(s.pose.position_m, target.position_m);
    EXPECT_EQ(s.pose.rotation, target.rotation);
    if (k > 1) {
      // Linear move: 10 mm in 0.5 s = 20 mm/s along x (rounding of positions ~1e-17 m over 1 ms).
      EXPECT_NEAR(s.velocity_m_per_s.x(), 0.02, 1e-10);
      // 45 degrees about y in 0.5 s.
      EXPECT_NEAR(s.angular_velocity_rad_per_s.y(), M_PI / 4 / 0.5, 1e-6);
    }
    prev = s;
  }
}

TEST(ScriptedDevice, LastWrittenForceDrivesThePressAndFaultsShow) {
  ScriptedDevice dev(Script(kScript));
  const double wall = 0.004, K = 500.0;  // 1 mm below the move
  DeviceSample s;
  bool saw_error = false, saw_nan = false;
  int k = 1;
  double f_before_fault = 0;
  for (; !dev.finished() && k < 5000; ++k) {
    dev.Read(k * 1e-3, &s);
    if (s.error & kDeviceErrorInjected) saw_error = true;
    if (std::isnan(s.pose.position_m.z())) {
      saw_nan = true;
      continue;  // the safety layer would zero the force
    }
    const double z = s.pose.position_m.z();
    const Eigen::Vector3d f(0, 0, z < wall ? K * (wall - z) : 0.0);
    if (dev.player().segment_index() == 1) f_before_fault = f.z();
    dev.Write(f, Eigen::Vector3d::Zero());
  }
  EXPECT_TRUE(dev.finished());
  EXPECT_TRUE(saw_error);
  EXPECT_TRUE(saw_nan);
  EXPECT_EQ(dev.player().warnings().press_timeouts, 0);
  // The regulator converged on 0.4 N: contraction 1 - dt gain K = 1 - 1e-3 * 0.025 * 500 = 0.9875
  // per tick over ~400 ticks of hold from <= K speed dt = 5 mN: < 1e-4 N.
  EXPECT_NEAR(f_before_fault, 0.4, 1e-4);
  EXPECT_NEAR(dev.duration_s(), dev.player().end_time_s(), 0.0);
}

TEST(ScriptedDevice, ReadAndWriteAllocateNothing) {
  ScriptedDevice dev(Script(kScript));
  DeviceSample s;
  const long n = test::CountAllocations([&] {
    for (int k = 1; k <= 2000; ++k) {
      dev.Read(k * 1e-3, &s);
      dev.Write(Eigen::Vector3d(0, 0, 0.1), Eigen::Vector3d::Zero());
    }
  });
  EXPECT_EQ(n, 0);
}

TEST(ScriptedDevice, NonFiniteForceIsFedAsZero) {
  ScriptedDevice dev(Script(kScript));
  dev.Write(Eigen::Vector3d(NAN, 0, 0), Eigen::Vector3d::Zero());
  EXPECT_EQ(dev.last_force_n(), Eigen::Vector3d::Zero());
}

}  // namespace
}  // namespace pliant::haptics
