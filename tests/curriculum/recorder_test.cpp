// The recorder thread (database.h, Recorder): chunks in order, the 100 ms partial-chunk timeout, a
// wait-free allocation-free Push, drops when the queue is full, readers during recording (WAL), and
// kill -9 of a recording process (tests/curriculum/record_child_main.cpp).

#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>

#include "allocation_count.h"
#include "pliant/curriculum/database.h"
#include "pliant/curriculum/recording.h"

extern char** environ;

namespace pliant::curriculum {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// Generous deadline for something that normally takes milliseconds: a hang guard on a loaded
// machine, not a speed assertion.
constexpr auto kHangGuard = std::chrono::seconds(30);

class RecorderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("pliant_rec_" + std::to_string(getpid()) + "_" + info->name());
    fs::remove_all(dir_);
    path_ = (dir_ / "pliant.db").string();
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Opens a new database with one recording session.
  std::int64_t NewSession(std::unique_ptr<Database>* db) {
    core::Status s = Database::Open(path_, true, db);
    EXPECT_TRUE(s.ok()) << s.message();
    TraineeRow t;
    EXPECT_TRUE((*db)->FindOrAddTrainee("Ada", "", &t).ok());
    ScenarioRow row;
    row.name = "cavity";
    row.hash = "h";
    row.content = "{}";
    SessionStart start;
    start.trainee_id = t.id;
    EXPECT_TRUE((*db)->UpsertScenario(row, &start.scenario_id).ok());
    std::int64_t id = 0;
    s = (*db)->BeginSession(start, &id);
    EXPECT_TRUE(s.ok()) << s.message();
    return id;
  }

  fs::path dir_;
  std::string path_;
};

haptics::ServoSample Sample(std::int64_t tick) {
  haptics::ServoSample s;
  s.tick = tick;
  s.time_s = static_cast<double>(tick) * 1e-3;
  s.force_n = Eigen::Vector3d(0.001 * static_cast<double>(tick), -1.0 / static_cast<double>(tick + 3), 0.5);
  s.contact[0].object = static_cast<std::int32_t>(tick % 7);
  return s;
}

// Largest chunk of a session (ticks).
int QueryMaxChunk(sqlite3* db, std::int64_t session) {
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(db, "SELECT max(ticks) FROM recordings WHERE session_id = ?1", -1, &st, nullptr);
  sqlite3_bind_int64(st, 1, session);
  int v = -1;
  if (sqlite3_step(st) == SQLITE_ROW) v = sqlite3_column_int(st, 0);
  sqlite3_finalize(st);
  return v;
}

