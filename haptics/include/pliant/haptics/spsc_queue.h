#pragma once
/// \file spsc_queue.h
/// Wait-free channels between the servo thread and the rest of the program.
///  - SpscQueue<T>: a bounded single-producer single-consumer ring (servo -> recorder samples, control
///    -> servo commands). TryPush never blocks: when the ring is full the value is dropped and counted,
///    because the servo tick must never wait for a slow consumer.
///  - LatestValue<T>: a single-writer slot holding the newest value (servo -> renderer state, per-second
///    statistics). The writer never waits; any number of readers get a consistent (untorn) snapshot.
///
/// Design note.
///  - SpscQueue is Lamport's ring (Lamport 1983, "Specifying concurrent program modules") with
///    monotonically increasing 64-bit head and tail counters (no wrap-around ambiguity, all `capacity`
///    slots usable), acquire/release on the counters so that a slot's contents are published by the
///    counter store, each counter on its own cache line, and a cached copy of the other side's counter so
///    that a push or pop touches the shared line only when the cached value says the ring looks
///    full/empty (the "cached index" refinement used by folly::ProducerConsumerQueue and rigtorp's
///    SPSCQueue). Both operations are wait-free: a bounded number of steps, no loop on the other side.
///  - LatestValue is a seqlock (Lameter 2005; Linux `seqcount_t`) whose payload is stored as an array
///    of relaxed std::atomic<std::uint64_t> words, the race-free formulation of Boehm 2012 ("Can
///    seqlocks get along with programming language memory models?", MSPC): the writer makes the
///    sequence odd, stores the words, makes it even; a reader copies the words and retries when the
///    sequence was odd or changed. The writer is wait-free (a fixed number of stores); a reader retries
///    only while a write overlaps its copy (a few hundred nanoseconds at 1 kHz writes).
///    Rejected alternative: a triple buffer. It is wait-free for both sides but admits one reader only,
///    and the renderer, the statistics display and a test may all read the servo state.
///  - T must be default-constructible and copy-assignable (SpscQueue), and bitwise copyable
///    (LatestValue: plain structs of numbers and fixed-size Eigen matrices, no pointers to owned memory).
///
/// Both allocate only in their constructor.

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <type_traits>

namespace pliant::haptics {

/// Size of a cache line (bytes): what separates the producer's and the consumer's indices.
inline constexpr std::size_t kCacheLineBytes = 64;

/// Bounded wait-free single-producer single-consumer ring. Exactly one thread may call TryPush()
/// and exactly one (other or the same) thread may call TryPop(); the accessors are safe from any thread.
template <typename T>
class SpscQueue {
 public:
  /// A ring of `capacity` slots (>= 1; 0 is raised to 1). Allocates here, never afterwards.
  explicit SpscQueue(std::size_t capacity)
      : capacity_(capacity == 0 ? 1 : capacity), slots_(new T[capacity_]) {}
  SpscQueue(const SpscQueue&) = delete;
  SpscQueue& operator=(const SpscQueue&) = delete;

  /// Producer: appends a copy of `value`. Returns false and counts a drop when the ring is full.
  bool TryPush(const T& value) noexcept {
    const std::uint64_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_cache_ >= capacity_) {
      // Looks full with the cached tail: refresh it from the consumer's line once.
      tail_cache_ = tail_.load(std::memory_order_acquire);
      if (head - tail_cache_ >= capacity_) {
        dropped_.store(dropped_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
        return false;
      }
    }
    slots_[head % capacity_] = value;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  /// Consumer: moves the oldest value into `*out`. Returns false when the ring is empty.
  bool TryPop(T* out) noexcept {
    const std::uint64_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_cache_) {
      head_cache_ = head_.load(std::memory_order_acquire);
      if (tail == head_cache_) return false;
    }
    *out = slots_[tail % capacity_];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

  /// Number of slots.
  std::size_t capacity() const noexcept { return capacity_; }
  /// Values pushed and not yet popped (a snapshot; exact when both sides are quiet).
  std::size_t SizeApprox() const noexcept {
    const std::uint64_t tail = tail_.load(std::memory_order_acquire);
    const std::uint64_t head = head_.load(std::memory_order_acquire);
    return head >= tail ? static_cast<std::size_t>(head - tail) : 0;
  }
  /// Values accepted by TryPush() so far.
  std::uint64_t pushed() const noexcept { return head_.load(std::memory_order_acquire); }
  /// Values refused by TryPush() because the ring was full.
  std::uint64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }

