// The replay model (app/gui/replay_model.h) against a real recorded session: the re-simulation
// gives back the recorded force of every tick bit for bit (virtual time), the kept rod shape is
// that tick's (its last node is the recorded tip), seeking rounds to the nearest tick, the shape
// cap keeps every k-th shape, and the worker-thread loader gives the same model.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <iostream>

#include "gui/force_plot.h"
#include "gui/replay_model.h"
#include "recorded_session.h"

namespace pliant::app::gui {
namespace {

using testing::Recorded;

struct Loaded {
  std::unique_ptr<curriculum::Database> db;
  std::vector<haptics::ServoSample> recorded;
  ReplayModel model;
};

void Load(Loaded* l, ReplayLoadOptions options = {}) {
  const testing::RecordedSession& r = Recorded();
  ASSERT_TRUE(r.error.empty()) << r.error;
  ASSERT_GT(r.session_id, 0);
  core::Status s = curriculum::Database::Open(r.db_path, false, &l->db);
  ASSERT_TRUE(s.ok()) << s.message();
  s = l->db->ReadRecording(r.session_id, &l->recorded);
  ASSERT_TRUE(s.ok()) << s.message();
  s = LoadReplay(l->db.get(), r.session_id, options, &l->model);
  ASSERT_TRUE(s.ok()) << s.message();
}

bool SameBits(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::memcmp(a.data(), b.data(), sizeof(double) * 3) == 0;
}

TEST(ReplayModel, ForcesEqualTheRecordingBitForBitAtEveryTick) {
  Loaded l;
  ASSERT_NO_FATAL_FAILURE(Load(&l));
  const ReplayModel& m = l.model;
  ASSERT_EQ(m.num_ticks(), static_cast<std::int64_t>(l.recorded.size()));
  std::int64_t differ = 0, contacts_differ = 0;
  for (std::size_t k = 0; k < l.recorded.size(); ++k) {
    if (!SameBits(m.ticks[k].force_n, l.recorded[k].force_n)) ++differ;
    if (m.ticks[k].contacts != l.recorded[k].contacts) ++contacts_differ;
    // The plotted magnitude is the force's norm rounded to float.
    ASSERT_EQ(m.force_magnitude_n[k], static_cast<float>(l.recorded[k].force_n.norm())) << "tick " << k;
  }
  EXPECT_EQ(differ, 0);
  EXPECT_EQ(contacts_differ, 0);
  EXPECT_EQ(m.force_mismatches, 0);
  EXPECT_EQ(m.first_mismatch_tick, -1);
  // The session touched something: a replay of forces that are all zero would prove little.
  float peak = 0;
  for (float f : m.force_magnitude_n) peak = std::max(peak, f);
  EXPECT_GT(peak, 0.05f);
}

TEST(ReplayModel, ShapeOfEveryTickIsFiniteEndsAtTheRecordedTipAndMoves) {
  Loaded l;
  ASSERT_NO_FATAL_FAILURE(Load(&l));
  const ReplayModel& m = l.model;
  ASSERT_GE(m.shape_nodes, 2);
  ASSERT_EQ(m.shape_stride, 1) << "a 14 s session fits under the default cap";
  ASSERT_EQ(static_cast<std::int64_t>(m.shape_handle.size()), m.num_ticks());
  EXPECT_EQ(m.shape_tick_mismatches, 0) << "the slot held another tick's shape";
  double max_tip_gap = 0.0, max_travel = 0.0;
  const Eigen::Vector3f tip0 = m.ShapeAt(0)[m.shape_nodes - 1];
  for (std::int64_t k = 0; k < m.num_ticks(); ++k) {
    const Eigen::Vector3f* nodes = m.ShapeAt(k);
    ASSERT_NE(nodes, nullptr);
    for (int n = 0; n < m.shape_nodes; ++n) ASSERT_TRUE(nodes[n].allFinite()) << "tick " << k << " node " << n;
    const Eigen::Vector3f tip = nodes[m.shape_nodes - 1];
    max_tip_gap = std::max(max_tip_gap, (tip.cast<double>() - l.recorded[static_cast<std::size_t>(k)].tip_position_m).norm());
    max_travel = std::max(max_travel, static_cast<double>((tip - tip0).norm()));
  }
  // Float storage of world coordinates within 0.2 m: rounding below 0.2 * 2^-24 * sqrt(3) ≈ 2e-8 m.
  EXPECT_LT(max_tip_gap, 1e-7) << "the stored shape is not the recorded tick's";
  EXPECT_GT(max_travel, 2e-3) << "the tip should travel millimetres over an exploration";
  // The view frame carries the same shape, the recorded stylus pose and the tick's contacts.
  const std::int64_t k = m.num_ticks() / 2;
  const ViewFrame f = m.FrameAt(k);
  ASSERT_TRUE(f.has_rod);
  ASSERT_EQ(f.rod.num_nodes, m.shape_nodes);
  EXPECT_EQ(f.rod.node_position_m[0], m.ShapeAt(k)[0].cast<double>());
  EXPECT_LT((f.stylus.position_m - l.recorded[static_cast<std::size_t>(k)].pose.position_m).norm(), 1e-7);
  EXPECT_EQ(f.contacts, l.recorded[static_cast<std::size_t>(k)].contacts);
  EXPECT_TRUE(SameBits(f.handle_force_n, l.recorded[static_cast<std::size_t>(k)].force_n));
  std::cout << "[ replay ] fixed " << kBytesPerTickFixed << " B/tick, contacts " << m.contacts.size() << ", " << m.num_ticks() << " ticks, " << m.shape_nodes << " nodes, " << m.bytes()
            << " bytes = " << static_cast<long>(m.bytes_per_second()) << " B/s of session\n";
  // The memory stated in replay_model.h: per tick the fixed part, the shape, the contacts.
  const double per_tick = static_cast<double>(kBytesPerTickFixed + m.shape_nodes * sizeof(Eigen::Vector3f)) +
                          static_cast<double>(m.contacts.size() * sizeof(haptics::SampleContact)) / m.num_ticks();
  EXPECT_LE(m.bytes_per_second(), per_tick * m.rate_hz * 1.01);
}

TEST(ReplayModel, SeekGivesTheRoundedTick) {
  Loaded l;
  ASSERT_NO_FATAL_FAILURE(Load(&l));
  const ReplayModel& m = l.model;
  const double rate = m.rate_hz;
  const std::int64_t last = m.num_ticks() - 1;
  EXPECT_DOUBLE_EQ(m.duration_s(), static_cast<double>(last) / rate);
  for (double t : {0.0, 0.4 / rate, 0.6 / rate, 1.5 / rate, 1.2345, 3.00049, 7.77777, m.duration_s()}) {
    const std::int64_t want = std::min<std::int64_t>(static_cast<std::int64_t>(std::llround(t * rate)), last);
    EXPECT_EQ(m.TickAt(t), want) << "t = " << t;
  }
  EXPECT_EQ(m.TickAt(-1.0), 0);
  EXPECT_EQ(m.TickAt(m.duration_s() + 5.0), last);
  EXPECT_EQ(m.TickAt(std::nan("")), 0);
}

TEST(ReplayModel, BandAndEventsAreTheScenariosAndTheSessions) {
  Loaded l;
  ASSERT_NO_FATAL_FAILURE(Load(&l));
  std::vector<curriculum::EventRow> events;
  ASSERT_TRUE(l.db->ListEvents(Recorded().session_id, &events).ok());
  ASSERT_EQ(l.model.events.size(), events.size());
  for (std::size_t i = 0; i < events.size(); ++i) EXPECT_EQ(l.model.events[i].time_s, events[i].time_s);
  const curriculum::ForceSpec& f = l.model.scenario->spec.force;
  EXPECT_EQ(l.model.band.min_n, f.band_min_n);
  EXPECT_EQ(l.model.band.max_n, f.band_max_n);
  EXPECT_EQ(l.model.band.limit_n, f.limit_n);
  EXPECT_LT(f.band_min_n, f.band_max_n);
}

TEST(ReplayModel, ShapeCapKeepsEveryKthShape) {
  Loaded full, capped;
  ASSERT_NO_FATAL_FAILURE(Load(&full));
  ReplayLoadOptions small;
  small.max_shape_bytes = 256 * 1024;
  ASSERT_NO_FATAL_FAILURE(Load(&capped, small));
  const ReplayModel& a = full.model;
  const ReplayModel& b = capped.model;
  const std::size_t per_shape = b.shape_nodes * sizeof(Eigen::Vector3f) + sizeof(PoseF);
  const std::size_t all = per_shape * static_cast<std::size_t>(a.num_ticks());
  ASSERT_GT(all, small.max_shape_bytes) << "the cap must bite for this test to mean anything";
  EXPECT_EQ(b.shape_stride, static_cast<int>((all + small.max_shape_bytes - 1) / small.max_shape_bytes));
  EXPECT_LE(b.shape_handle.size() * per_shape, small.max_shape_bytes + per_shape);
  for (std::int64_t k : {std::int64_t{0}, std::int64_t{1}, a.num_ticks() / 3, a.num_ticks() - 1}) {
    const std::int64_t kept = (k / b.shape_stride) * b.shape_stride;
    for (int n = 0; n < b.shape_nodes; ++n) EXPECT_EQ(b.ShapeAt(k)[n], a.ShapeAt(kept)[n]) << "tick " << k;
  }
  // Forces are kept at every tick whatever the cap.
  EXPECT_EQ(b.num_ticks(), a.num_ticks());
}

TEST(ReplayModel, WorkerThreadLoaderGivesTheSameModel) {
  Loaded l;
  ASSERT_NO_FATAL_FAILURE(Load(&l));
  ReplayLoader loader(Recorded().db_path, Recorded().session_id);
  loader.Wait();
  ASSERT_TRUE(loader.done());
  ASSERT_TRUE(loader.status().ok()) << loader.status().message();
  EXPECT_EQ(loader.progress(), 1.0);
  std::unique_ptr<ReplayModel> m = loader.Take();
  ASSERT_NE(m, nullptr);
  ASSERT_EQ(m->num_ticks(), l.model.num_ticks());
  for (std::int64_t k = 0; k < m->num_ticks(); ++k)
    ASSERT_TRUE(SameBits(m->ticks[static_cast<std::size_t>(k)].force_n, l.model.ticks[static_cast<std::size_t>(k)].force_n));
}

TEST(ReplayModel, UnknownSessionIsAnErrorNamingIt) {
  ReplayLoader loader(Recorded().db_path, 987654);
  loader.Wait();
  ASSERT_FALSE(loader.status().ok());
  EXPECT_NE(loader.status().message().find("987654"), std::string::npos) << loader.status().message();
  EXPECT_EQ(loader.Take(), nullptr);
}

TEST(ForcePlot, ColumnReductionKeepsEveryColumnsExtremes) {
  // A spike of one sample among 10 000 must survive the reduction to 100 columns.
  std::vector<float> f(10000, 0.5f);
  f[4321] = 3.0f;
  f[777] = 0.1f;
  const ForcePlotInput in = UniformForceInput(f, 1000.0);
  const auto pts = ReduceForColumns(in, 100);
  EXPECT_LE(pts.size(), 200u);
  float hi = 0, lo = 10;
  for (const auto& p : pts) hi = std::max(hi, p.second), lo = std::min(lo, p.second);
  EXPECT_EQ(hi, 3.0f);
  EXPECT_EQ(lo, 0.1f);
  for (std::size_t i = 1; i < pts.size(); ++i) EXPECT_LE(pts[i - 1].first, pts[i].first);
}

}  // namespace
}  // namespace pliant::app::gui
