/// `pliant_bench rod|contact [--json] [--quick] [--benchmark_* ...]`: the rod solver benchmark
/// (rod_bench.h) and the collision + contact benchmark (contact_bench.h); docs/PERFORMANCE.md.
/// Timings never change the exit code: 0 after a run, 2 on bad arguments.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <iostream>
#include <string>
#include <thread>
#include <vector>

#include "contact_bench.h"
#include "contact_report.h"
#include "frame_bench.h"
#ifdef PLIANT_HAVE_MUJOCO
#include "mujoco_peer.h"
#endif
#include "rod_bench.h"
#include "rod_reporter.h"
#include "record_bench.h"
#include "sync_bench.h"
#include "tick_bench.h"

namespace {

constexpr const char* kUsage =
    "usage: pliant_bench rod|contact|tick|record|frame|mujoco|sync [--json] [--quick] [--benchmark_<flag>=<value> ...]\n"
    "sync [--stations N] [--sessions N] [--seconds S] [--server URL]:\n"
    "  40 stations push 3 sessions of 60 s at 1 kHz each to one PostgreSQL server at once\n"
    "  (sync_bench.h); sessions/s, MB/s, push latency, server CPU, a school on paper.\n"
    "rod:\n"
    "  Times the seed's per-tick procedure, its peers and Pliant's solvers on one cantilever\n"
    "  for 4..18, 50, 100, 200 nodes (6 DOF per node) and one co-rotational Newton iteration at\n"
    "  20 nodes; prints medians and the ratio targets of issue 2.\n"
    "contact:\n"
    "  Times one element capsule query, Pliant's segment distance, CGAL's AABB tree (segment and\n"
    "  point distance) and FCL's capsule distance against a 10k, 100k and 1M triangle mesh, and\n"
    "  the whole 20-element rod's collision + contact tick; prints medians and the targets of\n"
    "  issue 3.\n"
    "tick:\n"
    "  Runs every shipped scene's demo script through the full haptic tick (scripted stylus,\n"
    "  virtual time) at 10, 20 and 50 elements, linear and co-rotational, and co-rotational with\n"
    "  the distance field (\"corot+field\", bake shared per scene): p50/p99 tick cost as a\n"
    "  fraction of the 1 ms budget; the budget approximations' force error against a full update\n"
    "  every tick on the same poses; the real-time servo thread's period jitter with and without\n"
    "  a competing busy thread; where built with MuJoCo, the mujoco peer's rows after them.\n"
    "  Also at 10 kHz for the dental scenes (linear, 20 elements), and the issue-13 cost targets\n"
    "  evaluated on the same run. --ticks-only: the tick table and targets only; --runs N: runs\n"
    "  per case (default 5); --elements A,B,..: element counts (default 10,20,50).\n"
    "mujoco:\n"
    "  MuJoCo as a peer of the tick (built only with libmujoco-dev; also part of tick): the\n"
    "  20-element rod as capsule links with joint springs in a tube of capsule staves, driven\n"
    "  along Pliant's handle poses of canal_niti, vessel_probe and vessel_navigation at 1 ms;\n"
    "  cost per mj_step, the clamp force's jumps, the added inertia it needed to stay stable\n"
    "  (~2.5 min); --quick: the first 1.5 s of each script (no contact yet in these scripts).\n"
    "frame:\n"
    "  The training app's frame time on the default scene at 1280x800 (3D view + ImGui; needs a\n"
    "  display, e.g. xvfb-run) and the real-time servo's jitter and overruns without and with the\n"
    "  app rendering; --quick: 1 repeat of 1 s per phase, --long: 1 repeat of 30 s (default 3 of 5 s).\n"
    "  --json    print one JSON object {machine, cases, ratios} on stdout and nothing else\n"
    "  --quick   rod: nodes 4, 10, 18 only; contact: 10k and 100k triangles; 5 repetitions of\n"
    "            5 ms (default: 15 repetitions of 20 ms)\n"
    "  --benchmark_*  passed to Google Benchmark (e.g. --benchmark_repetitions=30,\n"
    "                 --benchmark_min_time=0.1, --benchmark_filter=lapack)\n";

/// "model name" of the first CPU in /proc/cpuinfo, or "unknown".
std::string CpuModel() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      const size_t colon = line.find(':');
      if (colon != std::string::npos) return line.substr(line.find_first_not_of(" \t", colon + 1));
    }
  }
  return "unknown";
}

