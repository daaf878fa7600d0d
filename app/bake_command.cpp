#include "bake_command.h"

#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>

#include "cli_args.h"
#include "exit_codes.h"
#include "json_print.h"
#include "number_text.h"
#include "pliant/core/baked_mesh.h"
#include "pliant/core/bounding_sphere.h"
#include "pliant/core/mesh_bake.h"
#include "pliant/core/mesh_import.h"

namespace pliant::app {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr const char* kBakeUsage =
    "usage: pliant bake INPUT --out FILE [--units mm|cm|m|in|um] [--bodies merge|split]\n"
    "                   [--holes fill|open] [--max-triangles N] [--debris-fraction F] [--json]\n"
    "       pliant bake --verify FILE [--json]\n"
    "\n"
    "Imports a mesh (STL, OBJ, PLY, glTF .gltf/.glb), repairs it (duplicate vertices, degenerate\n"
    "and duplicate faces, floating debris, borders, orientation, holes), simplifies it to a\n"
    "triangle budget, builds its collision BVH and bounding sphere, and writes a baked mesh file\n"
    "that runs load without repeating any of it. Every repair is reported. With --verify, loads\n"
    "a baked file with every check (version, size, checksum, structure), recomputes from its\n"
    "bodies what it can of the summary (components, boundary edges, holes left open,\n"
    "self-intersections when not simplified; bounds for input_triangles) and prints it.\n"
    "\n"
    "options:\n"
    "  --out FILE            the baked mesh file to write (written only when the bake succeeds)\n"
    "  --units U             unit of the input file: mm, cm, m, in or um. Default: m for glTF\n"
    "                        (metres by its specification), mm for STL, OBJ and PLY (which carry\n"
    "                        no unit; dental and CT exports are in mm)\n"
    "  --bodies merge|split  one body for the whole file (default), or one per connected\n"
    "                        component (e.g. the crowns of an arch)\n"
    "  --holes fill|open     fill holes (default), or leave them: the surface is then open and\n"
    "                        touched from the side its normals face only\n"
    "  --max-triangles N     triangle budget, simplifying when exceeded (0 = no limit, the\n"
    "                        default; with split bodies shared in proportion to their size)\n"
    "  --debris-fraction F   components with less than F x the largest one's area are removed,\n"
    "                        0 <= F < 1 (default 0.01)\n"
    "  --verify FILE         check a baked file instead of baking\n"
    "  --json                print one JSON object (SI units: metres) instead of the report\n"
    "  -h, --help            this help\n"
    "\n"
    "A progress bar appears on stderr when it is a terminal and the bake takes over a second.\n"
    "exit codes: 0 ok, 2 bad input (command line, mesh file, output path, or a baked file that\n"
    "fails --verify), 3 the bake failed on a valid mesh (e.g. everything was debris)\n";

constexpr const char* kHelpHint = " (see pliant bake --help)";

// ---- Command line ----------------------------------------------------------------------------

struct BakeArgs {
  std::string input;
  std::string out;
  std::string verify;
  std::string units;  // empty: the format's default
  core::MeshImportOptions::Bodies bodies = core::MeshImportOptions::Bodies::kMerge;
  core::HoleMode holes = core::HoleMode::kFill;
  int max_triangles = 0;
  double debris_fraction = core::BakeOptions().debris_area_fraction;
  bool json = false;
  bool help = false;
};

// A command-line error: one line, exit 2.
int Usage(const std::string& message) {
  std::cerr << "pliant bake: " << message << kHelpHint << "\n";
  return kExitBadInput;
}

// Metres per unit, 0 for an unknown unit.
double UnitScale(const std::string& unit) {
  if (unit == "mm") return 1e-3;
  if (unit == "cm") return 1e-2;
  if (unit == "m") return 1.0;
  if (unit == "in") return 0.0254;
  if (unit == "um") return 1e-6;
  return 0.0;
}


// Parses `args`; returns -1 when the command should go on, else the exit code.
int ParseArgs(const std::vector<std::string>& args, BakeArgs* a) {
  std::vector<std::string> seen;
  for (size_t i = 0; i < args.size(); ++i) {
    std::string arg = args[i];
    if (arg == "-h" || arg == "--help") {
      a->help = true;
      return kExitOk;
    }
    if (arg == "--json") {
      a->json = true;
      continue;
    }
    if (arg.rfind("-", 0) != 0 || arg == "-") {
      if (!a->input.empty()) {
        return Usage("more than one INPUT (\"" + a->input + "\" and \"" + arg + "\")");
      }
      if (arg.empty()) return Usage("INPUT must not be empty");
      a->input = arg;
      continue;
    }
    // --name VALUE or --name=VALUE.
    std::string name, value;
    if (const std::string error = TakeValuedOption(
            args, &i, {"--out", "--units", "--bodies", "--holes", "--max-triangles",
                       "--debris-fraction", "--verify"},
            &seen, &name, &value);
        !error.empty()) {
      return Usage(error);
    }
    if (name == "--out" || name == "--verify") {
      if (value.empty()) return Usage(name + " needs a FILE");
      (name == "--out" ? a->out : a->verify) = value;
    } else if (name == "--units") {
      if (UnitScale(value) == 0.0) {
        return Usage("--units must be one of mm, cm, m, in, um (got \"" + value + "\")");
      }
      a->units = value;
    } else if (name == "--bodies") {
      if (value != "merge" && value != "split") {
        return Usage("--bodies must be merge or split (got \"" + value + "\")");
      }
      a->bodies = value == "merge" ? core::MeshImportOptions::Bodies::kMerge
                                   : core::MeshImportOptions::Bodies::kSplitConnected;
    } else if (name == "--holes") {
      if (value != "fill" && value != "open") {
        return Usage("--holes must be fill or open (got \"" + value + "\")");
      }
      a->holes = value == "fill" ? core::HoleMode::kFill : core::HoleMode::kMarkOpen;
    } else if (name == "--max-triangles") {
      // A closed surface needs at least 4 triangles (a tetrahedron).
      if (!ParseInteger(value, &a->max_triangles) || a->max_triangles < 0 ||
          (a->max_triangles > 0 && a->max_triangles < 4)) {
        return Usage("--max-triangles must be 0 (no limit) or an integer >= 4 (got \"" + value +
                     "\")");
      }
    } else if (name == "--debris-fraction") {
      if (!ParseFiniteDouble(value, &a->debris_fraction) || !(a->debris_fraction >= 0.0) ||
          !(a->debris_fraction < 1.0)) {
        return Usage("--debris-fraction must be a number in [0, 1) (got \"" + value + "\")");
      }
    }
  }
  // Combinations.
  if (!a->verify.empty()) {
    if (!a->input.empty() || seen.size() > 1) {
      return Usage("--verify FILE takes no INPUT and no other option than --json");
    }
    return -1;
  }
  if (a->input.empty()) return Usage("missing INPUT mesh file");
  if (a->out.empty()) return Usage("missing --out FILE");
  return -1;
}

// ---- Output path ------------------------------------------------------------------------------

// Checks before the (possibly long) bake that `out` can be written: not a directory, not the
// input, in an existing directory. Empty when fine, else the one-line reason.
std::string CheckOutputPath(const std::string& input, const std::string& out) {
  std::error_code ec;
  if (fs::is_directory(out, ec)) return out + ": --out is a directory (it must name a file)";
  if (fs::exists(out, ec) && fs::equivalent(input, out, ec)) {
    return out + ": --out must not be the INPUT file";
  }
  const fs::path parent = fs::path(out).parent_path();
  if (!parent.empty() && !fs::is_directory(parent, ec)) {
    return out + ": --out directory \"" + parent.string() + "\" does not exist";
  }
  return "";
}

// ---- Progress ---------------------------------------------------------------------------------

// A bar on stderr, only when it is a terminal and after the first second.
class ProgressBar {
 public:
  ProgressBar() : enabled_(isatty(STDERR_FILENO) == 1), start_(Clock::now()) {}
  ~ProgressBar() { Clear(); }
  void Update(double fraction, const char* stage) {
    if (!enabled_) return;
    const Clock::time_point now = Clock::now();
    if (now - start_ < std::chrono::seconds(1)) return;
    if (shown_ && now - last_ < std::chrono::milliseconds(100)) return;
    last_ = now;
    shown_ = true;
    constexpr int kWidth = 30;
    const double f = std::clamp(fraction, 0.0, 1.0);
    const int filled = static_cast<int>(f * kWidth);
    std::string bar(filled, '#');
    bar.append(kWidth - filled, '.');
    char line[160];
    std::snprintf(line, sizeof(line), "\rbaking [%s] %3d%% %-40.40s", bar.c_str(),
                  static_cast<int>(f * 100.0), stage == nullptr ? "" : stage);
    std::fputs(line, stderr);
    std::fflush(stderr);
  }
  void Clear() {
    if (!shown_) return;
    std::fprintf(stderr, "\r%90s\r", "");
    std::fflush(stderr);
    shown_ = false;
  }

