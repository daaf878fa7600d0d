#pragma once
/// \file bench_case.h
/// The plumbing every benchmark case shares: an owner that keeps cases alive until the program
/// ends, the timed loop (allocations per iteration go into a counter) and registration as
/// "name/size" with Google Benchmark (size: nodes for `rod`, triangles for `contact`).
/// A case is a class derived from CaseBase with `bool Step(size_t i)`.

#include <benchmark/benchmark.h>

#include <memory>
#include <string>
#include <vector>

#include "rod_bench.h"

namespace pliant::bench {

/// Owner of every case; cases live until the program ends.
class CaseBase {
 public:
  virtual ~CaseBase() = default;
};

/// The cases registered so far.
inline std::vector<std::unique_ptr<CaseBase>>& CaseStore() {
  static std::vector<std::unique_ptr<CaseBase>> store;
  return store;
}

/// The timed loop shared by every case: allocations per iteration go into a counter.
template <class C>
void RunCase(benchmark::State& state, C* c) {
  size_t i = 0;
  bool ok = true;
  const long allocs_before = AllocationCount();
  for (auto _ : state) {
    ok = c->Step(i++) && ok;
  }
  const long allocs_after = AllocationCount();
  if (!ok) state.SkipWithError("solver reported a failure (singular matrix or non-finite value)");
  if (allocs_before >= 0 && state.iterations() > 0) {
    state.counters["allocs_per_iter"] =
        static_cast<double>(allocs_after - allocs_before) / static_cast<double>(state.iterations());
  }
}

/// Registers a case that only reports `error` (its setup failed) as "name/size".
inline void RegisterError(const std::string& name, int size, const std::string& error,
                          std::vector<CaseInfo>* cases) {
  const std::string full = name + "/" + std::to_string(size);
  benchmark::RegisterBenchmark(full.c_str(), [error](benchmark::State& st) {
    st.SkipWithError(error.c_str());
    for (auto _ : st) {
    }
  });
  cases->push_back({name, size});
}

/// Registers an already set-up case as "name/size", or a case that reports `error` if its Setup()
/// failed.
template <class C>
void Register(const std::string& name, int size, std::unique_ptr<C> c, bool ok,
              const std::string& error, std::vector<CaseInfo>* cases) {
  if (!ok) {
    RegisterError(name, size, error, cases);
    return;
  }
  const std::string full = name + "/" + std::to_string(size);
  C* raw = c.get();
  CaseStore().push_back(std::move(c));
  benchmark::RegisterBenchmark(full.c_str(), [raw](benchmark::State& st) { RunCase(st, raw); })
      ->Unit(benchmark::kNanosecond)
      ->UseRealTime();
  cases->push_back({name, size});
}

}  // namespace pliant::bench