// Waits (polling) until `done()` or the hang guard expires.
template <typename F>
bool WaitFor(F done) {
  const auto deadline = Clock::now() + kHangGuard;
  while (!done()) {
    if (Clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return true;
}

TEST_F(RecorderTest, WritesEverySampleInOrderInChunksOfAtMostMaxTicks) {
  std::unique_ptr<Database> db;
  const std::int64_t id = NewSession(&db);
  std::unique_ptr<Recorder> rec;
  core::Status s = Recorder::Start(path_, id, &rec);
  ASSERT_TRUE(s.ok()) << s.message();
  constexpr int kTicks = 1050;
  for (int i = 0; i < kTicks; ++i) ASSERT_TRUE(rec->Push(Sample(i)));
  s = rec->Finish();
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_TRUE(rec->Finish().ok());  // twice is fine
  const RecorderStats st = rec->stats();
  EXPECT_EQ(st.samples_pushed, kTicks);
  EXPECT_EQ(st.samples_dropped, 0);
  EXPECT_EQ(st.ticks_written, kTicks);
  EXPECT_EQ(st.write_errors, 0);
  EXPECT_GE(st.chunks_written, (kTicks + kMaxChunkTicks - 1) / kMaxChunkTicks);
  EXPECT_GT(st.thread_cpu_s, 0.0);
  // Every chunk within the limit; the samples come back bit for bit (these fields are f64).
  EXPECT_EQ(QueryMaxChunk(db->handle(), id), kMaxChunkTicks);
  std::vector<haptics::ServoSample> out;
  s = db->ReadRecording(id, &out);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_EQ(out.size(), static_cast<std::size_t>(kTicks));
  for (int i = 0; i < kTicks; ++i) {
    const haptics::ServoSample e = Sample(i);
    ASSERT_EQ(out[static_cast<std::size_t>(i)].tick, i);
    ASSERT_EQ(out[static_cast<std::size_t>(i)].force_n, e.force_n);
    ASSERT_EQ(out[static_cast<std::size_t>(i)].contact[0].object, e.contact[0].object);
  }
}

TEST_F(RecorderTest, PartialChunkIsCommittedAfterTheTimeoutWithoutFinish) {
  std::unique_ptr<Database> db;
  const std::int64_t id = NewSession(&db);
  std::unique_ptr<Recorder> rec;
  ASSERT_TRUE(Recorder::Start(path_, id, &rec).ok());
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(rec->Push(Sample(i)));
  // Ten samples never fill a chunk: only the 100 ms timeout can commit them.
  ASSERT_TRUE(WaitFor([&] { return rec->stats().chunks_written == 1; }));
  SessionRow row;
  ASSERT_TRUE(db->GetSession(id, &row).ok());
  EXPECT_EQ(row.recorded_ticks, 10);
  EXPECT_EQ(row.chunks, 1);
  EXPECT_GE(rec->stats().max_chunk_latency_s, 0.1);  // by construction: committed at >= 100 ms
  rec.reset();  // the destructor finishes
}

TEST_F(RecorderTest, PushAllocatesNothing) {
  std::unique_ptr<Database> db;
  const std::int64_t id = NewSession(&db);
  std::unique_ptr<Recorder> rec;
  ASSERT_TRUE(Recorder::Start(path_, id, &rec).ok());
  const haptics::ServoSample sample = Sample(1);
  // Counted on this (the producer's) thread only: the recorder thread allocates its blobs.
  const long before = test::ThreadAllocationCount();
  int accepted = 0;
  for (int i = 0; i < 2000; ++i) accepted += rec->Push(sample) ? 1 : 0;
  EXPECT_EQ(test::ThreadAllocationCount() - before, 0);
  EXPECT_EQ(accepted, 2000);
  EXPECT_TRUE(rec->Finish().ok());
}

TEST_F(RecorderTest, FullQueueDropsAndCountsWhileTheWriterIsBlocked) {
  std::unique_ptr<Database> db;
  const std::int64_t id = NewSession(&db);
  std::unique_ptr<Recorder> rec;
  ASSERT_TRUE(Recorder::Start(path_, id, &rec).ok());
  // Hold the write lock: the recorder's first commit waits in its busy handler (up to 5 s).
  ASSERT_EQ(sqlite3_exec(db->handle(), "BEGIN IMMEDIATE", nullptr, nullptr, nullptr), SQLITE_OK);
  constexpr int kPushes = 20000;
  int accepted = 0;
  for (int i = 0; i < kPushes; ++i) accepted += rec->Push(Sample(i)) ? 1 : 0;
  ASSERT_EQ(sqlite3_exec(db->handle(), "COMMIT", nullptr, nullptr, nullptr), SQLITE_OK);
  // The queue holds 16384; the thread can hold one batch of kMaxChunkTicks while it waits.
  EXPECT_LE(accepted, 16384 + kMaxChunkTicks);
  ASSERT_TRUE(rec->Finish().ok());
  const RecorderStats st = rec->stats();
  EXPECT_EQ(st.samples_pushed, accepted);
  EXPECT_EQ(st.samples_pushed + st.samples_dropped, kPushes);
  EXPECT_EQ(st.ticks_written, accepted);
  EXPECT_EQ(st.write_errors, 0);
  std::vector<haptics::ServoSample> out;
  ASSERT_TRUE(db->ReadRecording(id, &out).ok());
  EXPECT_EQ(static_cast<int>(out.size()), accepted);
}

// A failed write (a full disk, issue 14 item 11; here a trigger that refuses inserts while a flag
// row exists) ends the recording: nothing after it is written even when writes work again, so the
// stored recording is exactly the first ticks_written samples, in order and contiguous.
TEST_F(RecorderTest, AfterAFailedWriteNothingMoreIsWrittenSoTheRecordingStaysAPrefix) {
  std::unique_ptr<Database> db;
  const std::int64_t id = NewSession(&db);
  std::unique_ptr<Recorder> rec;
  ASSERT_TRUE(Recorder::Start(path_, id, &rec).ok());
  ASSERT_EQ(sqlite3_exec(db->handle(),
                         "CREATE TABLE fail_writes(x); CREATE TRIGGER fail_recordings BEFORE INSERT "
                         "ON recordings WHEN EXISTS (SELECT 1 FROM fail_writes) BEGIN SELECT "
                         "RAISE(ABORT, 'database or disk is full'); END;",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  std::int64_t tick = 0;
  for (; tick < 3 * kMaxChunkTicks; ++tick) ASSERT_TRUE(rec->Push(Sample(tick)));
  ASSERT_TRUE(WaitFor([&] { return rec->stats().chunks_written == 3; }));
  ASSERT_EQ(sqlite3_exec(db->handle(), "INSERT INTO fail_writes VALUES (1)", nullptr, nullptr, nullptr),
            SQLITE_OK);
  for (; tick < 4 * kMaxChunkTicks; ++tick) ASSERT_TRUE(rec->Push(Sample(tick)));
  ASSERT_TRUE(WaitFor([&] { return rec->stats().write_errors >= 1; }));
  ASSERT_EQ(sqlite3_exec(db->handle(), "DELETE FROM fail_writes", nullptr, nullptr, nullptr), SQLITE_OK);
  for (; tick < 6 * kMaxChunkTicks; ++tick) ASSERT_TRUE(rec->Push(Sample(tick)));
  const core::Status finished = rec->Finish();
  ASSERT_FALSE(finished.ok());
  EXPECT_NE(finished.message().find("database or disk is full"), std::string::npos)
      << finished.message();
  const RecorderStats st = rec->stats();
  EXPECT_EQ(st.ticks_written, 3 * kMaxChunkTicks);
  EXPECT_EQ(st.chunks_written, 3);
  EXPECT_GE(st.write_errors, 2);  // the failed chunk and every one after it
  std::vector<haptics::ServoSample> out;
  ASSERT_TRUE(db->ReadRecording(id, &out).ok());
  ASSERT_EQ(static_cast<int>(out.size()), 3 * kMaxChunkTicks);
  for (int k = 0; k < static_cast<int>(out.size()); ++k) {
    ASSERT_EQ(out[static_cast<std::size_t>(k)].tick, k);
    ASSERT_EQ(out[static_cast<std::size_t>(k)].force_n, Sample(k).force_n);
  }
}

TEST_F(RecorderTest, StartNeedsARecordingSession) {
  std::unique_ptr<Database> db;
  const std::int64_t id = NewSession(&db);
  std::unique_ptr<Recorder> rec;
  core::Status s = Recorder::Start(path_, id + 1, &rec);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("no session"), std::string::npos) << s.message();
  ASSERT_TRUE(db->FinishSession(id, SessionEnd()).ok());
  s = Recorder::Start(path_, id, &rec);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("is completed, not recording"), std::string::npos) << s.message();
  s = Recorder::Start((dir_ / "missing.db").string(), id, &rec);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("no database at"), std::string::npos) << s.message();
  EXPECT_FALSE(rec);
}

TEST_F(RecorderTest, ReaderWithAnOpenSnapshotDoesNotBlockTheRecorder) {
  std::unique_ptr<Database> db;
  const std::int64_t id = NewSession(&db);
  std::unique_ptr<Recorder> rec;
  ASSERT_TRUE(Recorder::Start(path_, id, &rec).ok());
  for (int i = 0; i < 100; ++i) rec->Push(Sample(i));
  ASSERT_TRUE(WaitFor([&] { return rec->stats().chunks_written == 1; }));
  // A reader holds a read transaction (its snapshot: one chunk) ...
  std::unique_ptr<Database> reader;
  ASSERT_TRUE(Database::Open(path_, false, &reader).ok());
  ASSERT_EQ(sqlite3_exec(reader->handle(), "BEGIN", nullptr, nullptr, nullptr), SQLITE_OK);
  std::vector<haptics::ServoSample> out;
  ASSERT_TRUE(reader->ReadRecording(id, &out).ok());
  EXPECT_EQ(out.size(), 100u);
  // ... while the recorder commits four more chunks (in a rollback journal this would wait for the
  // reader's lock and fail with SQLITE_BUSY after 5 s).
  for (int i = 100; i < 500; ++i) rec->Push(Sample(i));
  ASSERT_TRUE(WaitFor([&] { return rec->stats().chunks_written == 5; }));
  EXPECT_EQ(rec->stats().write_errors, 0);
  ASSERT_TRUE(reader->ReadRecording(id, &out).ok());
  EXPECT_EQ(out.size(), 100u);  // still its snapshot
  ASSERT_EQ(sqlite3_exec(reader->handle(), "COMMIT", nullptr, nullptr, nullptr), SQLITE_OK);
  ASSERT_TRUE(reader->ReadRecording(id, &out).ok());
  EXPECT_EQ(out.size(), 500u);
  SessionRow row;
  ASSERT_TRUE(reader->GetSession(id, &row).ok());
  EXPECT_EQ(row.chunks, 5);
  EXPECT_EQ(row.status, SessionStatus::kRecording);
  EXPECT_TRUE(rec->Finish().ok());
}

// The child's stdout, line by line, without blocking longer than asked.
class ChildOutput {
 public:
  explicit ChildOutput(int fd) : fd_(fd) {}
  // Reads what is available within `timeout_ms`; false at end of file.
  bool Read(int timeout_ms, std::vector<std::string>* lines) {
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, timeout_ms) <= 0) return true;
    char buffer[4096];
    const ssize_t n = read(fd_, buffer, sizeof(buffer));
    if (n <= 0) return false;
    pending_.append(buffer, static_cast<std::size_t>(n));
    std::size_t nl;
    while ((nl = pending_.find('\n')) != std::string::npos) {
      lines->push_back(pending_.substr(0, nl));
      pending_.erase(0, nl + 1);
    }
    return true;
  }

 private:
  int fd_;
  std::string pending_;
};