 private:
  bool enabled_;
  bool shown_ = false;
  Clock::time_point start_;
  Clock::time_point last_;
};

// ---- Reports ----------------------------------------------------------------------------------

std::string Num(double v, int digits = 4) { return Significant(v, digits); }

std::string Hex32(std::uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "0x%08x", static_cast<unsigned>(v));
  return buf;
}

std::string Bytes(std::uint64_t n) {
  if (n < 10000) return std::to_string(n) + " bytes";
  if (n < 10000000) return Num(n / 1e3, 4) + " kB";
  return Num(n / 1e6, 4) + " MB";
}

// The summary of a baked mesh and its file, shared by bake and --verify.
nlohmann::json SummaryJson(const core::BakedMesh& mesh, const core::BakedFileStats& stats,
                           const std::string& output) {
  const core::BakedMeshInfo& info = mesh.info;
  nlohmann::json j;
  j["input"] = info.source_file;
  j["source_format"] = info.source_format;
  j["output"] = output;
  j["format_version"] = stats.format_version;
  j["bytes"] = stats.bytes;
  j["checksum"] = Hex32(stats.checksum);
  j["units_scale_m"] = info.unit_scale_m;
  j["bodies_split"] = info.bodies_split;
  j["bodies"] = mesh.bodies.size();
  j["input_triangles"] = info.input_triangles;
  j["triangles"] = info.triangles;
  j["vertices"] = info.vertices;
  j["components"] = info.components;
  j["closed"] = info.closed;
  j["boundary_edges"] = info.boundary_edges;
  j["holes_found"] = info.holes_found;
  j["holes_filled"] = info.holes_filled;
  j["self_intersections"] = info.self_intersections;
  j["hausdorff_error"] = info.hausdorff_error_m;
  nlohmann::json repairs = nlohmann::json::array();
  for (const core::BakeRepair& r : info.repairs) {
    repairs.push_back({{"kind", r.kind}, {"count", r.count}, {"detail", r.detail}});
  }
  j["repairs"] = std::move(repairs);
  nlohmann::json bodies = nlohmann::json::array();
  for (const core::CollisionBody& b : mesh.bodies) {
    const Eigen::Vector3d& c = b.sphere.center_m;
    bodies.push_back({{"triangles", b.mesh.num_triangles()},
                      {"vertices", b.mesh.num_vertices()},
                      {"closed", b.closed},
                      {"bvh_nodes", b.bvh.nodes().size()},
                      {"bvh_depth", b.bvh.depth()},
                      {"sphere_center", {c.x() + 0.0, c.y() + 0.0, c.z() + 0.0}},
                      {"sphere_radius", b.sphere.radius_m}});
  }
  j["per_body"] = std::move(bodies);
  return j;
}

