#pragma once
// Allocation counting for tick-path tests. solve_allocation_test.cpp replaces every form of the
// global operator new of pliant_core_tests and counts each call; any test in that executable can read
// the counter.

namespace pliant::test {

/// Number of global operator new calls made so far in this process.
long AllocationCount();

/// Allocations made while `f` runs.
template <typename F>
long CountAllocations(F&& f) {
  const long before = AllocationCount();
  f();
  return AllocationCount() - before;
}

}  // namespace pliant::test
