#include "pliant/curriculum/session_run.h"

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>
#include <utility>

#include "pliant/core/instrument_preset.h"
#include "pliant/haptics/replay_device.h"
#include "pliant/haptics/run_trace.h"

namespace pliant::curriculum {
namespace {

using core::Status;
namespace fs = std::filesystem;

// The simulation settings a replay needs to reproduce the run (stored with the session).
nlohmann::json SettingsJson(const haptics::SceneRunOptions& o) {
  const core::ToolStepDef& s = o.client.simulation;
  return {{"model", core::ToolModelKindName(s.model)},
          {"elements", s.elements},
          {"collide_every", s.collide_every},
          {"refactor_every", s.refactor_every},
          {"newton_iterations", s.newton_iterations},
          {"margin_m", s.margin_m},
          {"collision", core::CollisionMethodName(s.collision)},
          {"field_voxel_m", s.field.voxel_m},
          {"force_shading", s.force_shading},
          {"adaptive_budget", o.client.adaptive_budget},
          {"max_collide_every", o.client.max_collide_every},
          {"rate_hz", o.rate_hz},
          {"realtime", o.realtime}};
}

// The run summary stored with a session at its end (its settings are stored at its start).
std::string RunJson(const haptics::SceneRunResult& r) {
  const haptics::RunSummary& s = r.summary;
  const haptics::DurationPercentiles cost = s.tick_cost();
  nlohmann::json j = {
      {"device", haptics::DeviceKindName(r.device)},
      {"mode", r.realtime ? "realtime" : "virtual"},
      {"rate_hz", r.rate_hz},
      {"elements", r.elements},
      {"ticks", s.ticks()},
      {"tick_cost", {{"p50_ns", cost.p50_ns}, {"p99_ns", cost.p99_ns}, {"max_ns", cost.max_ns}}},
      {"overruns", r.stats.total.overruns},
      {"peak_force_n", s.peak_force_n()},
      {"contact_ticks", s.contact_ticks()},
      {"trace_hash", haptics::HashHex(s.trace_hash())},
      {"warnings", r.warnings}};
  return j.dump();
}

std::vector<EventRow> ToRows(const std::vector<ScoreEvent>& events) {
  std::vector<EventRow> rows;
  rows.reserve(events.size());
  for (const ScoreEvent& e : events)
    rows.push_back({EventKindName(e.kind), e.time_s, e.duration_s, e.value, e.detail});
  return rows;
}

// Bit-for-bit equality (distinguishes -0.0 from 0.0; a NaN equals the same NaN).
bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }

}  // namespace

