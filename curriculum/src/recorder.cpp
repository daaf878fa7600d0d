// The recorder thread (database.h, Recorder). The producer's Push() is one SpscQueue::TryPush:
// wait-free, no lock, no allocation, no system call. The thread polls the queue (a 5 ms sleep
// when it is empty, no condition variable: a notify would put a futex call on the servo side),
// batches up to kMaxChunkTicks samples and commits a chunk when the batch is full or 100 ms after
// its first sample was popped. Rejected alternative: a condition variable signalled by Push().
// It would wake the thread sooner, but notify_one() is a system call whenever a waiter sleeps, and
// 5 ms of extra latency is little against the 100 ms chunk timeout.

#include <time.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include "pliant/curriculum/database.h"
#include "pliant/curriculum/recording.h"
#include "pliant/haptics/spsc_queue.h"

namespace pliant::curriculum {
namespace {

// Queue capacity (samples): 16.4 s at 1 kHz of slack behind a slow disk.
constexpr std::size_t kQueueCapacity = 16384;
// Longest a chunk waits for more samples after its first one (ns).
constexpr std::int64_t kChunkTimeoutNs = 100'000'000;
// Poll interval when the queue is empty. A wakeup costs 30-60 us of CPU on the virtual machines
// measured (timer and scheduler under a hypervisor): 2 ms polls alone were 1.4 % of a core, 5 ms
// polls 0.7 %. 5 ms keeps the 2 % budget at 1 kHz and adds at most 5 queued samples to what a
// kill -9 can lose (docs/DATABASE.md).
constexpr std::chrono::milliseconds kPollInterval(5);

std::int64_t ThreadCpuNs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

std::int64_t MonotonicNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

struct Recorder::Impl {
  Impl() : queue(kQueueCapacity) {}

  std::unique_ptr<Database> db;
  std::int64_t session_id = 0;
  haptics::SpscQueue<haptics::ServoSample> queue;
  std::thread thread;
  std::atomic<bool> stop{false};
  bool finished = false;
  // Written by the thread, read by stats() from any thread.
  std::atomic<std::int64_t> ticks_written{0};
  std::atomic<std::int64_t> chunks_written{0};
  std::atomic<std::int64_t> write_errors{0};
  std::atomic<std::int64_t> thread_cpu_ns{0};
  std::atomic<std::int64_t> max_latency_ns{0};
  // Written by the thread, read after join().
  core::Status first_error;

