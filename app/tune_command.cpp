// `pliant tune` (tune_command.h): parse the flags, load the scene and its script, MeasureTune
// (tune.h), print the table (or one JSON object), draw the front, write the choice.

#include "tune_command.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "app_paths.h"
#include "cli_args.h"
#include "exit_codes.h"
#include "json_print.h"
#include "plot.h"
#include "tune.h"
#include "pliant/haptics/scene.h"
#include "pliant/haptics/stylus_script.h"

namespace pliant::app {
namespace {

namespace fs = std::filesystem;

constexpr const char* kTuneUsage =
    "usage: pliant tune SCENE [--stylus SCRIPT] [--max-ticks N | --seconds S] [--runs N]\n"
    "                   [--target X] [--json] [--plot FILE.png] [--write]\n"
    "\n"
    "Speed against accuracy, measured. The scene's script runs with a converged reference\n"
    "(co-rotational, full collision and re-factoring every tick, elements doubled from the scene's\n"
    "until the force without friction changes by less than 1 %, then the scene with its friction at\n"
    "that count), then every option replays the reference's stylus\n"
    "poses: model (linear, co-rotational) x elements {min, 10, 20, 40} x collide_every {1, 2, 4}\n"
    "x refactor_every {1, 5, 20} x newton_iterations {1, 2, 3} (the last two co-rotational only);\n"
    "per element count also each model with the distance field (collision \"distance_field\",\n"
    "collide 1, refactor 1, newton 2; baked once at the scene's field_voxel); the scene's own\n"
    "settings and the reference. Per option: the tick cost (p50, p99; wall time on\n"
    "this machine), the rms and largest force error relative to the reference's rms force, the\n"
    "peak-force error, and whether the force ever left the physical bound (a diverged solve).\n"
    "Prints the table, the Pareto front (p99 cost against rms error) and the option of lowest p99\n"
    "(the servo budgets for its worst case) whose rms error meets the scene's target\n"
    "(simulation.accuracy.rms_force_error, default 0.05) and whose p99 fits in the servo period.\n"
    "\n"
    "SCENE is a scene file or the name of a shipped scene (assets/scenes/NAME.json); SCRIPT a\n"
    "script file or the name of a shipped one. Without --stylus the scene's demo script of the\n"
    "same name (or NAME-good.json for a scene made for a scenario).\n"
    "\n"
    "options:\n"
    "  --stylus SCRIPT   the stylus script driving the reference (docs/SCRIPTS.md)\n"
    "  --max-ticks N     compare the first N ticks of the script (default: all of it)\n"
    "  --seconds S       the same in seconds of the script (S x servo rate ticks)\n"
    "  --runs N          replays per option, the costs are the medians of their p50s and p99s\n"
    "                    (1..20, default 1)\n"
    "  --target X        the rms force error target, a fraction in (0, 1] (default: the scene's)\n"
    "  --json            print one JSON object instead of the table\n"
    "  --plot FILE.png   draw cost against error (log-log), the front, the choice, the target\n"
    "  --write           store the chosen option in the scene file (its simulation keys and\n"
    "                    simulation.accuracy with the measured error and cost); needs a\n"
    "                    converged reference whose friction path change is at most half the\n"
    "                    target, and an option that meets the target\n"
    "  -h, --help        this help\n"
    "\n"
    "exit codes: 0 ok, 2 bad input (command line, scene, script), 3 the reference failed or\n"
    "--write found nothing to write (not converged, no option meets the target)\n";

int Usage(const std::string& message) {
  std::cerr << "pliant tune: " << message << " (see pliant tune --help)\n";
  return kExitBadInput;
}

struct TuneArgs {
  std::string scene, stylus, plot;
  long long max_ticks = -1;
  double seconds = -1.0;
  long long runs = 1;
  double target = -1.0;
  bool json = false;
  bool write = false;
};

int ParseArgs(const std::vector<std::string>& args, TuneArgs* a) {
  std::vector<std::string> seen;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg == "-h" || arg == "--help") {
      std::cout << kTuneUsage;
      return kExitOk;
    }
    if (arg == "--json") { a->json = true; continue; }
    if (arg == "--write") { a->write = true; continue; }
    if (arg.rfind("-", 0) != 0) {
      if (!a->scene.empty()) return Usage("more than one SCENE (\"" + a->scene + "\" and \"" + arg + "\")");
      a->scene = arg;
      continue;
    }
    std::string name, value;
    if (const std::string error = TakeValuedOption(
            args, &i, {"--stylus", "--max-ticks", "--seconds", "--runs", "--target", "--plot"}, &seen, &name, &value);
        !error.empty()) {
      return Usage(error);
    }
    if (name == "--stylus") {
      if (value.empty()) return Usage("--stylus needs a SCRIPT");
      a->stylus = value;
    } else if (name == "--max-ticks") {
      if (!ParseInteger(value, &a->max_ticks) || a->max_ticks < 1 || a->max_ticks > 100000000)
        return Usage("--max-ticks must be an integer in 1..100000000 (got \"" + value + "\")");
    } else if (name == "--seconds") {
      if (!ParseFiniteDouble(value, &a->seconds) || a->seconds <= 0.0 || a->seconds > 100000.0)
        return Usage("--seconds must be a number in (0, 100000] s (got \"" + value + "\")");
    } else if (name == "--runs") {
      if (!ParseInteger(value, &a->runs) || a->runs < 1 || a->runs > 20)
        return Usage("--runs must be an integer in 1..20 (got \"" + value + "\")");
    } else if (name == "--target") {
      if (!ParseFiniteDouble(value, &a->target) || a->target <= 0.0 || a->target > 1.0)
        return Usage("--target must be a fraction in (0, 1], e.g. 0.05 for 5 % (got \"" + value + "\")");
    } else if (name == "--plot") {
      if (value.size() < 5 || value.compare(value.size() - 4, 4, ".png") != 0)
        return Usage("--plot must name a .png file (got \"" + value + "\")");
      a->plot = value;
    }
  }
  if (a->scene.empty()) return Usage("missing SCENE");
  if (a->max_ticks > 0 && a->seconds > 0.0) return Usage("--max-ticks and --seconds exclude each other");
  return -1;
}