Status RunSession(const LoadedScenario& scenario, const haptics::StylusScript& script,
                  const SessionRunOptions& options, SessionRunResult* result) {
  if (result == nullptr) return Status::Error("RunSession: result is null");
  *result = SessionRunResult();
  const bool record = !options.db_path.empty();
  if (record && options.trainee.empty())
    return Status::Error("a recorded session needs a trainee (--trainee NAME)");

  // 1. Scorer; the database rows only once every input is known good.
  result->failed_before_run = true;
  std::unique_ptr<Scorer> scorer;
  if (Status s = Scorer::Create(scenario, &scorer); !s.ok()) return s;
  // Start-up: while the force ramps in, the servo's first deadline misses are not the trainee's.
  scorer->SetStartupWindow(options.run.safety.ramp_in_s);
  std::unique_ptr<Database> db;
  std::unique_ptr<Recorder> recorder;
  std::int64_t session_id = 0;
  if (record) {
    if (Status s = ValidateTraineeName(options.trainee, options.cohort); !s.ok()) return s;
    if (Status s = Database::Open(options.db_path, true, &db); !s.ok()) return s;
    TraineeRow trainee;
    if (Status s = db->FindOrAddTrainee(options.trainee, options.cohort, &trainee); !s.ok()) return s;
    ScenarioRow row;
    row.name = scenario.spec.name;
    row.hash = scenario.spec.content_hash;
    row.title = scenario.spec.title;
    row.type = ExerciseTypeName(scenario.spec.type);
    row.content = scenario.spec.content;
    row.scene_content = scenario.spec.scene_content;
    row.source = scenario.spec.source;
    std::int64_t scenario_id = 0;
    if (Status s = db->UpsertScenario(row, &scenario_id); !s.ok()) return s;
    SessionStart start;
    start.trainee_id = trainee.id;
    start.scenario_id = scenario_id;
    start.device = haptics::DeviceKindName(options.run.device);
    start.realtime = options.run.realtime;
    start.rate_hz = options.run.rate_hz;
    start.script = options.script_path;
    start.settings_json = SettingsJson(options.run).dump();
    if (Status s = db->BeginSession(start, &session_id); !s.ok()) return s;
    if (Status s = Recorder::Start(options.db_path, session_id, &recorder); !s.ok()) {
      SessionEnd end;
      end.status = SessionStatus::kAborted;
      db->FinishSession(session_id, end);
      return s;
    }
  }

  // 2. The run: every sample scored, and recorded by the recorder thread. In virtual time the run
  // waits for the recorder rather than drop a sample (nothing is real-time there); in real time a
  // full queue drops and counts it (the consumer must keep draining the servo's queue).
  result->failed_before_run = false;
  haptics::SceneRunOptions run = options.run;
  if (options.interrupt != nullptr && run.live.stop == nullptr) run.live.stop = options.interrupt;
  const std::int64_t limit_ticks =
      static_cast<std::int64_t>(std::ceil(scenario.spec.time.limit_s * run.rate_hz));
  if (run.max_ticks < 0 || run.max_ticks > limit_ticks) run.max_ticks = limit_ticks;
  const auto user_consumer = run.consumer;
  Scorer* scorer_ptr = scorer.get();
  Recorder* recorder_ptr = recorder.get();
  const bool realtime = run.realtime;
  const auto& observer = options.observer;
  run.consumer = [scorer_ptr, recorder_ptr, realtime, &user_consumer, &observer](const haptics::ServoSample& s) {
    scorer_ptr->Add(s);
    if (recorder_ptr != nullptr) {
      while (!recorder_ptr->Push(s) && !realtime) std::this_thread::sleep_for(std::chrono::microseconds(50));
    }
    if (user_consumer) user_consumer(s);
    if (observer) observer(s, *scorer_ptr);
  };
  const Status run_status = haptics::RunScene(scenario.scene, script, run, &result->run);

  // 3. Recorder, score, stamp, session end in one transaction. A session that cannot be scored
  // (recording failed, interrupted) is closed as aborted with exactly the ticks stored.
  result->interrupted = options.interrupt != nullptr &&
                        options.interrupt->load(std::memory_order_acquire);
  const auto close_aborted = [&](const std::string& why) {
    result->status = SessionStatus::kAborted;
    if (!record) return Status::Error(why);
    SessionEnd end;
    end.status = SessionStatus::kAborted;
    end.ticks = result->recorder.ticks_written;
    end.duration_s = static_cast<double>(end.ticks) / run.rate_hz;
    end.run_json = RunJson(result->run);
    const std::string kept = std::to_string(end.ticks) + " ticks recorded";
    if (Status s = db->FinishSession(session_id, end); !s.ok()) {
      return Status::Error(why + "; " + kept + ", but closing the session failed (" + s.message() +
                           "): the next open of the database marks it interrupted");
    }
    result->session_id = session_id;
    return Status::Error(why + "; session " + std::to_string(session_id) + " closed as aborted with " +
                         kept);
  };
  if (recorder) {
    const Status rs = recorder->Finish();
    result->recorder = recorder->stats();
    if (!rs.ok() && run_status.ok()) return close_aborted("recording failed: " + rs.message());
  }
  if (result->interrupted && run_status.ok()) {
    return close_aborted("interrupted after " + std::to_string(result->run.summary.ticks()) +
                         " ticks");
  }
  result->score = scorer->Score();
  result->events = scorer->events();
  result->quality = MakeQualityStamp(scenario, result->run.device, result->run.realtime,
                                     result->run.rate_hz, result->run.stats, result->run.safety,
                                     scorer->period_histogram(), options.pliant_version, scorer->startup());
  if (result->recorder.samples_dropped > 0) {
    result->quality.samples_dropped += result->recorder.samples_dropped;
    result->quality.trustworthy = false;
    result->quality.reasons.push_back(std::to_string(result->recorder.samples_dropped) +
                                      " samples not recorded (recorder queue full)");
  }
  result->status = run_status.ok() ? SessionStatus::kCompleted : SessionStatus::kAborted;
  if (record) {
    SessionEnd end;
    end.status = result->status;
    end.ticks = result->run.summary.ticks();
    end.duration_s = static_cast<double>(end.ticks) / result->run.rate_hz;
    if (run_status.ok()) {
      end.has_score = true;
      end.total = result->score.total;
      end.breakdown_json = BreakdownToJson(result->score);
      end.quality_json = QualityStampToJson(result->quality);
      end.trustworthy = result->quality.trustworthy;
      end.run_json = RunJson(result->run);
      end.events = ToRows(result->events);
    }
    if (Status s = db->FinishSession(session_id, end); !s.ok()) return s;
    result->session_id = session_id;
  }
  return run_status;
}

