#pragma once
/// \file rod_reporter.h
/// Collects every repetition of every case from Google Benchmark and prints the result once at the
/// end: one JSON object on stdout (`--json`) or a readable table with the ratio targets. Progress
/// goes to stderr so that stdout holds nothing but the result.

#include <benchmark/benchmark.h>

#include <map>
#include <string>
#include <vector>

#include "rod_bench.h"

namespace pliant::bench {

/// Per-case statistics over the repetitions (per-iteration wall time).
struct CaseResult {
  std::vector<double> samples_ns;  ///< one per repetition.
  double median_ns = 0.0;
  double min_ns = 0.0;
  double max_ns = 0.0;
  double allocs_per_iter = -1.0;   ///< largest over the repetitions; -1 = not counted.
  std::string error;               ///< set when the case was skipped with an error.
};

/// What the machine and the build are, for the report.
struct MachineInfo {
  int cpu_count = 0;
  std::string cpu_model;
  double mhz = 0.0;
  std::vector<double> load_avg;
  std::string lapack_vendor, lapack_library;
  std::string date_utc;
  std::string compiler;
  std::string benchmark_flags;  ///< the Google Benchmark flags in effect (defaults + user).
};

/// The Google Benchmark reporter of `pliant_bench rod` (also the sample collector of
/// `pliant_bench contact`, which prints its own report).
class RodReporter : public benchmark::BenchmarkReporter {
 public:
  bool ReportContext(const Context& context) override;
  void ReportRuns(const std::vector<Run>& runs) override;

  /// Writes the JSON object (one line per case) to `out`.
  void PrintJson(const std::vector<CaseInfo>& cases, const std::vector<CaseCheck>& checks,
                 const MachineInfo& machine, std::ostream& out);
  /// Writes the readable tables and the ratio targets to `out`.
  void PrintTable(const std::vector<CaseInfo>& cases, const std::vector<CaseCheck>& checks,
                  const MachineInfo& machine, std::ostream& out);

  /// Context facts Google Benchmark measured (MHz, load average) merged into `machine`.
  void FillMachine(MachineInfo* machine) const;

  /// Computes the medians (idempotent); Print* call it.
  void Finish();
  /// The result of case `name` registered as "name/size" (size: nodes, or triangles for the
  /// contact benchmark), or null when it was not measured. Call Finish first.
  const CaseResult* Find(const std::string& name, int size) const;

 private:

  std::map<std::string, CaseResult> results_;  ///< by "name/nodes".
  double mhz_ = 0.0;
  std::vector<double> load_avg_;
  bool finished_ = false;
};

}  // namespace pliant::bench