  void Run();
  void Commit(const std::vector<haptics::ServoSample>& batch, int count, std::int64_t first_arrival_ns,
              std::int64_t* chunk, std::int64_t* first_tick);
};

// Writes one chunk. After a failed write (a full disk, issue 14 item 11) nothing more is written:
// the stored recording is then exactly the session's first ticks_written ticks, contiguous and
// replayable, and a later chunk (space freed, a transient error) cannot land at the index and
// first tick of the lost one with later ticks in it. The error is counted and returned by Finish().
void Recorder::Impl::Commit(const std::vector<haptics::ServoSample>& batch, int count, std::int64_t first_arrival_ns,
                            std::int64_t* chunk, std::int64_t* first_tick) {
  if (!first_error.ok()) {
    write_errors.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  const std::vector<std::uint8_t> blob = EncodeChunkCompact(batch.data(), count);  // v2 (recording.h)
  const core::Status s = db->AppendChunk(session_id, *chunk, *first_tick, count, blob);
  if (s.ok()) {
    ++*chunk;
    *first_tick += count;
    ticks_written.fetch_add(count, std::memory_order_relaxed);
    chunks_written.fetch_add(1, std::memory_order_release);
    const std::int64_t latency = MonotonicNs() - first_arrival_ns;
    if (latency > max_latency_ns.load(std::memory_order_relaxed))
      max_latency_ns.store(latency, std::memory_order_relaxed);
  } else {
    write_errors.fetch_add(1, std::memory_order_relaxed);
    if (first_error.ok()) first_error = s;
  }
  thread_cpu_ns.store(ThreadCpuNs(), std::memory_order_relaxed);
}

void Recorder::Impl::Run() {
  std::vector<haptics::ServoSample> batch(kMaxChunkTicks);
  int count = 0;
  std::int64_t first_arrival_ns = 0;
  std::int64_t chunk = 0, first_tick = 0;
  for (;;) {
    // The stop flag is read before draining: every sample pushed before Finish() set it is seen.
    const bool stopping = stop.load(std::memory_order_acquire);
    bool popped = false;
    // Fill the batch; commit each time it is full.
    for (;;) {
      while (count < kMaxChunkTicks && queue.TryPop(&batch[static_cast<std::size_t>(count)])) {
        if (count == 0) first_arrival_ns = MonotonicNs();
        ++count;
        popped = true;
      }
      if (count < kMaxChunkTicks) break;
      Commit(batch, count, first_arrival_ns, &chunk, &first_tick);
      count = 0;
    }
    // A partial batch goes out after the timeout, or at the end.
    if (count > 0 && (stopping || MonotonicNs() - first_arrival_ns >= kChunkTimeoutNs)) {
      Commit(batch, count, first_arrival_ns, &chunk, &first_tick);
      count = 0;
    }
    if (stopping && count == 0 && queue.SizeApprox() == 0) break;
    if (!popped) std::this_thread::sleep_for(kPollInterval);
  }
  thread_cpu_ns.store(ThreadCpuNs(), std::memory_order_relaxed);
}

Recorder::Recorder() : impl_(std::make_unique<Impl>()) {}

Recorder::~Recorder() { Finish(); }

core::Status Recorder::Start(const std::string& db_path, std::int64_t session_id, std::unique_ptr<Recorder>* out) {
  out->reset();
  std::unique_ptr<Recorder> r(new Recorder());
  core::Status s = Database::Open(db_path, false, &r->impl_->db);
  if (!s.ok()) return core::Status::Error("recorder: " + s.message());
  SessionRow row;
  s = r->impl_->db->GetSession(session_id, &row);
  if (!s.ok()) return core::Status::Error("recorder: " + s.message());
  if (row.status != SessionStatus::kRecording)
    return core::Status::Error("recorder: session " + std::to_string(session_id) + " is " +
                               SessionStatusName(row.status) + ", not recording");
  if (row.chunks != 0)
    return core::Status::Error("recorder: session " + std::to_string(session_id) + " already has " +
                               std::to_string(row.chunks) + " recorded chunks");
  r->impl_->session_id = session_id;
  Impl* impl = r->impl_.get();
  r->impl_->thread = std::thread([impl] { impl->Run(); });
  *out = std::move(r);
  return core::Status::Ok();
}

bool Recorder::Push(const haptics::ServoSample& sample) noexcept { return impl_->queue.TryPush(sample); }

core::Status Recorder::Finish() {
  Impl& m = *impl_;
  if (!m.finished) {
    m.finished = true;
    m.stop.store(true, std::memory_order_release);
    if (m.thread.joinable()) m.thread.join();
    m.db.reset();
  }
  return m.first_error;
}

RecorderStats Recorder::stats() const {
  const Impl& m = *impl_;
  RecorderStats s;
  s.samples_pushed = static_cast<std::int64_t>(m.queue.pushed());
  s.samples_dropped = static_cast<std::int64_t>(m.queue.dropped());
  s.ticks_written = m.ticks_written.load(std::memory_order_relaxed);
  s.chunks_written = m.chunks_written.load(std::memory_order_acquire);
  s.write_errors = m.write_errors.load(std::memory_order_relaxed);
  s.thread_cpu_s = static_cast<double>(m.thread_cpu_ns.load(std::memory_order_relaxed)) * 1e-9;
  s.max_chunk_latency_s = static_cast<double>(m.max_latency_ns.load(std::memory_order_relaxed)) * 1e-9;
  return s;
}

}  // namespace pliant::curriculum
