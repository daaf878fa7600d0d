// Replay of recorded poses: sample-and-hold and linear/slerp interpolation, the end of the
// recording, and the trace CSV reader with its file:line: column errors.

#include "pliant/haptics/replay_device.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>

#include "allocation_count.h"

namespace pliant::haptics {
namespace {

std::vector<TimedPose> ThreePoses() {
  std::vector<TimedPose> p(3);
  p[0].time_s = 0.0;
  p[0].pose.position_m = Eigen::Vector3d(0, 0, 0);
  p[1].time_s = 0.1;
  p[1].pose.position_m = Eigen::Vector3d(0.01, 0, 0);
  p[1].pose.rotation = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  p[1].buttons = 1;
  p[2].time_s = 0.3;
  p[2].pose.position_m = Eigen::Vector3d(0.01, 0.02, 0);
  p[2].pose.rotation = p[1].pose.rotation;
  return p;
}

TEST(ReplayDevice, LinearInterpolationHitsSamplesAndSlerpsUnitRotations) {
  ASSERT_TRUE(ValidateTimedPoses(ThreePoses(), "rec").ok());
  ReplayDevice dev(ThreePoses(), ReplayInterpolation::kLinear);
  DeviceSample s;
  dev.Read(0.0, &s);
  EXPECT_EQ(s.pose.position_m, Eigen::Vector3d::Zero());
  dev.Read(0.05, &s);
  EXPECT_LT((s.pose.position_m - Eigen::Vector3d(0.005, 0, 0)).norm(), 1e-15);
  EXPECT_NEAR(Eigen::AngleAxisd(s.pose.rotation).angle(), M_PI / 4, 1e-12);  // slerp halfway
  EXPECT_LT((s.pose.rotation.transpose() * s.pose.rotation - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_NEAR(s.velocity_m_per_s.x(), 0.1, 1e-12);  // slope of the interval: 10 mm / 0.1 s
  EXPECT_EQ(s.buttons, 0u);
  dev.Read(0.1, &s);
  EXPECT_LT((s.pose.position_m - Eigen::Vector3d(0.01, 0, 0)).norm(), 1e-15);
  EXPECT_EQ(s.buttons, 1u);
  dev.Read(0.2, &s);
  EXPECT_LT((s.pose.position_m - Eigen::Vector3d(0.01, 0.01, 0)).norm(), 1e-15);
  EXPECT_FALSE(dev.finished());
  dev.Read(0.3, &s);
  EXPECT_TRUE(dev.finished());
  EXPECT_DOUBLE_EQ(dev.duration_s(), 0.3);
  dev.Read(1.0, &s);  // after the end: the last pose, at rest
  EXPECT_EQ(s.pose.position_m, Eigen::Vector3d(0.01, 0.02, 0));
  EXPECT_EQ(s.velocity_m_per_s, Eigen::Vector3d::Zero());
}

TEST(ReplayDevice, SampleAndHoldKeepsTheEarlierSample) {
  ReplayDevice dev(ThreePoses(), ReplayInterpolation::kHold);
  DeviceSample s;
  dev.Read(0.099, &s);
  EXPECT_EQ(s.pose.position_m, Eigen::Vector3d::Zero());
  dev.Read(0.29, &s);
  EXPECT_EQ(s.pose.position_m, Eigen::Vector3d(0.01, 0, 0));
  dev.Read(0.05, &s);  // time going back searches back
  EXPECT_EQ(s.pose.position_m, Eigen::Vector3d::Zero());
}

TEST(ReplayDevice, ReadAllocatesNothing) {
  ReplayDevice dev(ThreePoses(), ReplayInterpolation::kLinear);
  DeviceSample s;
  const long n = test::CountAllocations([&] {
    for (int k = 0; k <= 400; ++k) {
      dev.Read(k * 1e-3, &s);
      dev.Write(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    }
  });
  EXPECT_EQ(n, 0);
}

TEST(ReplayDevice, ValidateRejectsBadRecordings) {
  std::vector<TimedPose> p = ThreePoses();
  p[2].time_s = 0.05;
  EXPECT_EQ(ValidateTimedPoses(p, "rec").message(), "rec: sample 2: time must not decrease (0.05 after 0.1)");
  p = ThreePoses();
  p[1].pose.rotation(0, 0) = 2.0;
  EXPECT_EQ(ValidateTimedPoses(p, "rec").message(), "rec: sample 1: rotation must be a rotation matrix (orthonormal, det +1)");
  EXPECT_EQ(ValidateTimedPoses({}, "rec").message(), "rec: the recording has no samples");
}

TEST(PoseTraceCsv, ReadsColumnsByNameIgnoringExtras) {
  const std::string text =
      "tick,t_s,px_m,py_m,pz_m,qw,qx,qy,qz,fx_n,buttons\r\n"
      "0,0,0.001,0.002,0.003,1,0,0,0,0.5,0\r\n"
      "\n"
      "1, 0.001 ,0.002,0.002,0.003,0,0,0,2,0.25,3\r\n";
  std::vector<TimedPose> p;
  const core::Status st = ParsePoseTraceCsv(text, "trace.csv", &p);
  ASSERT_TRUE(st.ok()) << st.message();
  ASSERT_EQ(p.size(), 2u);
  EXPECT_EQ(p[0].pose.position_m, Eigen::Vector3d(0.001, 0.002, 0.003));
  EXPECT_EQ(p[1].time_s, 0.001);
  EXPECT_EQ(p[1].buttons, 3u);
  // [0, 0, 0, 2] normalised: 180 degrees about z.
  EXPECT_LT((p[1].pose.rotation - Eigen::Vector3d(-1, -1, 1).asDiagonal().toDenseMatrix()).norm(), 1e-15);
  // Through a file.
  const std::string path = ::testing::TempDir() + "pliant_trace_test.csv";
  { std::ofstream(path) << text; }
  std::vector<TimedPose> q;
  ASSERT_TRUE(ReadPoseTraceCsv(path, &q).ok());
  EXPECT_EQ(q.size(), 2u);
  std::remove(path.c_str());
}

TEST(PoseTraceCsv, ErrorsNameFileLineAndColumn) {
  const std::string header = "t_s,px_m,py_m,pz_m,qw,qx,qy,qz\n";
  auto err = [](const std::string& text) {
    std::vector<TimedPose> p;
    const core::Status st = ParsePoseTraceCsv(text, "trace.csv", &p);
    return st.ok() ? std::string("ok") : st.message();
  };
  EXPECT_EQ(err(header + "0,0,0,0,1,0,0,0\n"), "ok");
  EXPECT_EQ(err("t_s,px_m,py_m,qw,qx,qy,qz\n"),
            "trace.csv:1: header must name the column pz_m (needs t_s,px_m,py_m,pz_m,qw,qx,qy,qz)");
  EXPECT_EQ(err(header + "0,0,0,0,abc,0,0,0\n"), "trace.csv:2: column qw: not a number (got \"abc\")");
  EXPECT_EQ(err(header + "0,0,0,0,1,0,0,0\n0,0,,0,1,0,0,0\n"), "trace.csv:3: column py_m: not a number (got \"\")");
  EXPECT_EQ(err(header + "0,0,0,0,1x,0,0,0\n"), "trace.csv:2: column qw: not a number (got \"1x\")");
  EXPECT_EQ(err(header + "0,nan,0,0,1,0,0,0\n"), "trace.csv:2: column px_m: must be finite (got \"nan\")");
  EXPECT_EQ(err(header + "0,1e999,0,0,1,0,0,0\n"), "trace.csv:2: column px_m: out of the range of a double (got \"1e999\")");
  EXPECT_EQ(err(header + "0.5,0,0,0,1,0,0,0\n0.4,0,0,0,1,0,0,0\n"),
            "trace.csv:3: column t_s: time must not decrease (0.4 after 0.5)");
  EXPECT_EQ(err(header + "0,0,0,0,1,0,0\n"), "trace.csv:2: expected 8 fields as in the header (got 7)");
  EXPECT_EQ(err(header + "0,0,0,0,0,0,0,0\n"), "trace.csv:2: columns qw,qx,qy,qz: the quaternion must be non-zero");
  EXPECT_EQ(err(""), "trace.csv: empty trace (no header line)");
  EXPECT_EQ(err(header), "trace.csv: the trace has a header but no samples");
  EXPECT_EQ(err("t_s,px_m,py_m,pz_m,qw,qx,qy,qz,buttons\n0,0,0,0,1,0,0,0,1.5\n"),
            "trace.csv:2: column buttons: must be an integer in [0, 2^32) (got \"1.5\")");
  std::vector<TimedPose> p;
  EXPECT_EQ(ReadPoseTraceCsv("/nonexistent/t.csv", &p).message(), "/nonexistent/t.csv: cannot read the trace file (no such file)");
}

}  // namespace
}  // namespace pliant::haptics
