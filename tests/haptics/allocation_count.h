#pragma once
// Allocation counting for the haptics tests. allocation_counter.cpp replaces every form of the global
// operator new of pliant_haptics_tests and counts each call twice: in a process-wide counter and in a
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