Status ReadRecordedSession(Database* db, std::int64_t session_id, RecordedSession* out) {
  if (db == nullptr || out == nullptr) return Status::Error("ReadRecordedSession: null argument");
  *out = RecordedSession();
  if (Status s = db->GetSession(session_id, &out->session); !s.ok()) return s;
  if (Status s = db->GetScenario(out->session.scenario_id, &out->scenario); !s.ok()) return s;
  return db->ReadRecording(session_id, &out->samples);
}

Status PrepareReplay(Database* db, std::int64_t session_id, const std::string& instrument_preset,
                     LoadedScenario* loaded, ReplaySetup* setup) {
  if (db == nullptr || loaded == nullptr || setup == nullptr) return Status::Error("PrepareReplay: null argument");
  RecordedSession recorded;
  if (Status s = ReadRecordedSession(db, session_id, &recorded); !s.ok()) return s;
  return PrepareReplay(recorded, instrument_preset, loaded, setup);
}

Status PrepareReplay(const RecordedSession& recorded, const std::string& instrument_preset, LoadedScenario* loaded,
                     ReplaySetup* setup) {
  if (loaded == nullptr || setup == nullptr) return Status::Error("PrepareReplay: null argument");
  *setup = ReplaySetup();
  setup->session = recorded.session;
  setup->samples = recorded.samples;
  const SessionRow& session = setup->session;
  const std::vector<haptics::ServoSample>& samples = setup->samples;
  const ScenarioRow& stored = recorded.scenario;
  const std::string what = "session " + (session.id > 0 ? std::to_string(session.id) : session.uuid);
  if (samples.empty()) return Status::Error(what + ": nothing was recorded");

  // The scene file is resolved as the scenario named it, relative to where the scenario was read.
  std::string scene_ref;
  try {
    scene_ref = nlohmann::json::parse(stored.content).at("scene").get<std::string>();
  } catch (const std::exception&) {
    return Status::Error(what + ": the stored scenario has no \"scene\" (database damaged?)");
  }
  const fs::path scenario_dir = fs::path(stored.source).parent_path();
  const fs::path scene_path = scene_ref.rfind("@scenes/", 0) == 0
                                  ? fs::path(ResolveScenarioPath(scene_ref))
                                  : scenario_dir / scene_ref;
  ScenarioSpec spec;
  if (Status s = ParseScenarioText(stored.content, stored.source + " (as recorded)",
                                   stored.scene_content, scene_path.string(),
                                   scene_path.parent_path().string(), &spec);
      !s.ok()) {
    return s;
  }
  if (!instrument_preset.empty()) {
    core::InstrumentPreset preset;
    if (Status s = core::FindInstrumentPreset(instrument_preset, &preset); !s.ok())
      return Status::Error("--instrument: " + s.message());
    spec.scene.instrument.preset = preset.name;
    spec.scene.instrument.rod = preset.rod;
    spec.scene.instrument.description = preset.description;
  }
  if (Status s = LoadScenario(spec, loaded); !s.ok()) return s;
  const LoadedScenario& scenario = *loaded;

  // 2. The recorded settings (model, elements, budget) so that the replay runs the same tick.
  haptics::SceneRunOptions& run = setup->run;
  run = haptics::DefaultRunOptions(scenario.spec.scene);
  run.rate_hz = session.rate_hz;
  if (!session.settings_json.empty()) {
    try {
      const nlohmann::json settings = nlohmann::json::parse(session.settings_json);
      core::ToolStepDef& sim = run.client.simulation;
      sim.model = settings.at("model").get<std::string>() == "corotational"
                      ? core::ToolModelKind::kCorotational
                      : core::ToolModelKind::kLinear;
      sim.elements = settings.at("elements").get<int>();
      sim.collide_every = settings.at("collide_every").get<int>();
      sim.refactor_every = settings.at("refactor_every").get<int>();
      sim.newton_iterations = settings.at("newton_iterations").get<int>();
      // Sessions recorded before the margin was stored ran with the scene's.
      if (settings.contains("margin_m")) sim.margin_m = settings.at("margin_m").get<double>();
      // Sessions recorded before the collision method was stored ran the exact query.
      sim.collision = settings.value("collision", std::string("exact")) == "distance_field"
                          ? core::CollisionMethod::kDistanceField
                          : core::CollisionMethod::kExact;
      if (settings.contains("field_voxel_m"))
        sim.field = core::FieldOptionsForVoxel(settings.at("field_voxel_m").get<double>());
      // Sessions recorded before force shading was stored ran with the exact normals.
      sim.force_shading = settings.value("force_shading", false);
      if (settings.contains("max_collide_every"))
        run.client.max_collide_every = settings.at("max_collide_every").get<int>();
    } catch (const std::exception& e) {
      return Status::Error(what + ": stored run settings unreadable: " + e.what());
    }
  }
  if (!instrument_preset.empty()) run.client.simulation.elements = 0;
  run.device = haptics::DeviceKind::kReplay;
  run.realtime = false;
  run.replay_interpolation = haptics::ReplayInterpolation::kHold;
  // A governed (real-time) run changed its model settings as that machine's load asked; the
  // recording kept the rung of each tick, and the replay follows it instead of governing.
  run.client.adaptive_budget = false;
  run.client.budget_schedule.clear();
  bool governed = false;
  for (const haptics::ServoSample& s : samples) governed = governed || s.budget_level != 0;
  if (governed && instrument_preset.empty()) {
    const std::int64_t n = samples.back().tick + 1;
    run.client.budget_schedule.assign(static_cast<std::size_t>(n), 0);
    std::uint8_t level = 0;
    std::size_t k = 0;
    for (std::int64_t t = 0; t < n; ++t) {  // a dropped tick keeps the rung before it
      if (k < samples.size() && samples[k].tick == t) level = samples[k++].budget_level;
      run.client.budget_schedule[static_cast<std::size_t>(t)] = level;
    }
  }
  run.replay.reserve(samples.size());
  // A virtual-time session's tick k ran at k / rate, and the replay's ticks come at the same times,
  // so holding each recorded pose gives it back bit for bit. A real-time session's ticks came at
  // the clock's times (jitter): each recorded pose is placed half a period before its tick's
  // virtual time, so tick k holds exactly recorded pose k whatever the rounding of k / rate.
  for (const haptics::ServoSample& s : samples) {
    haptics::TimedPose p;
    p.time_s = session.realtime ? (static_cast<double>(s.tick) - 0.5) / run.rate_hz : s.time_s;
    p.pose = s.pose;
    p.buttons = s.buttons;
    run.replay.push_back(p);
  }
  if (Status s = haptics::ValidateTimedPoses(run.replay, what + " recording"); !s.ok()) return s;
  run.max_ticks = samples.back().tick + 1;
  return Status::Ok();
}