void PrintSummary(const core::BakedMesh& mesh, const core::BakedFileStats& stats,
                  const std::string& output) {
  const core::BakedMeshInfo& info = mesh.info;
  std::cout << "  repairs      ";
  if (info.repairs.empty()) std::cout << "none\n";
  for (size_t i = 0; i < info.repairs.size(); ++i) {
    const core::BakeRepair& r = info.repairs[i];
    std::cout << (i == 0 ? "" : "               ") << r.kind << " x" << r.count
              << (r.detail.empty() ? "" : ": " + r.detail) << "\n";
  }
  std::cout << "  result       " << mesh.bodies.size()
            << (mesh.bodies.size() == 1 ? " body" : " bodies")
            << (info.bodies_split ? " (split by component)" : "") << ", " << info.triangles
            << " triangles (from " << info.input_triangles << "), " << info.vertices
            << " vertices, " << info.components
            << (info.components == 1 ? " component" : " components") << "\n"
            << "  surface      "
            << (info.closed ? "closed (two-sided contact)"
                            : "open (one-sided contact), " + std::to_string(info.boundary_edges) +
                                  " boundary edges")
            << "; holes " << info.holes_found << " found, " << info.holes_filled << " filled; "
            << info.self_intersections << " self-intersecting face pairs\n"
            << "  hausdorff    " << Num(info.hausdorff_error_m * 1e3) << " mm"
            << (info.hausdorff_error_m == 0.0 ? " (not simplified)" : " (added by simplification)")
            << "\n"
            << "  file         " << output << ": " << Bytes(stats.bytes) << ", format "
            << stats.format_version << ", checksum " << Hex32(stats.checksum) << "\n";
}