 private:
  const std::size_t capacity_;
  const std::unique_ptr<T[]> slots_;
  // Producer's line: its index, its cached view of the consumer's index, its drop counter.
  alignas(kCacheLineBytes) std::atomic<std::uint64_t> head_{0};
  std::uint64_t tail_cache_ = 0;
  std::atomic<std::uint64_t> dropped_{0};
  // Consumer's line.
  alignas(kCacheLineBytes) std::atomic<std::uint64_t> tail_{0};
  std::uint64_t head_cache_ = 0;
  // Keep whatever follows this object off the consumer's line.
  alignas(kCacheLineBytes) char pad_[1] = {};
};

/// Single-writer latest-value slot (seqlock). One thread calls Store(); any thread calls Load().
template <typename T>
class LatestValue {
  static_assert(std::is_trivially_destructible_v<T>,
                "LatestValue<T>: T must be a plain struct (bitwise copyable, nothing owned)");

 public:
  /// The slot starts holding `initial` (version 0).
  explicit LatestValue(const T& initial = T()) { Store(initial); version_base_ = 1; }
  LatestValue(const LatestValue&) = delete;
  LatestValue& operator=(const LatestValue&) = delete;

  /// Writer: publishes `value`. Wait-free: a fixed number of relaxed stores and two sequence stores.
  void Store(const T& value) noexcept {
    std::uint64_t buffer[kWords] = {};
    std::memcpy(static_cast<void*>(buffer), static_cast<const void*>(&value), sizeof(T));
    const std::uint64_t seq = seq_.load(std::memory_order_relaxed);
    seq_.store(seq + 1, std::memory_order_relaxed);  // odd: a write is in progress.
    std::atomic_thread_fence(std::memory_order_release);
    for (std::size_t i = 0; i < kWords; ++i) words_[i].store(buffer[i], std::memory_order_relaxed);
    seq_.store(seq + 2, std::memory_order_release);  // even: the words are consistent.
  }

  /// Reader: one attempt at a consistent copy. False (and `*out` untouched) when a write overlapped.
  bool TryLoad(T* out) const noexcept {
    const std::uint64_t before = seq_.load(std::memory_order_acquire);
    if (before & 1u) return false;
    std::uint64_t buffer[kWords];
    for (std::size_t i = 0; i < kWords; ++i) buffer[i] = words_[i].load(std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_acquire);
    const std::uint64_t after = seq_.load(std::memory_order_relaxed);
    if (before != after) return false;
    std::memcpy(static_cast<void*>(out), static_cast<const void*>(buffer), sizeof(T));
    return true;
  }

  /// Reader: a consistent copy, retrying while writes overlap (never blocks the writer).
  T Load() const noexcept {
    T value;
    while (!TryLoad(&value)) {
    }
    return value;
  }

  /// Number of Store() calls since construction (0: still the initial value).
  std::uint64_t version() const noexcept {
    return seq_.load(std::memory_order_acquire) / 2 - version_base_;
  }

 private:
  static constexpr std::size_t kWords = (sizeof(T) + sizeof(std::uint64_t) - 1) / sizeof(std::uint64_t);
  alignas(kCacheLineBytes) std::atomic<std::uint64_t> seq_{0};
  std::uint64_t version_base_ = 0;
  std::atomic<std::uint64_t> words_[kWords];
};

}  // namespace pliant::haptics