TEST_F(RecorderTest, KillNineLosesAtMostTheLastChunk) {
  fs::create_directories(dir_);
  // Start the child with its stdout on a pipe.
  int pipe_fd[2];
  ASSERT_EQ(pipe(pipe_fd), 0);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, pipe_fd[1], STDOUT_FILENO);
  posix_spawn_file_actions_addclose(&actions, pipe_fd[0]);
  posix_spawn_file_actions_addclose(&actions, pipe_fd[1]);
  std::string child_path = PLIANT_RECORD_CHILD;
  std::vector<char*> argv = {child_path.data(), path_.data(), nullptr};
  pid_t pid = 0;
  ASSERT_EQ(posix_spawn(&pid, child_path.c_str(), &actions, nullptr, argv.data(), environ), 0) << child_path;
  posix_spawn_file_actions_destroy(&actions);
  close(pipe_fd[1]);
  ChildOutput output(pipe_fd[0]);
  struct Reaper {  // kills and reaps the child on every exit path
    pid_t pid;
    ~Reaper() {
      if (pid > 0) {
        kill(pid, SIGKILL);
        waitpid(pid, nullptr, 0);
      }
    }
  } reaper{pid};

  // Its session id, then "pushed N" lines while a reader of ours watches the chunks arrive.
  std::int64_t session = -1, last_pushed = 0, reader_saw_chunks = 0, reader_saw_ticks = 0;
  std::unique_ptr<Database> reader;
  std::vector<std::string> lines;
  const auto deadline = Clock::now() + kHangGuard;
  while (Clock::now() < deadline) {
    ASSERT_TRUE(output.Read(20, &lines)) << "child exited early";
    for (const std::string& l : lines) {
      if (l.rfind("session ", 0) == 0) session = std::stoll(l.substr(8));
      if (l.rfind("pushed ", 0) == 0) last_pushed = std::stoll(l.substr(7));
    }
    lines.clear();
    if (session < 0) continue;
    if (!reader) {
      ASSERT_TRUE(Database::Open(path_, false, &reader).ok());
    }
    SessionRow row;
    ASSERT_TRUE(reader->GetSession(session, &row).ok());
    EXPECT_EQ(row.status, SessionStatus::kRecording);  // our Open() did not mark the live child
    std::vector<haptics::ServoSample> partial;
    const core::Status s = reader->ReadRecording(session, &partial);  // reading during the recording
    ASSERT_TRUE(s.ok()) << s.message();
    reader_saw_chunks = row.chunks;
    reader_saw_ticks = static_cast<std::int64_t>(partial.size());
    if (row.chunks >= 5) break;
  }
  ASSERT_GE(reader_saw_chunks, 5) << "the child committed too few chunks before the hang guard";
  EXPECT_EQ(reader->interrupted_on_open(), 0);
  reader.reset();

  // 60 ms more, so that the kill lands inside a chunk (the 6th is 60 % full), then kill -9 and
  // read what the child printed before dying.
  const auto kill_at = Clock::now() + std::chrono::milliseconds(60);
  while (Clock::now() < kill_at) ASSERT_TRUE(output.Read(5, &lines));
  ASSERT_EQ(kill(pid, SIGKILL), 0);
  while (output.Read(1000, &lines)) {
  }
  for (const std::string& l : lines)
    if (l.rfind("pushed ", 0) == 0) last_pushed = std::stoll(l.substr(7));
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  reaper.pid = 0;
  close(pipe_fd[0]);
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL);

  // The next open marks the session interrupted; the file is sound.
  std::unique_ptr<Database> db;
  core::Status s = Database::Open(path_, false, &db);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(db->interrupted_on_open(), 1);
  std::string integrity;
  ASSERT_TRUE(db->IntegrityCheck(&integrity).ok());
  EXPECT_EQ(integrity, "ok");
  SessionRow row;
  ASSERT_TRUE(db->GetSession(session, &row).ok());
  EXPECT_EQ(row.status, SessionStatus::kInterrupted);
  std::vector<haptics::ServoSample> samples;
  s = db->ReadRecording(session, &samples);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(row.ticks, static_cast<std::int64_t>(samples.size()));
  for (std::size_t i = 0; i < samples.size(); ++i) ASSERT_EQ(samples[i].tick, static_cast<std::int64_t>(i));
  // Lost ticks against the last count the child printed (which is <= what it had pushed when it
  // died). At most: the batch under construction or being committed (kMaxChunkTicks), the samples
  // pushed after that batch closed and still queued (one 5 ms poll, plus the commit's own time),
  // one report interval (50 ticks) for a count printed while its batch was still open, and a
  // 50-tick margin for the recorder thread being descheduled 50 ms on a loaded 2-core machine.
  const std::int64_t bound = last_pushed - kMaxChunkTicks - 50 - 50;
  EXPECT_GE(static_cast<std::int64_t>(samples.size()), bound) << "last reported " << last_pushed;
  // Everything the reader read back while the child lived survived the kill (a chunk holds at
  // most kMaxChunkTicks, fewer when the recorder flushed on time, so five chunks are not 500).
  EXPECT_GE(static_cast<std::int64_t>(samples.size()), reader_saw_ticks);
  EXPECT_GE(reader_saw_ticks, 5);
  std::printf("kill -9: child reported %lld pushed, %zu recorded (bound %lld)\n", static_cast<long long>(last_pushed),
              samples.size(), static_cast<long long>(bound));

  // A second open marks nothing.
  db.reset();
  ASSERT_TRUE(Database::Open(path_, false, &db).ok());
  EXPECT_EQ(db->interrupted_on_open(), 0);
}

}  // namespace
}  // namespace pliant::curriculum
