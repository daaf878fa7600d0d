#pragma once
/// \file tick_bench.h
/// `pliant_bench tick`: the full haptic tick (device pose -> collision -> contact -> rod -> force ->
/// safety) of every shipped scene with its demo script, at 10, 20 and 50 elements, linear and
/// co-rotational; the budget approximations' force error against a full update every tick on the
/// same poses; and the real-time servo thread's period jitter with and without a competing load.
/// Each tick case also gives the cost per part (issue 13): the collision on the ticks that collide
/// and the rest of the tool tick (prediction, contact set-up, Newton or PGS, filter), p50/p99.
/// Not Google Benchmark: a tick's cost depends on where the script is (free, touching, pressing),
/// so the distribution over a whole script is what is reported (p50, p99, max; medians of runs).

#include <iosfwd>
#include <vector>

namespace pliant::bench {

/// What `pliant_bench tick` runs. The defaults are the full bench.
struct TickBenchOptions {
  bool json = false;
  /// One run per case of the first 1.5 s of each script, 20 elements, 0.5 s jitter runs (the CI
  /// smoke test; the tube scenes have no contact yet in that window).
  bool quick = false;
  /// Only the tick table and the issue-13 cost targets: no budget table, jitter or MuJoCo peer.
  bool ticks_only = false;
  int runs = 0;                 ///< runs per case (0: 5, or 1 with `quick`)
  std::vector<int> elements;    ///< element counts (empty: 10, 20, 50, or 20 with `quick`)
};

/// Runs the tick benchmark and prints the table (or one JSON object with `json`) to `out`, with
/// the cost targets of issue 13 evaluated on the same run. Returns the exit code.
int RunTickBench(const TickBenchOptions& options, std::ostream& out);

}  // namespace pliant::bench
