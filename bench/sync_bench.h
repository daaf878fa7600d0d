#pragma once
/// \file sync_bench.h
/// `pliant_bench sync`: a classroom of stations pushing their sessions to one PostgreSQL server at
/// once (docs/PERFORMANCE.md, "Classroom sync"): sessions/s, MB/s, push latency p50/p99, the
/// server's CPU, and a school of 40 stations x 8 h a day on paper.

#include <iosfwd>
#include <string>

namespace pliant::bench {

struct SyncBenchOptions {
  bool json = false;
  bool quick = false;       ///< 4 stations x 1 session of 5 s (the smoke test)
  int stations = 0;         ///< 0: 40 (quick: 4)
  int sessions = 0;         ///< per station; 0: 3 (quick: 1)
  double seconds = 0.0;     ///< per session; 0: 60 (quick: 5)
  std::string server_url;   ///< a superuser's URL; empty: a private cluster (scripts/pg-cluster)
};

/// Runs the benchmark and prints the table (or one JSON object) to `out`. Exit code 0 when every
/// session reached the server once and complete.
int RunSyncBench(const SyncBenchOptions& options, std::ostream& out);

}  // namespace pliant::bench