// A finite number, or null (JSON has no infinity).
nlohmann::json Finite(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

nlohmann::json OptionJson(const TuneOption& o) {
  nlohmann::json j = {{"model", core::ToolModelKindName(o.model)}, {"elements", o.elements},
                      {"collide_every", o.collide_every}};
  if (o.model == core::ToolModelKind::kCorotational) {
    j["refactor_every"] = o.refactor_every;
    j["newton_iterations"] = o.newton_iterations;
  }
  j["collision"] = core::CollisionMethodName(o.collision);
  return j;
}

std::string Fixed(double v, int decimals) {
  if (!std::isfinite(v)) return "inf";
  std::ostringstream s;
  s << std::fixed << std::setprecision(decimals) << v;
  return s.str();
}

std::string Percent(double fraction) {
  if (!std::isfinite(fraction)) return "inf";
  const double p = 100.0 * fraction;
  return Fixed(p, std::abs(p) < 0.1 && p != 0.0 ? 4 : 2);
}

// The plot (log-log): every eligible option by model, the front as a line, the choice, the
// target. Zero error (the reference) sits at a floor a decade under the smallest error drawn.
PlotSpec TunePlot(const TuneResult& r, const std::string& scene_name) {
  PlotSpec p;
  p.width = 1000;
  p.height = 560;
  p.title = scene_name + ": tick cost against force error (" + std::to_string(r.ticks) + " ticks; reference " +
            std::to_string(r.reference.option.elements) + " el co-rotational" +
            (r.reference.converged ? "" : ", NOT converged") + ")";
  p.x_label = "tick cost p99, log10(us)";
  p.y_label = "rms force error, log10(% of the reference's rms force)";
  double floor = 100.0 * r.target;
  for (const TuneRow& row : r.rows)
    if (row.eligible() && row.rms_force_error > 0.0) floor = std::min(floor, 100.0 * row.rms_force_error);
  floor /= 10.0;
  auto X = [](const TuneRow& row) { return std::log10(std::max(1e-3, 1e-3 * static_cast<double>(row.tick_cost_p99_ns))); };
  auto Y = [&](const TuneRow& row) { return std::log10(std::max(floor, 100.0 * row.rms_force_error)); };
  PlotSeries lin, cor, lin_field, cor_field;
  lin.color = {44, 160, 44};
  lin.label = "linear";
  cor.color = {31, 119, 180};
  cor.label = "co-rotational";
  lin_field.color = {188, 189, 34};
  lin_field.label = "linear, distance field";
  cor_field.color = {148, 103, 189};
  cor_field.label = "co-rotational, distance field";
  for (PlotSeries* s : {&lin, &cor, &lin_field, &cor_field}) {
    s->thickness = 2;
    s->marker_radius = 3;
  }
  const double nan = std::nan("");
  for (const TuneRow& row : r.rows) {
    if (!row.eligible()) continue;
    const bool field = row.option.collision == core::CollisionMethod::kDistanceField;
    PlotSeries& s = row.option.model == core::ToolModelKind::kLinear ? (field ? lin_field : lin)
                                                                      : (field ? cor_field : cor);
    s.x.push_back(X(row));
    s.y.push_back(Y(row));
    s.x.push_back(nan);  // points, not a line
    s.y.push_back(nan);
  }
  PlotSeries front;
  front.color = {255, 127, 14};
  front.thickness = 2;
  front.marker_radius = 5;
  front.label = "Pareto front";
  for (const int i : r.pareto) {
    front.x.push_back(X(r.rows[static_cast<std::size_t>(i)]));
    front.y.push_back(Y(r.rows[static_cast<std::size_t>(i)]));
  }
  p.series = {lin, cor};
  for (PlotSeries* s : {&lin_field, &cor_field})
    if (!s->x.empty()) p.series.push_back(*s);
  p.series.push_back(front);
  PlotHLine target;
  target.y = std::log10(100.0 * r.target);
  target.color = {214, 39, 40};
  target.label = "target " + Fixed(100.0 * r.target, 1) + " %";
  p.hlines.push_back(target);
  if (r.reference_row >= 0) {
    PlotPoint ref;
    ref.x = X(r.rows[static_cast<std::size_t>(r.reference_row)]);
    ref.y = Y(r.rows[static_cast<std::size_t>(r.reference_row)]);
    ref.color = {90, 90, 90};
    ref.radius = 7;
    ref.filled = false;
    ref.label = "reference (error 0)";
    p.points.push_back(ref);
  }
  if (r.chosen_row >= 0) {
    const TuneRow& c = r.rows[static_cast<std::size_t>(r.chosen_row)];
    PlotPoint chosen;
    chosen.x = X(c);
    chosen.y = Y(c);
    chosen.color = {214, 39, 40};
    chosen.radius = 7;
    chosen.label = "chosen: " + TuneOptionText(c.option);
    p.points.push_back(chosen);
  }
  return p;
}

nlohmann::json ResultJson(const TuneResult& r) {
  nlohmann::json seq = nlohmann::json::array();
  for (const ReferenceLevel& l : r.reference.sequence) {
    nlohmann::json j = {{"elements", l.elements}, {"ticks", l.ticks}, {"rms_force_n", l.rms_force_n},
                        {"peak_force_n", l.peak_force_n}, {"contact_ticks", l.contact_ticks},
                        {"rms_change", Finite(l.rms_change)}, {"peak_change", Finite(l.peak_change)},
                        {"change", Finite(l.change)}};
    if (!l.error.empty()) j["error"] = l.error;
    seq.push_back(j);
  }
  nlohmann::json reference = OptionJson(r.reference.option);
  reference["converged"] = r.reference.converged;
  reference["tolerance"] = kConvergenceTolerance;
  reference["note"] = r.reference.note;
  reference["rms_force_n"] = r.reference.rms_force_n;
  reference["peak_force_n"] = r.reference.peak_force_n;
  reference["contact_ticks"] = r.reference.contact_ticks;
  reference["sequence"] = seq;
  reference["frictionless_sequence"] = r.reference.frictionless_sequence;
  reference["friction_change"] = Finite(r.reference.friction_change);
  reference["friction_compare_elements"] = r.reference.friction_compare_elements;
  nlohmann::json rows = nlohmann::json::array();
  for (const TuneRow& row : r.rows) {
    nlohmann::json j = OptionJson(row.option);
    j["reference"] = row.reference;
    j["current"] = row.current;
    j["pareto"] = row.pareto;
    j["chosen"] = row.chosen;
    if (!row.error.empty()) {
      j["error"] = row.error;
      rows.push_back(j);
      continue;
    }
    j["tick_cost"] = {{"p50_ns", row.tick_cost_p50_ns}, {"p99_ns", row.tick_cost_p99_ns}};
    j["fraction_of_period"] = row.fraction_of_tick;
    j["p99_fraction_of_tick"] = row.p99_fraction_of_tick;
    j["rms_force_error"] = Finite(row.rms_force_error);
    j["max_force_error"] = Finite(row.max_force_error);
    j["peak_force_error"] = Finite(row.peak_force_error);
    j["rms_force_error_n"] = Finite(row.force_error_n);
    j["max_force_error_n"] = Finite(row.max_force_error_n);
    j["peak_force_n"] = Finite(row.peak_force_n);
    j["finite"] = row.finite;
    j["out_of_bound"] = row.out_of_bound;
    j["max_bound_ratio"] = Finite(row.max_bound_ratio);
    j["meets_target"] = row.eligible() && row.rms_force_error <= r.target;
    rows.push_back(j);
  }
  const ContactForceBound& b = r.bound;
  return {{"ticks", r.ticks},
          {"duration_s", static_cast<double>(r.ticks) / r.rate_hz},
          {"rate_hz", r.rate_hz},
          {"target", {{"rms_force_error", r.target}}},
          {"bound", {{"per_contact_n", b.per_contact_n}, {"depth_m", b.depth_m}, {"rod_length_m", b.rod_length_m},
                     {"diameter_m", b.diameter_m}, {"speed_m_per_s", b.speed_m_per_s},
                     {"object", b.object}, {"stiffness_n_per_m", b.stiffness_n_per_m},
                     {"damping_n_s_per_m", b.damping_n_s_per_m}, {"mu_static", b.mu_static}}},
          {"reference", reference},
          {"options", rows},
          {"pareto", r.pareto},
          {"chosen", r.chosen_row >= 0 ? nlohmann::json(r.chosen_row) : nlohmann::json(nullptr)},
          {"current", r.current_row >= 0 ? nlohmann::json(r.current_row) : nlohmann::json(nullptr)}};
}

void PrintText(const TuneResult& r, const std::string& scene_name, const std::string& script_path) {
  std::cout << "scene " << scene_name << ", script " << script_path << ": " << r.ticks << " ticks ("
            << Fixed(static_cast<double>(r.ticks) / r.rate_hz, 3) << " s at " << r.rate_hz << " Hz), "
            << r.reference.contact_ticks << " in contact\n";
  std::cout << "reference: co-rotational, collide 1, refactor 1, newton " << kReferenceNewtonIterations
            << " (to convergence); elements doubled until the force changes < "
            << Fixed(100.0 * kConvergenceTolerance, 0) << " %"
            << (r.reference.frictionless_sequence ? " (without friction)" : "") << ":\n";
  for (const ReferenceLevel& l : r.reference.sequence) {
    std::cout << "  " << std::setw(4) << l.elements << " el: ";
    if (!l.error.empty()) {
      std::cout << "ERROR " << l.error << "\n";
      continue;
    }
    std::cout << "rms " << Fixed(1e3 * l.rms_force_n, 2) << " mN, peak " << Fixed(1e3 * l.peak_force_n, 2) << " mN";
    if (!std::isnan(l.change))
      std::cout << "; change " << Percent(l.change) << " % (rms " << Percent(l.rms_change) << " %, peak "
                << Percent(l.peak_change) << " %)";
    std::cout << "\n";
  }
  std::cout << "  -> reference " << r.reference.option.elements << " elements"
            << (r.reference.converged ? " (converged)" : " (NOT CONVERGED: " + r.reference.note + ")") << ", rms "
            << Fixed(1e3 * r.reference.rms_force_n, 2) << " mN, peak " << Fixed(1e3 * r.reference.peak_force_n, 2)
            << " mN\n";
  if (r.reference.frictionless_sequence || r.reference.friction_compare_elements > 0) {
    std::cout << "  friction's path change (with friction, " << r.reference.friction_compare_elements << " el against "
              << r.reference.option.elements << " el on the reference's poses): "
              << (std::isnan(r.reference.friction_change) ? std::string("n/a") : Percent(r.reference.friction_change) + " %")
              << (ReferenceResolves(r.reference, r.target) ? "" : " (more than half the target: --write refuses)") << "\n";
  }
  std::cout << "physical bound: " << Fixed(r.bound.per_contact_n, 3) << " N per contact (object " << r.bound.object
            << ": k " << r.bound.stiffness_n_per_m << " N/m, damping " << r.bound.damping_n_s_per_m
            << " N s/m, mu_s " << r.bound.mu_static << ", depth at most the rod's length + radius "
            << Fixed(1e3 * r.bound.depth_m, 3) << " mm)\n";
  std::cout << "errors relative to the reference's rms force; target rms error " << Percent(r.target) << " %\n"
            << "flags: R reference, C the scene's current option, P Pareto front, * chosen, ! left the bound\n\n";
  std::cout << "  #  model         el col ref nwt   p50 us   p99 us  rms err %  max err %  peak err %  flags\n";
  for (std::size_t i = 0; i < r.rows.size(); ++i) {
    const TuneRow& row = r.rows[i];
    const bool corot = row.option.model == core::ToolModelKind::kCorotational;
    std::cout << std::setw(3) << i << "  " << std::left << std::setw(12) << core::ToolModelKindName(row.option.model)
              << std::right << std::setw(4) << row.option.elements << std::setw(4) << row.option.collide_every
              << std::setw(4) << (corot ? std::to_string(row.option.refactor_every) : "-") << std::setw(4)
              << (corot ? std::to_string(row.option.newton_iterations) : "-");
    if (!row.error.empty()) {
      std::cout << "  ERROR " << row.error << "\n";
      continue;
    }
    std::string flags;
    if (row.reference) flags += "R";
    if (row.current) flags += "C";
    if (row.pareto) flags += "P";
    if (row.chosen) flags += "*";
    if (row.out_of_bound || !row.finite) flags += "!";
    std::cout << std::setw(9) << Fixed(1e-3 * static_cast<double>(row.tick_cost_p50_ns), 1) << std::setw(9)
              << Fixed(1e-3 * static_cast<double>(row.tick_cost_p99_ns), 1) << std::setw(11)
              << Percent(row.rms_force_error) << std::setw(11) << Percent(row.max_force_error) << std::setw(12)
              << Percent(row.peak_force_error) << "  " << flags << "\n";
  }
  std::cout << "\nPareto front (p99 cost against rms error), cheapest first:\n";
  for (const int i : r.pareto) {
    const TuneRow& row = r.rows[static_cast<std::size_t>(i)];
    std::cout << "  " << std::setw(3) << i << "  " << std::setw(8) << Fixed(1e-3 * static_cast<double>(row.tick_cost_p99_ns), 1)
              << " us  " << std::setw(9) << Percent(row.rms_force_error) << " %  " << TuneOptionText(row.option)
              << (row.chosen ? "  <- chosen" : "") << "\n";
  }
  if (r.chosen_row >= 0) {
    const TuneRow& c = r.rows[static_cast<std::size_t>(r.chosen_row)];
    std::cout << "chosen (cheapest p99 with rms error <= " << Percent(r.target) << " %): " << TuneOptionText(c.option)
              << ": p99 " << Fixed(1e-3 * static_cast<double>(c.tick_cost_p99_ns), 1) << " us, p50 "
              << Fixed(1e-3 * static_cast<double>(c.tick_cost_p50_ns), 1) << " us, rms error "
              << Percent(c.rms_force_error) << " %, max " << Percent(c.max_force_error) << " %, peak "
              << Percent(c.peak_force_error) << " %\n";
  } else if (!r.reference.converged) {
    std::cout << "nothing chosen: the reference did not converge\n";
  } else {
    std::cout << "no option meets the target rms error " << Percent(r.target) << " %\n";
  }
  if (r.current_row >= 0) {
    const TuneRow& c = r.rows[static_cast<std::size_t>(r.current_row)];
    std::cout << "the scene's current option (" << TuneOptionText(c.option) << "): ";
    if (!c.error.empty()) std::cout << "ERROR " << c.error << "\n";
    else
      std::cout << "p99 " << Fixed(1e-3 * static_cast<double>(c.tick_cost_p99_ns), 1) << " us, p50 "
                << Fixed(1e-3 * static_cast<double>(c.tick_cost_p50_ns), 1) << " us, rms error "
                << Percent(c.rms_force_error) << " %\n";
  }
}

// "2025-06-01, pliant tune 0.6.0, 4512 ticks of cavity_molar.json".
std::string TunedStamp(std::int64_t ticks, const std::string& script_path) {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char date[32];
  std::strftime(date, sizeof(date), "%Y-%m-%d", &utc);
  return std::string(date) + ", pliant tune " + PLIANT_VERSION + ", " + std::to_string(ticks) + " ticks of " +
         fs::path(script_path).filename().string();
}

}  // namespace

