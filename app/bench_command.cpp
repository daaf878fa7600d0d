#include "bench_command.h"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <iostream>

#include "app_paths.h"
#include "exit_codes.h"

namespace pliant::app {
namespace {

constexpr const char* kBenchUsage =
    "usage: pliant bench rod|contact|tick|record|sync [--json] [--quick] [benchmark options]\n"
    "\n"
    "rod: the rod solver benchmarks (the seed's Table 3: seed band LU, dense LU, LAPACK dgbsv and\n"
    "dpbsv, Eigen SimplicialLDLT, block-tridiagonal Cholesky, factor-once tick, one co-rotational\n"
    "iteration); --json prints {\"cases\": [{\"name\", \"nodes\", \"median_ns\"}, ...]}.\n"
    "contact: a 20-element rod's collision + contact tick and one element's capsule query against\n"
    "meshes of 10k, 100k and 1M triangles, beside CGAL's AABB tree and FCL in the same run; --json\n"
    "prints {\"cases\": [{\"name\", \"triangles\", \"median_ns\"}, ...]}.\n"
    "tick: the full haptic tick of every shipped scene's demo script at 10, 20 and 50 elements,\n"
    "linear and co-rotational (p50/p99 as a fraction of the 1 ms budget), the budget\n"
    "approximations' force error, and the real-time servo jitter with and without a competing\n"
    "load; --json prints {\"cases\": [{\"scene\", \"elements\", \"model\", \"p50_ns\", \"p99_ns\"}, ...],\n"
    "\"jitter\": {...}}.\n"
    "record: the trainee database's recording: sustained chunk insert rate (ticks/s against the\n"
    "100 000 target), the recorder thread's CPU share at 1 kHz and the servo jitter with and\n"
    "without recording.\n"
    "sync: a classroom: 40 stations (threads, each its own file and connection) pushing 3 sessions\n"
    "of 60 s at 1 kHz each to one PostgreSQL server at once (a private cluster, or --server URL of\n"
    "a superuser): sessions/s, MB/s, push latency p50/p99, server CPU, and a school of 40 stations\n"
    "x 8 h/day on paper; --stations N --sessions N --seconds S change the load.\n"
    "Each prints the median time of each case and the targets; other options go to pliant_bench.\n"
    "\n"
    "The benchmarks are the separate program pliant_bench next to pliant; it is built when the\n"
    "project is configured with -DPLIANT_BUILD_BENCHMARKS=ON (the default for a top-level "
    "build).\n";

}  // namespace

int RunBenchCommand(const std::vector<std::string>& args) {
  // 1. Command line: `bench --help`, or `bench rod ...`.
  if (args.empty()) {
    std::cerr << "pliant bench: missing benchmark name (see pliant bench --help)\n";
    return kExitBadInput;
  }
  if (args[0] == "-h" || args[0] == "--help") {
    std::cout << kBenchUsage;
    return kExitOk;
  }
  if (args[0] != "rod" && args[0] != "contact" && args[0] != "tick" && args[0] != "record" && args[0] != "sync") {
    std::cerr << "pliant bench: unknown benchmark \"" << args[0]
              << "\" (available: rod, contact, tick, record, sync; see pliant bench --help)\n";
    return kExitBadInput;
  }
  // 2. Find the sibling binary.
  const std::filesystem::path dir = ExecutableDir();
  const std::filesystem::path bench = dir / "pliant_bench";
  std::error_code ec;
  if (dir.empty() || !std::filesystem::is_regular_file(bench, ec) ||
      access(bench.c_str(), X_OK) != 0) {
    std::cerr
        << "pliant bench: benchmarks not built (configure with -DPLIANT_BUILD_BENCHMARKS=ON)\n";
    return kExitBadInput;
  }
  // 3. Replace this process: pliant_bench rod|contact [args...].
  std::vector<std::string> storage;
  storage.push_back(bench.string());
  storage.insert(storage.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& s : storage) argv.push_back(s.data());
  argv.push_back(nullptr);
  std::cout.flush();
  execv(bench.c_str(), argv.data());
  std::cerr << "pliant bench: cannot run " << bench.string() << " (" << std::strerror(errno)
            << ")\n";
  return kExitInternal;
}

}  // namespace pliant::app