std::string NowUtc() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace

int main(int argc, char** argv) {
  using pliant::bench::CaseCheck;
  using pliant::bench::CaseInfo;
  // 1. Arguments: the subcommand, our flags, and Google Benchmark's flags passed through.
  if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
    std::cerr << kUsage;
    return argc < 2 ? 2 : 0;
  }
  const std::string which = argv[1];
  if (which != "rod" && which != "contact" && which != "tick" && which != "record" &&
      which != "frame" && which != "mujoco" && which != "sync") {
    std::cerr << "pliant_bench: unknown benchmark \"" << which
              << "\" (expected rod, contact, tick, record, frame, mujoco or sync)\n";
    return 2;
  }
  if (which == "sync") {
    pliant::bench::SyncBenchOptions sync;
    for (int i = 2; i < argc; ++i) {
      const std::string a = argv[i];
      if (a == "--json") { sync.json = true; continue; }
      if (a == "--quick") { sync.quick = true; continue; }
      if ((a == "--stations" || a == "--sessions" || a == "--seconds" || a == "--server") && i + 1 < argc) {
        const std::string v = argv[++i];
        if (a == "--server") { sync.server_url = v; continue; }
        char* end = nullptr;
        const double x = std::strtod(v.c_str(), &end);
        if (v.empty() || *end != '\0' || !(x >= 1 && x <= 10000) || (a != "--seconds" && x != std::floor(x))) {
          std::cerr << "pliant_bench sync: " << a << " \"" << v << "\": expected "
                    << (a == "--seconds" ? "a number" : "an integer") << " from 1 to 10000\n";
          return 2;
        }
        if (a == "--stations") sync.stations = static_cast<int>(x);
        else if (a == "--sessions") sync.sessions = static_cast<int>(x);
        else sync.seconds = x;
        continue;
      }
      std::cerr << "pliant_bench sync: unknown or incomplete argument \"" << a
                << "\" (--stations N --sessions N --seconds S --server URL --quick --json)\n";
      return 2;
    }
    return pliant::bench::RunSyncBench(sync, std::cout);
  }
  bool json = false, quick = false, long_phases = false;
  pliant::bench::TickBenchOptions tick;
  std::vector<std::string> user_flags;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (which == "tick" && (a == "--runs" || a == "--elements")) {
      if (i + 1 >= argc) {
        std::cerr << "pliant_bench tick: " << a << " needs a value\n";
        return 2;
      }
      const std::string v = argv[++i];
      std::vector<int> values;
      std::size_t pos = 0;
      while (pos <= v.size()) {
        const std::size_t comma = std::min(v.find(',', pos), v.size());
        const std::string item = v.substr(pos, comma - pos);
        char* end = nullptr;
        const long n = std::strtol(item.c_str(), &end, 10);
        if (item.empty() || end == nullptr || *end != '\0' || n < 1 || n > 1000) {
          std::cerr << "pliant_bench tick: " << a << " \"" << v
                    << "\": expected " << (a == "--runs" ? "an integer" : "integers separated by commas")
                    << " from 1 to 1000\n";
          return 2;
        }
        values.push_back(static_cast<int>(n));
        pos = comma + 1;
      }
      if (a == "--runs") {
        if (values.size() != 1) {
          std::cerr << "pliant_bench tick: --runs \"" << v << "\": expected one integer from 1 to 1000\n";
          return 2;
        }
        tick.runs = values[0];
      } else {
        tick.elements = values;
      }
    } else if (which == "tick" && a == "--ticks-only") {
      tick.ticks_only = true;
    } else if (a == "--json") {
      json = true;
    } else if (a == "--quick") {
      quick = true;
    } else if (a == "--long" && which == "frame") {
      long_phases = true;
    } else if (a == "--help" || a == "-h") {
      std::cout << kUsage;
      return 0;
    } else if (a.rfind("--benchmark_", 0) == 0) {
      user_flags.push_back(a);
    } else {
      std::cerr << "pliant_bench " << which << ": unknown argument \"" << a << "\" (see --help)\n";
      return 2;
    }
  }
  if (which == "tick") {
    if (!user_flags.empty()) {
      std::cerr << "pliant_bench tick: --benchmark_* flags do not apply (it is not a Google Benchmark run)\n";
      return 2;
    }
    tick.json = json;
    tick.quick = quick;
    return pliant::bench::RunTickBench(tick, std::cout);
  }
  if (which == "mujoco") {
    if (!user_flags.empty()) {
      std::cerr << "pliant_bench mujoco: --benchmark_* flags do not apply (it is not a Google Benchmark run)\n";
      return 2;
    }
#ifdef PLIANT_HAVE_MUJOCO
    return pliant::bench::RunMujocoBench(json, quick, std::cout);
#else
    std::cerr << "pliant_bench mujoco: built without MuJoCo (install libmujoco-dev and re-run cmake)\n";
    return 2;
#endif
  }
  if (which == "frame") {
    if (!user_flags.empty()) {
      std::cerr << "pliant_bench frame: --benchmark_* flags do not apply (it is not a Google Benchmark run)\n";
      return 2;
    }
    if (quick && long_phases) {
      std::cerr << "pliant_bench frame: --quick and --long exclude each other\n";
      return 2;
    }
    return pliant::bench::RunFrameBench(json, quick, std::cout, long_phases);
  }
  if (which == "record") {
    if (!user_flags.empty()) {
      std::cerr << "pliant_bench record: --benchmark_* flags do not apply (it is not a Google Benchmark run)\n";
      return 2;
    }
    return pliant::bench::RunRecordBench(json, quick, std::cout);
  }
  // 2. Defaults first so that the user's flags (parsed later) override them.
  std::vector<std::string> flags = {quick ? "--benchmark_repetitions=5" : "--benchmark_repetitions=15",
                                    quick ? "--benchmark_min_time=0.005" : "--benchmark_min_time=0.02"};
  flags.insert(flags.end(), user_flags.begin(), user_flags.end());
  std::string flag_text;
  std::vector<char*> bench_argv = {argv[0]};
  for (std::string& f : flags) {
    bench_argv.push_back(f.data());
    flag_text += (flag_text.empty() ? "" : " ") + f;
  }
  int bench_argc = static_cast<int>(bench_argv.size());
  benchmark::Initialize(&bench_argc, bench_argv.data());
  if (benchmark::ReportUnrecognizedArguments(bench_argc, bench_argv.data())) return 2;

  // 3. Scenes and cases (setup and the same-solution check happen here, untimed).
  std::vector<CaseInfo> cases;
  std::vector<CaseCheck> checks;
  std::vector<pliant::bench::DistanceCheck> distance_checks;
  if (which == "rod") {
    pliant::bench::RegisterRodCases(quick ? pliant::bench::kQuickNodes : pliant::bench::kTableNodes,
                                    &cases, &checks);
  } else {
    pliant::bench::RegisterContactCases(
        quick ? pliant::bench::kQuickContactTriangles : pliant::bench::kContactTriangles, &cases,
        &distance_checks);
  }

  // 4. Run and report.
  pliant::bench::RodReporter reporter;
  reporter.SetOutputStream(&std::cerr);
  reporter.SetErrorStream(&std::cerr);
  benchmark::RunSpecifiedBenchmarks(&reporter);
  pliant::bench::MachineInfo machine;
  machine.cpu_count = static_cast<int>(std::thread::hardware_concurrency());
  machine.cpu_model = CpuModel();
  pliant::bench::DetectLapack(&machine.lapack_vendor, &machine.lapack_library);
  machine.date_utc = NowUtc();
  machine.compiler = std::string("GCC ") + __VERSION__;
  machine.benchmark_flags = flag_text;
  reporter.FillMachine(&machine);
  if (which == "contact") {
    if (json) {
      pliant::bench::PrintContactJson(reporter, cases, distance_checks, machine, std::cout);
    } else {
      pliant::bench::PrintContactTable(reporter, cases, distance_checks, machine, std::cout);
    }
  } else if (json) {
    reporter.PrintJson(cases, checks, machine, std::cout);
  } else {
    reporter.PrintTable(cases, checks, machine, std::cout);
  }
  benchmark::Shutdown();
  return 0;
}