int RunTuneCommand(const std::vector<std::string>& argv) {
  TuneArgs a;
  if (const int code = ParseArgs(argv, &a); code >= 0) return code;

  // 1. Scene, script, output paths: every input checked before anything runs.
  const std::string scene_path = ResolveAsset(a.scene, "scenes");
  if (std::string used; IsScenarioFile(scene_path, &used)) {
    return Usage(scene_path + " is a scenario: tune its scene (\"" + used + "\")");
  }
  haptics::SceneSpec spec;
  if (core::Status st = haptics::ParseSceneFile(scene_path, &spec); !st.ok()) {
    std::cerr << "pliant tune: " << st.message() << "\n";
    return kExitBadInput;
  }
  std::string script_path;
  if (a.stylus.empty()) {
    fs::path demo = AssetDir() / "scripts" / (spec.name + ".json");
    if (!fs::exists(demo)) demo = GoodScriptPath(spec.name);
    if (!fs::exists(demo)) return Usage("missing --stylus SCRIPT (scene \"" + spec.name + "\" has no demo script)");
    script_path = demo.string();
  } else {
    script_path = ResolveAsset(a.stylus, "scripts");
  }
  haptics::StylusScript script;
  if (core::Status st = haptics::ParseStylusScriptFile(script_path, &script); !st.ok()) {
    std::cerr << "pliant tune: " << st.message() << "\n";
    return kExitBadInput;
  }
  if (!a.plot.empty()) {
    const fs::path parent = fs::absolute(a.plot).parent_path();
    if (!fs::is_directory(parent))
      return Usage("--plot " + a.plot + ": no directory " + parent.string());
  }
  if (a.write && access(scene_path.c_str(), W_OK) != 0)
    return Usage("--write: the scene file " + scene_path + " is not writable");
  haptics::LoadedScene scene;
  if (core::Status st = haptics::LoadScene(spec, &scene); !st.ok()) {
    std::cerr << "pliant tune: " << st.message() << "\n";
    return kExitBadInput;
  }
  // The distance-field options share one bake (the scene's voxel).
  if (core::Status st = haptics::PrepareDistanceFields(spec.simulation.field, &scene); !st.ok()) {
    std::cerr << "pliant tune: " << st.message() << "\n";
    return kExitBadInput;
  }

  // 2. The measurement (progress on a terminal).
  TuneSettings settings;
  settings.script = &script;
  settings.max_ticks = a.max_ticks > 0 ? a.max_ticks
                       : a.seconds > 0.0 ? std::max<long long>(1, std::llround(a.seconds * spec.servo_rate_hz))
                                         : -1;
  settings.runs = static_cast<int>(a.runs);
  settings.target = a.target;
  const bool tty = isatty(STDERR_FILENO) != 0;
  int shown = -1;
  auto progress = [&](double f) {
    const int pct = static_cast<int>(100.0 * f);
    if (!tty || pct == shown) return;
    shown = pct;
    std::cerr << "\rpliant tune: " << pct << " %" << std::flush;
  };
  TuneResult r;
  const core::Status st = MeasureTune(scene, settings, &r, progress);
  if (tty) std::cerr << "\r                    \r";
  if (!st.ok()) {
    for (const ReferenceLevel& l : r.reference.sequence)
      std::cerr << "pliant tune: reference " << l.elements << " elements: "
                << (l.error.empty() ? "rms " + Fixed(1e3 * l.rms_force_n, 3) + " mN" : l.error) << "\n";
    std::cerr << "pliant tune: " << st.message() << "\n";
    return kExitSolveFailed;
  }

  // 3. The plot, then the scene file.
  int code = kExitOk;
  std::string plot_written, scene_written;
  if (!a.plot.empty()) {
    if (core::Status ps = WritePlotPng(TunePlot(r, spec.name), a.plot, nullptr); !ps.ok()) {
      std::cerr << "pliant tune: " << ps.message() << "\n";
      code = kExitBadInput;
    } else {
      plot_written = a.plot;
    }
  }
  std::string write_error;
  if (a.write) {
    if (!r.reference.converged) {
      write_error = "--write: the reference did not converge (" + r.reference.note + "): nothing written";
    } else if (!ReferenceResolves(r.reference, r.target)) {
      write_error = "--write: the reference's friction path change " + Percent(r.reference.friction_change) +
                    " % is more than half the target " + Percent(r.target) + " %: nothing written";
    } else if (r.chosen_row < 0) {
      write_error = "--write: no option meets the target rms error " + Percent(r.target) + " %: nothing written";
    } else if (core::Status ws = WriteTunedScene(scene_path, r, r.rows[static_cast<std::size_t>(r.chosen_row)],
                                                 TunedStamp(r.ticks, script_path));
               !ws.ok()) {
      write_error = ws.message();
    } else {
      scene_written = scene_path;
    }
    if (!write_error.empty() && code == kExitOk) code = kExitSolveFailed;
  }

  // 4. The report.
  if (a.json) {
    nlohmann::json out = ResultJson(r);
    out["scene"] = spec.name;
    out["scene_file"] = scene_path;
    out["script"] = script_path;
    out["plot"] = plot_written.empty() ? nlohmann::json(nullptr) : nlohmann::json(plot_written);
    out["written"] = scene_written.empty() ? nlohmann::json(nullptr) : nlohmann::json(scene_written);
    if (!write_error.empty()) out["write_error"] = write_error;
    std::cout << JsonText(out, 2) << "\n";
  } else {
    PrintText(r, spec.name, script_path);
    if (!plot_written.empty()) std::cout << "plot: " << plot_written << "\n";
    if (!scene_written.empty()) std::cout << "written: " << scene_written << "\n";
  }
  if (!write_error.empty()) std::cerr << "pliant tune: " << write_error << "\n";
  return code;
}

}  // namespace pliant::app
