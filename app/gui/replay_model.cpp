// The review screen's replay: PrepareReplay, a virtual-time re-simulation that keeps every tick's
// force, poses, contacts and rod shape (as float), and the session's events.
#include "replay_model.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "pliant/curriculum/session_run.h"
#include "pliant/haptics/scene_run.h"

namespace pliant::app::gui {

using core::Status;

PoseF PoseF::From(const core::Pose& p) {
  PoseF f;
  f.position_m = p.position_m.cast<float>();
  f.rotation = Eigen::Quaternionf(Eigen::Quaterniond(p.rotation).cast<float>()).normalized();
  return f;
}

core::Pose PoseF::ToPose() const {
  core::Pose p;
  p.position_m = position_m.cast<double>();
  p.rotation = rotation.cast<double>().normalized().toRotationMatrix();
  return p;
}

double ReplayModel::duration_s() const {
  return ticks.empty() ? 0.0 : static_cast<double>(ticks.size() - 1) / rate_hz;
}

std::int64_t ReplayModel::TickAt(double time_s) const {
  if (ticks.empty()) return 0;
  const double last = static_cast<double>(ticks.size() - 1);
  if (!std::isfinite(time_s)) return time_s > 0 ? static_cast<std::int64_t>(last) : 0;
  const double k = std::round(time_s * rate_hz);
  return static_cast<std::int64_t>(std::clamp(k, 0.0, last));
}

std::int64_t ReplayModel::ShapeIndexAt(std::int64_t tick) const {
  if (shape_handle.empty()) return -1;
  const std::int64_t i = std::max<std::int64_t>(tick, 0) / std::max(shape_stride, 1);
  return std::min<std::int64_t>(i, static_cast<std::int64_t>(shape_handle.size()) - 1);
}

const Eigen::Vector3f* ReplayModel::ShapeAt(std::int64_t tick) const {
  const std::int64_t i = ShapeIndexAt(tick);
  if (i < 0 || shape_nodes == 0) return nullptr;
  return shape_nodes_m.data() + static_cast<std::size_t>(i) * static_cast<std::size_t>(shape_nodes);
}

ViewFrame ReplayModel::FrameAt(std::int64_t tick) const {
  ViewFrame f;
  if (ticks.empty()) return f;
  tick = std::clamp<std::int64_t>(tick, 0, num_ticks() - 1);
  const ReplayTick& t = ticks[static_cast<std::size_t>(tick)];
  f.has_stylus = true;
  f.stylus = t.stylus.ToPose();
  f.handle_force_n = t.force_n;
  f.contacts = std::min<int>(t.contacts, haptics::kMaxSampleContacts);
  for (int c = 0; c < f.contacts; ++c) f.contact[static_cast<std::size_t>(c)] = contacts[t.contact_first + c];
  if (const Eigen::Vector3f* nodes = ShapeAt(tick)) {
    f.has_rod = true;
    const std::int64_t i = ShapeIndexAt(tick);
    f.rod.tick = i * shape_stride;
    f.rod.handle = shape_handle[static_cast<std::size_t>(i)].ToPose();
    f.rod.num_nodes = shape_nodes;
    for (int n = 0; n < shape_nodes; ++n) f.rod.node_position_m[static_cast<std::size_t>(n)] = nodes[n].cast<double>();
  }
  return f;
}

std::size_t ReplayModel::bytes() const {
  return ticks.capacity() * sizeof(ReplayTick) + force_magnitude_n.capacity() * sizeof(float) +
         contacts.capacity() * sizeof(haptics::SampleContact) + shape_handle.capacity() * sizeof(PoseF) +
         shape_nodes_m.capacity() * sizeof(Eigen::Vector3f);
}

double ReplayModel::bytes_per_second() const {
  const double d = static_cast<double>(ticks.size()) / rate_hz;
  return d > 0 ? static_cast<double>(bytes()) / d : 0.0;
}

namespace {

bool SameBits(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::memcmp(a.data(), b.data(), 3 * sizeof(double)) == 0;
}

}  // namespace

Status LoadReplay(curriculum::Database* db, std::int64_t session_id, const ReplayLoadOptions& options,
                  ReplayModel* out, std::atomic<double>* progress, const std::atomic<bool>* cancel) {
  if (db == nullptr || out == nullptr) return Status::Error("LoadReplay: null argument");
  curriculum::RecordedSession recorded;
  if (Status s = curriculum::ReadRecordedSession(db, session_id, &recorded); !s.ok()) return s;
  std::vector<curriculum::EventRow> events;
  if (Status s = db->ListEvents(session_id, &events); !s.ok()) return s;
  return LoadReplay(recorded, events, options, out, progress, cancel);
}

Status LoadReplay(const curriculum::RecordedSession& recorded_session, const std::vector<curriculum::EventRow>& events,
                  const ReplayLoadOptions& options, ReplayModel* out, std::atomic<double>* progress,
                  const std::atomic<bool>* cancel) {
  if (out == nullptr) return Status::Error("LoadReplay: null argument");
  const curriculum::SessionRow& row = recorded_session.session;
  const std::string what = "session " + (row.id > 0 ? std::to_string(row.id) : row.uuid);
  // 1. The recorded session, its scenario as recorded, the replay's run options.
  auto model = std::make_unique<ReplayModel>();
  model->scenario = std::make_unique<curriculum::LoadedScenario>();
  curriculum::ReplaySetup setup;
  if (Status s = curriculum::PrepareReplay(recorded_session, "", model->scenario.get(), &setup); !s.ok()) return s;
  model->session = setup.session;
  model->rate_hz = setup.run.rate_hz;
  const curriculum::ForceSpec& force = model->scenario->spec.force;
  model->band = {force.band_min_n, force.band_max_n, force.limit_n};
  model->events = events;

  // 2. Re-simulate in virtual time. The consumer runs on this thread right after each tick, so the
  // shape slot holds that tick's rod.
  const std::int64_t total = setup.run.max_ticks;
  model->ticks.reserve(static_cast<std::size_t>(total));
  model->force_magnitude_n.reserve(static_cast<std::size_t>(total));
  haptics::LatestValue<haptics::RodShapeFrame> shape_slot;
  const std::atomic<bool> never(false);
  setup.run.live.shape = &shape_slot;
  setup.run.live.stop = cancel != nullptr ? cancel : &never;
  const std::vector<haptics::ServoSample>& recorded = setup.samples;
  const bool compare_client_force = setup.session.realtime;  // as ReplaySession compares
  std::size_t cursor = 0;
  ReplayModel* m = model.get();
  std::size_t shape_bytes = 0;  // per stored shape, known at the first tick
  std::int64_t shape_tick_offset = 0;
  m->shape_stride = 1;
  setup.run.consumer = [&](const haptics::ServoSample& s) {
    const std::int64_t k = static_cast<std::int64_t>(m->ticks.size());
    ReplayTick t;
    t.force_n = s.force_n;
    t.stylus = PoseF::From(s.pose);
    t.contact_first = static_cast<std::uint32_t>(m->contacts.size());
    t.contacts = static_cast<std::uint8_t>(std::clamp(s.contacts, 0, haptics::kMaxSampleContacts));
    for (int c = 0; c < t.contacts; ++c) m->contacts.push_back(s.contact[static_cast<std::size_t>(c)]);
    m->ticks.push_back(t);
    m->force_magnitude_n.push_back(static_cast<float>(s.force_n.norm()));
    // The recorded tick with the same index: compare the force bit for bit.
    while (cursor < recorded.size() && recorded[cursor].tick < s.tick) ++cursor;
    if (cursor < recorded.size() && recorded[cursor].tick == s.tick) {
      const haptics::ServoSample& rec = recorded[cursor];
      const Eigen::Vector3d& mine = compare_client_force ? s.client_force_n : s.force_n;
      const Eigen::Vector3d& theirs = compare_client_force ? rec.client_force_n : rec.force_n;
      if (!SameBits(mine, theirs)) {
        if (m->first_mismatch_tick < 0) m->first_mismatch_tick = k;
        ++m->force_mismatches;
        m->max_force_error_n = std::max(m->max_force_error_n, (mine - theirs).norm());
      }
    } else {
      ++m->force_mismatches;  // no recorded tick to compare with
      if (m->first_mismatch_tick < 0) m->first_mismatch_tick = k;
    }
    // The shape, every shape_stride-th tick (the stride set at the first so the cap holds).
    // The frame's tick is the tool's step count, a fixed offset from the sample's tick: a change of
    // that offset means the slot held another tick's shape.
    const haptics::RodShapeFrame frame = shape_slot.Load();
    if (k == 0) shape_tick_offset = frame.tick - s.tick;
    if (frame.tick - s.tick != shape_tick_offset) ++m->shape_tick_mismatches;
    if (k == 0 && frame.num_nodes > 0) {
      m->shape_nodes = std::min(frame.num_nodes, haptics::kMaxShapeNodes);
      shape_bytes = static_cast<std::size_t>(m->shape_nodes) * sizeof(Eigen::Vector3f) + sizeof(PoseF);
      const std::size_t all = shape_bytes * static_cast<std::size_t>(std::max<std::int64_t>(total, 1));
      m->shape_stride = static_cast<int>(std::max<std::size_t>(1, (all + options.max_shape_bytes - 1) /
                                                                      std::max<std::size_t>(options.max_shape_bytes, 1)));
      const std::size_t shapes = static_cast<std::size_t>(total / m->shape_stride + 1);
      m->shape_handle.reserve(shapes);
      m->shape_nodes_m.reserve(shapes * static_cast<std::size_t>(m->shape_nodes));
    }
    if (m->shape_nodes > 0 && k % m->shape_stride == 0) {
      m->shape_handle.push_back(PoseF::From(frame.handle));
      // A frame with fewer nodes (none should have) repeats its last one.
      const int have = std::clamp(frame.num_nodes, 1, haptics::kMaxShapeNodes);
      for (int n = 0; n < m->shape_nodes; ++n)
        m->shape_nodes_m.push_back(frame.node_position_m[static_cast<std::size_t>(std::min(n, have - 1))].cast<float>());
    }
    if (progress != nullptr && total > 0 && (k & 255) == 0)
      progress->store(static_cast<double>(k) / static_cast<double>(total), std::memory_order_relaxed);
  };
  haptics::SceneRunResult run;
  const haptics::StylusScript no_script;
  if (Status s = haptics::RunScene(model->scenario->scene, no_script, setup.run, &run); !s.ok())
    return Status::Error(what + ": replay: " + s.message());
  if (cancel != nullptr && cancel->load()) return Status::Error(what + ": loading cancelled");
  if (model->ticks.empty()) return Status::Error(what + ": the replay produced no tick");
  if (model->num_ticks() != static_cast<std::int64_t>(recorded.size()) && model->first_mismatch_tick < 0)
    model->first_mismatch_tick = std::min<std::int64_t>(model->num_ticks(), static_cast<std::int64_t>(recorded.size()));
  if (progress != nullptr) progress->store(1.0);
  *out = std::move(*model);
  return Status::Ok();
}

ReplayLoader::ReplayLoader(std::string db_path, std::int64_t session_id, ReplayLoadOptions options)
    : session_id_(session_id) {
  thread_ = std::thread([this, path = std::move(db_path), options]() {
    std::unique_ptr<curriculum::Database> db;
    Status s = curriculum::Database::Open(path, false, &db);
    if (s.ok()) {
      auto model = std::make_unique<ReplayModel>();
      s = LoadReplay(db.get(), session_id_, options, model.get(), &progress_, &cancel_);
      if (s.ok()) model_ = std::move(model);
    }
    status_ = s;
    done_.store(true, std::memory_order_release);
  });
}

ReplayLoader::ReplayLoader(curriculum::ServerAddress server, std::string uuid, ReplayLoadOptions options)
    : session_id_(0), uuid_(uuid) {
  thread_ = std::thread([this, server = std::move(server), uuid = std::move(uuid), options]() {
    // The session from the classroom server, on this thread's own connection: its row, scenario,
    // events and recording (checksum checked), then the same re-simulation as a local one.
    std::unique_ptr<curriculum::ClassroomServer> connection;
    Status s = curriculum::ClassroomServer::Connect(server, &connection);
    curriculum::RecordedSession recorded;
    std::vector<curriculum::EventRow> events;
    if (s.ok()) s = connection->GetSession(uuid, &recorded.session, &recorded.scenario);
    if (s.ok()) s = connection->ListEvents(recorded.session.uuid, &events);
    if (s.ok()) s = connection->ReadRecording(recorded.session.uuid, &recorded.samples);
    connection.reset();
    if (s.ok()) {
      auto model = std::make_unique<ReplayModel>();
      s = LoadReplay(recorded, events, options, model.get(), &progress_, &cancel_);
      if (s.ok()) model_ = std::move(model);
    }
    status_ = s;
    done_.store(true, std::memory_order_release);
  });
}

ReplayLoader::~ReplayLoader() {
  cancel_.store(true);
  if (thread_.joinable()) thread_.join();
}

void ReplayLoader::Wait() {
  if (thread_.joinable()) thread_.join();
}

std::unique_ptr<ReplayModel> ReplayLoader::Take() {
  if (!done()) return nullptr;
  return std::move(model_);
}

}  // namespace pliant::app::gui
