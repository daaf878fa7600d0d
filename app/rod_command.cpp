#include "rod_command.h"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "app_paths.h"
#include "exit_codes.h"
#include "json_print.h"
#include "number_text.h"
#include "json_output.h"
#include "pliant/core/rod_config.h"
#include "pliant/core/rod_problem.h"
#include "pliant/core/user_file.h"

namespace pliant::app {
namespace {

constexpr double kPi = 3.14159265358979323846;

constexpr const char* kRodUsage =
    "usage: pliant rod --config FILE.json [--json]\n"
    "\n"
    "Solves one static rod problem: an instrument clamped in the handle at node 0, loaded at\n"
    "nodes, at arc-length fractions or uniformly. Prints a table, or with --json one JSON object\n"
    "(nodes, tip, reaction, handle_force, iterations, residual, storage, ...).\n"
    "\n"
    "options:\n"
    "  --config FILE   the rod config (JSON), see assets/rods/*.json for examples\n"
    "  --json          print one JSON object (config units, full precision) instead of a table\n"
    "  -h, --help      this help\n"
    "\n"
    "config keys (SI units unless \"units\": \"consistent\"):\n"
    "  shape      {\"type\": \"straight\", \"length\", \"direction\"}\n"
    "           | {\"type\": \"arc\", \"radius\", \"angle_deg\", \"direction\", \"toward\"}\n"
    "           | {\"type\": \"polyline\", \"points\": [[x,y,z], ...]}\n"
    "  section    {\"radius\"} | {\"radius_base\", \"radius_tip\"} | {\"A\", \"Iy\", \"Iz\", \"J\"}\n"
    "  material   {\"E\", \"nu\"} | {\"E\", \"G\"} | {\"preset\": \"stainless\" | \"niti\"} (alone)\n"
    "             (shape, section and material are required)\n"
    "  elements   1..1000 (default 10)\n"
    "  model      \"linear\" (default) | \"corotational\"\n"
    "  torsion    true | false | \"auto\" (default: dropped only for a straight untwisted rod)\n"
    "  solver     \"block_cholesky\" (default) | \"band_lu\" | \"dense_lu\"   (linear model)\n"
    "  loads      [{\"at\": \"tip\" | node index | fraction, \"force\": [3], \"moment\": [3]},\n"
    "              {\"distributed\": [3]}]  (an integer \"at\" is a node, 0.7 or 1.0 a fraction)\n"
    "  load_steps, tangent_reuse, max_iterations, max_bisections, tolerance  (corotational)\n"
    "  handle     {\"position\": [3], \"rotation\": [w,x,y,z]}\n"
    "  units      \"si\" (default: the table shows mm, N, N mm) | \"consistent\" (raw values)\n"
    "  description  free text\n"
    "\n"
    "exit codes: 0 solved, 2 bad input (one line naming the file and field), 3 no convergence\n";

// The outcome of reading, checking and solving one config.
struct RodRun {
  core::RodProblem problem;
  core::RodSolution solution;
  core::RodProblemReport report;
};

// Reads a whole file (core::ReadUserFile: no FIFO, device or directory, bounded size); on
// failure `*error` says why in the form "FILE: cannot read the rod config (reason)".
bool ReadFile(const std::string& path, std::string* text, std::string* error) {
  const core::Status s = core::ReadUserFile(path, "rod config", core::kMaxUserJsonBytes, text);
  if (!s.ok()) *error = s.message();
  return s.ok();
}

// Reads, parses, validates and solves `path`. Prints the one-line reason on failure and returns
// the exit code.
int SolveConfigFile(const std::string& path, RodRun* run) {
  // 1. Read and parse.
  std::string text, error;
  if (!ReadFile(path, &text, &error)) {
    std::cerr << error << "\n";
    return kExitBadInput;
  }
  if (core::Status st = core::ParseRodConfig(text, path, &run->problem); !st.ok()) {
    std::cerr << st.message() << "\n";
    return kExitBadInput;
  }
  // 2. Input checks that need the compiled rod (geometry, torsion, load placement): every error
  //    here exits 2, and whatever SolveRodProblem refuses afterwards is a solver failure (3).
  core::RodModel model;
  if (core::Status st = core::CompileRodProblem(run->problem, &model); !st.ok()) {
    std::cerr << path << ": " << st.message() << "\n";
    return kExitBadInput;
  }
  // 3. Solve.
  if (core::Status solve = core::SolveRodProblem(run->problem, &run->solution, &run->report);
      !solve.ok()) {
    std::cerr << path << ": solve failed: " << solve.message() << "\n";
    return kExitSolveFailed;
  }
  return kExitOk;
}

// Locale-independent number text: `digits` significant digits.
std::string Num(double v, int digits = 6) { return Significant(v, digits); }

std::string Vec(const Eigen::Vector3d& v, double scale) {
  // + 0.0 prints a negated zero as 0.
  return "[" + Num(v.x() * scale + 0.0) + ", " + Num(v.y() * scale + 0.0) + ", " +
         Num(v.z() * scale + 0.0) + "]";
}

// The human-readable table.
void PrintTable(const std::string& path, const RodRun& run) {
  const core::RodSolution& s = run.solution;
  const core::RodProblemReport& r = run.report;
  const double mm = run.problem.si_units ? 1e3 : 1.0;
  const std::string len = run.problem.si_units ? " mm" : "";
  const std::string force = run.problem.si_units ? " N" : "";
  const std::string moment = run.problem.si_units ? " N mm" : "";
  std::cout << "rod " << path
            << (run.problem.si_units ? "" : "  (consistent units: values as in the file)")
            << "\n";
  if (!run.problem.description.empty()) std::cout << "  " << run.problem.description << "\n";
  std::cout << "  model              " << ModelName(run.problem.model) << ", solver "
            << SolverName(run.problem) << ", " << r.model.num_elements << " elements, "
            << r.dof_per_node << " DOF/node\n"
            << "  rod length         " << Num(r.model.length_m * mm) << len << "\n"
            << "  tip position       " << Vec(s.tip_position_m, mm) << len << "\n"
            << "  tip displacement   " << Vec(s.tip_displacement_m, mm) << len
            << "  (|d| = " << Num(s.tip_displacement_m.norm() * mm) << len << ")\n"
            << "  tip rotation       " << Num(s.tip_rotation_angle_rad * 180.0 / kPi) << " deg\n"
            << "  reaction force     " << Vec(s.reaction_force_n, 1.0) << force
            << "  (clamp on rod)\n"
            << "  reaction moment    " << Vec(s.reaction_moment_nm, mm) << moment << "\n"
            << "  handle force       " << Vec(-s.reaction_force_n, 1.0) << force
            << "  (what the hand feels)\n"
            << "  iterations         " << s.iterations << ", load steps " << s.load_steps
            << ", factorizations " << s.factorizations << "\n"
            << "  residual           " << Num(s.residual, 3) << "  (relative backward error)\n"
            << "  condition estimate "
            << (s.condition_estimate > 0.0 ? Num(s.condition_estimate, 3) : "not estimated") << "\n"
            << "  storage (doubles)  N = " << r.storage.unknowns
            << ", m = " << r.storage.half_bandwidth << ": dense " << r.storage.dense
            << ", seed band LU " << r.storage.seed_band_lu << ", SPD band " << r.storage.spd_band
            << ", block tridiagonal " << r.storage.block_tridiagonal << "\n";
}

}  // namespace

int RunRodCommand(const std::vector<std::string>& args) {
  // 1. Command line.
  std::string config;
  bool json = false;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "-h" || a == "--help") {
      std::cout << kRodUsage;
      return kExitOk;
    } else if (a == "--json") {
      json = true;
    } else if (a == "--config" || a.rfind("--config=", 0) == 0) {
      if (!config.empty()) {
        std::cerr << "pliant rod: --config given twice (see pliant rod --help)\n";
        return kExitBadInput;
      }
      if (a == "--config") {
        if (i + 1 >= args.size() || args[i + 1].empty()) {
          std::cerr << "pliant rod: --config needs a FILE (see pliant rod --help)\n";
          return kExitBadInput;
        }
        config = args[++i];
      } else {
        config = a.substr(std::strlen("--config="));
        if (config.empty()) {
          std::cerr << "pliant rod: --config needs a FILE (see pliant rod --help)\n";
          return kExitBadInput;
        }
      }
    } else {
      std::cerr << "pliant rod: unknown argument \"" << a << "\" (see pliant rod --help)\n";
      return kExitBadInput;
    }
  }
  if (config.empty()) {
    std::cerr << "pliant rod: missing --config FILE (see pliant rod --help)\n";
    return kExitBadInput;
  }
  // 2. Solve and print.
  RodRun run;
  if (int code = SolveConfigFile(config, &run); code != kExitOk) return code;
  if (json) {
    std::cout << JsonText(RodResultJson(run.problem, run.solution, run.report)) << "\n";
  } else {
    PrintTable(config, run);
  }
  return kExitOk;
}

}  // namespace pliant::app