// ---- bake --------------------------------------------------------------------------------------

std::string FileName(const std::string& path) { return fs::path(path).filename().string(); }

// The extension in lower case (".stl").
std::string Extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

bool IsGltf(const std::string& path) {
  const std::string ext = Extension(path);
  return ext == ".gltf" || ext == ".glb";
}

// The formats bake supports (mesh_import.h). assimp would also read other formats, and known ones
// under any name by their content; bake holds to the documented list so a unit default is never
// guessed for an unexpected format.
bool IsSupportedFormat(const std::string& path) {
  const std::string ext = Extension(path);
  return ext == ".stl" || ext == ".obj" || ext == ".ply" || ext == ".gltf" || ext == ".glb";
}

// Import drops as repairs, one per reason, naming the first dropped face.
void AddImportDrops(const core::MeshImportReport& report, std::vector<core::BakeRepair>* out) {
  const std::pair<int, core::DroppedTriangleReason> reasons[] = {
      {report.dropped_index_out_of_range, core::DroppedTriangleReason::kIndexOutOfRange},
      {report.dropped_not_triangle, core::DroppedTriangleReason::kNotTriangle},
      {report.dropped_non_finite, core::DroppedTriangleReason::kNonFinite},
      {report.dropped_zero_area, core::DroppedTriangleReason::kZeroArea}};
  static const char* const kKinds[] = {"import_drop_index_out_of_range", "import_drop_not_triangle",
                                       "import_drop_non_finite", "import_drop_zero_area"};
  for (int k = 0; k < 4; ++k) {
    const auto [count, reason] = reasons[k];
    if (count == 0) continue;
    std::string detail = "import dropped " + std::to_string(count) +
                         (count == 1 ? " face" : " faces") + " (" +
                         core::DroppedTriangleReasonName(reason) + ")";
    for (const core::DroppedTriangle& d : report.dropped) {
      if (d.reason == reason) {
        detail += ", first: mesh " + std::to_string(d.mesh) + " face " + std::to_string(d.face);
        break;
      }
    }
    out->push_back({kKinds[k], count, detail});
  }
}

