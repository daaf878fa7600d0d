#pragma once
/// \file contact_report.h
/// The report of `pliant_bench contact`: medians per case and triangle count, the setup checks,
/// and the issue-3 targets as same-run ratios (JSON on stdout with --json, else a table).

#include <ostream>
#include <vector>

#include "contact_bench.h"
#include "rod_reporter.h"

namespace pliant::bench {

/// Writes `{"machine", "cases": [{"name", "triangles", "median_ns", ...}], "checks", "ratios"}`.
void PrintContactJson(RodReporter& reporter, const std::vector<CaseInfo>& cases,
                      const std::vector<DistanceCheck>& checks, const MachineInfo& machine,
                      std::ostream& out);

/// Writes the readable table and the targets.
void PrintContactTable(RodReporter& reporter, const std::vector<CaseInfo>& cases,
                       const std::vector<DistanceCheck>& checks, const MachineInfo& machine,
                       std::ostream& out);

}  // namespace pliant::bench