Status ReplaySession(Database* db, std::int64_t session_id, const ReplayOptions& options,
                     ReplayResult* result) {
  if (db == nullptr || result == nullptr) return Status::Error("ReplaySession: null argument");
  RecordedSession recorded;
  if (Status s = ReadRecordedSession(db, session_id, &recorded); !s.ok()) return s;
  return ReplaySession(recorded, options, result);
}

Status ReplaySession(const RecordedSession& recorded, const ReplayOptions& options, ReplayResult* result) {
  if (result == nullptr) return Status::Error("ReplaySession: null argument");
  *result = ReplayResult();
  LoadedScenario scenario;
  ReplaySetup setup;
  if (Status s = PrepareReplay(recorded, options.instrument_preset, &scenario, &setup); !s.ok()) return s;
  const SessionRow& session = setup.session;
  const std::vector<haptics::ServoSample>& samples = setup.samples;
  haptics::SceneRunOptions& run = setup.run;
  result->recorded_ticks = static_cast<std::int64_t>(samples.size());
  run.trace_path = options.csv_path;

  // 3. Re-simulate, scoring and comparing tick by tick.
  std::unique_ptr<Scorer> scorer;
  if (Status s = Scorer::Create(scenario, &scorer); !s.ok()) return s;
  std::int64_t tick = 0, compared = 0;
  std::size_t cursor = 0;
  double sum_sq = 0.0;
  bool identical = true;
  // Virtual time: the commanded force (after safety) is compared. Real time: the simulation's force
  // before safety, because a deadline fault zeroed the commanded force on that machine at that
  // moment and a virtual-time replay has no deadlines.
  const bool compare_client_force = session.realtime;
  run.consumer = [&](const haptics::ServoSample& s) {
    scorer->Add(s);
    // The recorded sample of this tick (a real-time recording may lack the ticks its queue dropped).
    while (cursor < samples.size() && samples[cursor].tick < s.tick) ++cursor;
    if (cursor < samples.size() && samples[cursor].tick == s.tick) {
      const haptics::ServoSample& rec = samples[cursor];
      ++compared;
      const Eigen::Vector3d& mine = compare_client_force ? s.client_force_n : s.force_n;
      const Eigen::Vector3d& theirs = compare_client_force ? rec.client_force_n : rec.force_n;
      const double e = (mine - theirs).norm();
      sum_sq += e * e;
      if (e > result->max_force_error_n) result->max_force_error_n = e;
      const bool same = SameBits(mine.x(), theirs.x()) && SameBits(mine.y(), theirs.y()) &&
                        SameBits(mine.z(), theirs.z());
      if (!same && identical) {
        identical = false;
        result->first_mismatch_tick = tick;
      }
    }
    ++tick;
  };
  haptics::SceneRunResult r;
  const haptics::StylusScript no_script;
  if (Status s = haptics::RunScene(scenario.scene, no_script, run, &r); !s.ok()) return s;
  result->ticks = tick;
  result->bit_identical = identical && compared == result->recorded_ticks;
  if (compared != result->recorded_ticks && result->first_mismatch_tick < 0) result->first_mismatch_tick = compared;
  result->rms_force_error_n = compared > 0 ? std::sqrt(sum_sq / static_cast<double>(compared)) : 0.0;
  result->score = scorer->Score();
  result->trace_hash = haptics::HashHex(r.summary.trace_hash());
  haptics::RunSummary recorded_summary;
  for (const haptics::ServoSample& s : samples) recorded_summary.Add(s);
  result->recorded_trace_hash = haptics::HashHex(recorded_summary.trace_hash());
  return Status::Ok();
}

}  // namespace pliant::curriculum
