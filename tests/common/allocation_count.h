#pragma once
// Allocation counting for tick-path tests (core and haptics). allocation_counter.cpp, linked into
// each test executable, replaces every form of the global operator new and counts each call twice: in a process-wide counter and in a
// per-thread counter, so that a test can count what the servo thread allocates while the test thread
// (gtest, a consumer) goes on allocating.

namespace pliant::test {

/// Number of global operator new calls made so far in this process (all threads).
long AllocationCount();
/// Number of global operator new calls made so far by the calling thread.
long ThreadAllocationCount();

/// Allocations made (by any thread) while `f` runs.
template <typename F>
long CountAllocations(F&& f) {
  const long before = AllocationCount();
  f();
  return AllocationCount() - before;
}

}  // namespace pliant::test