int RunBake(const BakeArgs& a, Clock::time_point start) {
  // 1. Output path and units, before any work.
  if (std::string why = CheckOutputPath(a.input, a.out); !why.empty()) {
    std::cerr << why << "\n";
    return kExitBadInput;
  }
  if (!IsSupportedFormat(a.input)) {
    const std::string ext = Extension(a.input);
    std::cerr << a.input << ": unknown mesh format "
              << (ext.empty() ? std::string("(no extension)") : "\"" + ext + "\"")
              << " (INPUT must be .stl, .obj, .ply, .gltf or .glb)\n";
    return kExitBadInput;
  }
  const bool units_default = a.units.empty();
  const std::string units = units_default ? (IsGltf(a.input) ? "m" : "mm") : a.units;
  // 2. Import.
  core::MeshImportOptions import_options;
  import_options.unit_scale_m = UnitScale(units);
  import_options.bodies = a.bodies;
  std::vector<core::TriangleMesh> imported;
  core::MeshImportReport import_report;
  if (core::Status s = core::ImportMesh(a.input, import_options, &imported, &import_report);
      !s.ok()) {
    std::cerr << s.message() << "\n";
    return kExitBadInput;
  }
  // 3. Bake each body; the progress fraction is weighted by triangles.
  core::BakedMesh baked;
  core::BakedMeshInfo& info = baked.info;
  info.source_file = FileName(a.input);
  info.source_format = import_report.source_format;
  info.unit_scale_m = import_options.unit_scale_m;
  info.bodies_split = a.bodies == core::MeshImportOptions::Bodies::kSplitConnected;
  info.input_triangles = import_report.triangles;
  info.closed = true;
  AddImportDrops(import_report, &info.repairs);
  ProgressBar progress;
  const double total = std::max(1, import_report.triangles);
  double done = 0.0;
  for (size_t i = 0; i < imported.size(); ++i) {
    const core::TriangleMesh& input = imported[i];
    const double share = input.num_triangles() / total;
    core::BakeOptions options;
    options.debris_area_fraction = a.debris_fraction;
    options.holes = a.holes;
    if (a.max_triangles > 0) {
      options.max_triangles =
          imported.size() == 1
              ? a.max_triangles
              : std::max(4, static_cast<int>(std::lround(a.max_triangles * share)));
    }
    options.progress = [&](double f, const char* stage) {
      progress.Update(done + f * share, stage);
    };
    core::TriangleMesh mesh;
    core::BakeReport report;
    if (core::Status s = core::BakeMesh(input, options, &mesh, &report); !s.ok()) {
      progress.Clear();
      std::cerr << a.input << ": bake failed"
                << (imported.size() > 1 ? " (body " + std::to_string(i) + ")" : std::string())
                << ": " << s.message() << "\n";
      return kExitSolveFailed;
    }
    done += share;
    // A mesh with no thickness somewhere is the user's (exit 2, in words about the mesh).
    if (core::Status s = core::CheckMeshThickness(mesh); !s.ok()) {
      progress.Clear();
      std::cerr << a.input
                << (imported.size() > 1 ? " (body " + std::to_string(i) + ")" : std::string())
                << ": " << s.message() << "\n";
      return kExitBadInput;
    }
    // Collision body: the BVH and sphere of the baked mesh.
    core::CollisionBody body;
    body.mesh = std::move(mesh);
    body.bvh.Build(body.mesh);
    body.sphere = core::RitterSphere(body.mesh.vertices_m);
    body.closed = report.closed;
    baked.bodies.push_back(std::move(body));
    // Summary.
    core::AddBodyToSummary(report, imported.size() > 1 ? "body " + std::to_string(i) + ": " : "",
                           &info);
  }
  progress.Clear();
  // 4. The result must be a valid baked mesh (a bake bug is a bake failure, not bad input).
  if (core::Status s = core::ValidateBakedMesh(baked); !s.ok()) {
    std::cerr << a.input
              << ": bake failed: the result is not a valid collision model: " << s.message()
              << "\n";
    return kExitSolveFailed;
  }
  // 5. Save (temporary file + rename: nothing partial).
  core::BakedFileStats stats;
  if (core::Status s = core::SaveBakedMesh(baked, a.out, &stats); !s.ok()) {
    std::cerr << s.message() << "\n";
    return kExitBadInput;
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  // 6. Report. A wrong unit shows as an object far outside anatomy's 0.1 mm .. 3 m.
  const Eigen::Vector3d extent = import_report.bbox_max_m - import_report.bbox_min_m;
  const double size_m = extent.maxCoeff();
  std::string warning;
  if (size_m > 3.0 || size_m < 1e-4) {
    warning = "the mesh is " + Num(size_m) + " m across: check --units (used " + units + ")";
  }
  if (a.json) {
    nlohmann::json j = SummaryJson(baked, stats, a.out);
    j["input"] = a.input;
    j["units"] = units;
    j["units_defaulted"] = units_default;
    j["seconds"] = seconds;
    j["warnings"] = warning.empty() ? nlohmann::json::array() : nlohmann::json::array({warning});
    std::cout << JsonText(j) << "\n";
    return kExitOk;
  }
  std::cout << "bake " << a.input << " -> " << a.out << "\n"
            << "  input        " << import_report.source_format << ", "
            << import_report.triangles_read << " triangles read, " << import_report.triangles
            << " kept, units " << units
            << (units_default ? std::string(" (default for this format; --units to change)") : "")
            << ", " << Num(extent.x() * 1e3) << " x " << Num(extent.y() * 1e3) << " x "
            << Num(extent.z() * 1e3) << " mm\n";
  PrintSummary(baked, stats, a.out);
  std::cout << "  time         " << Num(seconds, 3) << " s\n";
  if (!warning.empty()) std::cout << "  warning      " << warning << "\n";
  return kExitOk;
}

// ---- verify ------------------------------------------------------------------------------------

int RunVerify(const BakeArgs& a, Clock::time_point start) {
  core::BakedMesh mesh;
  core::BakedFileStats stats;
  if (core::Status s = core::LoadBakedMesh(a.verify, &mesh, &stats); !s.ok()) {
    std::cerr << s.message() << "\n";
    return kExitBadInput;
  }
  // The summary against the bodies: a file whose summary was edited (its checksum recomputed)
  // passes the load but not this. Each disagreement is one line naming the file and the field.
  core::BakedSummaryCheck check;
  core::CheckBakedMeshSummary(mesh, &check);
  if (!check.mismatches.empty()) {
    for (const core::BakedSummaryMismatch& m : check.mismatches) {
      if (m.stored.empty()) {
        std::cerr << a.verify << ": " << m.field << ": " << m.recomputed << " (" << m.rule
                  << ")\n";
      } else {
        std::cerr << a.verify << ": summary field \"" << m.field << "\" is " << m.stored
                  << ", the bodies give " << m.recomputed << " (" << m.rule << ")\n";
      }
    }
    std::cerr << a.verify << ": the summary disagrees with the stored bodies in "
              << check.mismatches.size()
              << (check.mismatches.size() == 1 ? " field" : " fields")
              << " (edited after the bake?)\n";
    return kExitBadInput;
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  if (a.json) {
    nlohmann::json j = SummaryJson(mesh, stats, a.verify);
    j["valid"] = true;
    j["summary_recomputed"] = check.recomputed;
    j["summary_bounded"] = check.bounded;
    j["summary_not_checked"] = check.not_checked;
    j["seconds"] = seconds;
    std::cout << JsonText(j) << "\n";
    return kExitOk;
  }
  std::cout << "verify " << a.verify << ": valid (format " << stats.format_version
            << ", checksum, structure and summary checked)\n"
            << "  source       " << mesh.info.source_file << " (" << mesh.info.source_format
            << "), " << Num(mesh.info.unit_scale_m) << " m per unit\n";
  PrintSummary(mesh, stats, a.verify);
  for (size_t i = 0; i < mesh.bodies.size(); ++i) {
    const core::CollisionBody& b = mesh.bodies[i];
    std::cout << "  body " << i << (i < 10 ? "       " : "      ") << b.mesh.num_triangles()
              << " triangles, " << b.mesh.num_vertices() << " vertices, "
              << (b.closed ? "closed" : "open") << ", BVH " << b.bvh.nodes().size()
              << " nodes depth " << b.bvh.depth() << ", sphere radius "
              << Num(b.sphere.radius_m * 1e3) << " mm\n";
  }
  auto join = [](const std::vector<std::string>& v) {
    std::string out;
    for (const std::string& x : v) out += (out.empty() ? "" : ", ") + x;
    return out;
  };
  std::cout << "  summary      recomputed from the bodies: " << join(check.recomputed)
            << "; bounded: " << join(check.bounded) << "\n";
  for (const std::string& n : check.not_checked) {
    std::cout << "               not checked: " << n << "\n";
  }
  std::cout << "  time         " << Num(seconds, 3) << " s\n";
  return kExitOk;
}

}  // namespace

int RunBakeCommand(const std::vector<std::string>& args) {
  const Clock::time_point start = Clock::now();
  BakeArgs a;
  if (int code = ParseArgs(args, &a); code >= 0) {
    if (a.help) std::cout << kBakeUsage;
    return code;
  }
  return a.verify.empty() ? RunBake(a, start) : RunVerify(a, start);
}

}  // namespace pliant::app
