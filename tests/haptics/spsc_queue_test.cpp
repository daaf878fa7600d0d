#include "pliant/haptics/spsc_queue.h"

#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <cstdint>
#include <thread>

#include "allocation_count.h"
#include "pliant/haptics/servo_client.h"

namespace pliant::haptics {
namespace {

// A payload whose words are all derived from its sequence number: a torn copy (words from two
// different pushes) breaks the relation.
struct Payload {
  std::uint64_t seq = 0;
  std::array<std::uint64_t, 15> words{};
  static Payload Make(std::uint64_t s) {
    Payload p;
    p.seq = s;
    for (std::size_t i = 0; i < p.words.size(); ++i) p.words[i] = s * 2654435761u + i;
    return p;
  }
  bool Consistent() const {
    for (std::size_t i = 0; i < words.size(); ++i)
      if (words[i] != seq * 2654435761u + i) return false;
    return true;
  }
};

TEST(SpscQueue, FifoOrderCapacityAndDropCount) {
  SpscQueue<int> q(4);
  EXPECT_EQ(q.capacity(), 4u);
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(q.TryPush(i));
  EXPECT_FALSE(q.TryPush(99));  // full: dropped, not blocked
  EXPECT_EQ(q.dropped(), 1u);
  EXPECT_EQ(q.SizeApprox(), 4u);
  int v = -1;
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(q.TryPop(&v));
    EXPECT_EQ(v, i);
  }
  EXPECT_FALSE(q.TryPop(&v));
  // Wrap around the ring many times: order kept, every slot usable.
  for (int round = 0; round < 10; ++round) {
    for (int i = 0; i < 4; ++i) ASSERT_TRUE(q.TryPush(round * 10 + i));
    for (int i = 0; i < 4; ++i) {
      ASSERT_TRUE(q.TryPop(&v));
      EXPECT_EQ(v, round * 10 + i);
    }
  }
  EXPECT_EQ(q.pushed(), 44u);
  EXPECT_EQ(q.dropped(), 1u);
}

TEST(SpscQueue, ZeroCapacityIsRaisedToOne) {
  SpscQueue<int> q(0);
  EXPECT_EQ(q.capacity(), 1u);
  EXPECT_TRUE(q.TryPush(1));
  EXPECT_FALSE(q.TryPush(2));
}

TEST(SpscQueue, PushAndPopAllocateNothing) {
  SpscQueue<ServoSample> q(16);
  ServoSample s, out;
  const long n = test::CountAllocations([&] {
    for (int i = 0; i < 1000; ++i) {
      s.tick = i;
      q.TryPush(s);
      if (i % 2) q.TryPop(&out);
    }
  });
  EXPECT_EQ(n, 0);
}

// Two threads, a producer that never waits: whatever arrives arrives in order and untorn, and
// arrived + dropped = pushed attempts.
TEST(SpscQueue, TwoThreadStressKeepsOrderNoTearingAndCountsDrops) {
  constexpr std::uint64_t kCount = 100000;
  SpscQueue<Payload> q(64);
  std::atomic<bool> done{false};
  std::thread producer([&] {
    for (std::uint64_t s = 0; s < kCount; ++s) {
      q.TryPush(Payload::Make(s));
      if (s % 64 == 0) std::this_thread::yield();  // let the consumer run on a busy box too
    }
    done.store(true, std::memory_order_release);
  });
  std::uint64_t received = 0;
  std::uint64_t torn = 0;
  std::uint64_t out_of_order = 0;
  std::int64_t last = -1;
  Payload p;
  for (;;) {
    if (q.TryPop(&p)) {
      ++received;
      if (!p.Consistent()) ++torn;
      if (static_cast<std::int64_t>(p.seq) <= last) ++out_of_order;
      last = static_cast<std::int64_t>(p.seq);
    } else if (done.load(std::memory_order_acquire) && q.SizeApprox() == 0) {
      break;
    }
  }
  producer.join();
  while (q.TryPop(&p)) ++received;
  EXPECT_EQ(torn, 0u);
  EXPECT_EQ(out_of_order, 0u);
  EXPECT_EQ(received + q.dropped(), kCount);
  EXPECT_EQ(received, q.pushed());
  std::printf("[ stress   ] %llu received, %llu dropped of %llu\n", static_cast<unsigned long long>(received),
              static_cast<unsigned long long>(q.dropped()), static_cast<unsigned long long>(kCount));
}

// A producer that retries on full delivers every value exactly once, in order.
TEST(SpscQueue, TwoThreadRetryingProducerDeliversEverythingInOrder) {
  constexpr std::uint64_t kCount = 200000;
  SpscQueue<Payload> q(8);
  std::thread producer([&] {
    for (std::uint64_t s = 0; s < kCount; ++s) {
      const Payload p = Payload::Make(s);
      while (!q.TryPush(p)) std::this_thread::yield();
    }
  });
  std::uint64_t expected = 0;
  std::uint64_t bad = 0;
  Payload p;
  while (expected < kCount) {
    if (!q.TryPop(&p)) continue;
    if (p.seq != expected || !p.Consistent()) ++bad;
    ++expected;
  }
  producer.join();
  EXPECT_EQ(bad, 0u);
  EXPECT_EQ(q.pushed(), kCount);
  EXPECT_EQ(q.SizeApprox(), 0u);
}

TEST(LatestValue, StoreThenLoadAndVersion) {
  LatestValue<Payload> slot(Payload::Make(7));
  EXPECT_EQ(slot.version(), 0u);
  EXPECT_EQ(slot.Load().seq, 7u);
  slot.Store(Payload::Make(8));
  slot.Store(Payload::Make(9));
  EXPECT_EQ(slot.version(), 2u);
  const Payload p = slot.Load();
  EXPECT_EQ(p.seq, 9u);
  EXPECT_TRUE(p.Consistent());
}

TEST(LatestValue, HoldsEigenStructsBitForBit) {
  LatestValue<ServoSample> slot;
  ServoSample s;
  s.tick = 42;
  s.pose.rotation << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  s.pose.position_m = Eigen::Vector3d(0.1, -0.2, 0.3);
  s.force_n = Eigen::Vector3d(1.5, 2.5, -3.5);
  slot.Store(s);
  const ServoSample r = slot.Load();
  EXPECT_EQ(r.tick, 42);
  EXPECT_EQ(r.pose.rotation, s.pose.rotation);
  EXPECT_EQ(r.pose.position_m, s.pose.position_m);
  EXPECT_EQ(r.force_n, s.force_n);
}

// One writer storing as fast as it can, two readers: every snapshot is consistent and the sequence
// a reader sees never goes backwards.
TEST(LatestValue, TwoThreadStressSnapshotsAreNeverTorn) {
  constexpr std::uint64_t kStores = 200000;
  LatestValue<Payload> slot(Payload::Make(0));
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (std::uint64_t s = 1; s <= kStores; ++s) {
      slot.Store(Payload::Make(s));
      if (s % 32 == 0) std::this_thread::yield();  // let the readers run on a busy box too
    }
    done.store(true, std::memory_order_release);
  });
  std::atomic<std::uint64_t> torn{0}, backwards{0}, reads{0};
  auto reader = [&] {
    std::uint64_t last = 0;
    while (!done.load(std::memory_order_acquire)) {
      const Payload p = slot.Load();
      reads.fetch_add(1, std::memory_order_relaxed);
      if (!p.Consistent()) torn.fetch_add(1);
      if (p.seq < last) backwards.fetch_add(1);
      last = p.seq;
    }
  };
  std::thread r1(reader), r2(reader);
  writer.join();
  r1.join();
  r2.join();
  EXPECT_EQ(torn.load(), 0u);
  EXPECT_EQ(backwards.load(), 0u);
  EXPECT_EQ(slot.Load().seq, kStores);
  EXPECT_EQ(slot.version(), kStores);
  std::printf("[ stress   ] %llu consistent reads during %llu stores\n",
              static_cast<unsigned long long>(reads.load()), static_cast<unsigned long long>(kStores));
}

}  // namespace
}  // namespace pliant::haptics
