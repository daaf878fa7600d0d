#include "report_command.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "classroom_config.h"
#include "cli_args.h"
#include "exit_codes.h"
#include "json_print.h"
#include "number_text.h"
#include "plot.h"
#include "pliant/core/json_nesting.h"
#include "pliant/curriculum/classroom.h"
#include "pliant/curriculum/database.h"
#include "pliant/curriculum/scenario.h"

namespace pliant::app {
namespace {

namespace fs = std::filesystem;
using curriculum::Database;
using curriculum::EventRow;
using curriculum::SessionRow;
using nlohmann::json;

constexpr const char* kReportUsage =
    "usage: pliant report SESSION --out DIR [--db FILE] [--format md|html] [--json]\n"
    "       pliant report --cohort C --out DIR [--db FILE | --server URL ...] [--format md|html] [--json]\n"
    "       pliant report UUID --out DIR --server URL [--user LOGIN] [--password-file F] ...\n"
    "\n"
    "Writes a session's report to DIR (created when missing): report.md (or report.html) with\n"
    "the scenario, trainee, date, status, total and score breakdown, the quality stamp (with a\n"
    "warning when the score is not trustworthy) and the events, and two plots:\n"
    "  force.png           |F| over time from the recording, the scenario's force band shaded,\n"
    "                      its limit as a line, the events as labelled vertical markers\n"
    "  learning_curve.png  the trainee's totals on this scenario per attempt, this one highlighted\n"
    "With --cohort C: cohort.md (or cohort.html), every trainee of cohort C with their sessions,\n"
    "and per scenario each trainee's attempts, best, last and first-to-last change, with\n"
    "curves_SCENARIO.png (every trainee's totals per attempt); from the classroom server with\n"
    "--server, over every station.\n"
    "Files are written under temporary names and renamed at the end: an error leaves nothing.\n"
    "\n"
    "options:\n"
    "  --out DIR        where to write (required)\n"
    "  --db FILE        the database (default: $XDG_DATA_HOME/pliant/pliant.db, else\n"
    "                   ~/.local/share/pliant/pliant.db)\n"
    "  --cohort C       a cohort's report instead of a session's (see above)\n"
    "  --format F       md (default) or html\n"
    "  --server URL     the session from the classroom server (its UUID or first 8+ hex digits;\n"
    "                   the learning curve then spans every station); --user LOGIN and\n"
    "                   --password-file F sign in (docs/DATABASE.md)\n"
    "  --json           print what was written as one JSON object\n"
    "  -h, --help       this help\n"
    "\n"
    "exit codes: 0 ok, 2 bad input (command line, no database, no such session, DIR not writable)\n";

int Usage(const std::string& message) {
  std::cerr << "pliant report: " << message << " (see pliant report --help)\n";
  return kExitBadInput;
}

int Fail(const std::string& message) {
  std::cerr << "pliant report: " << message << "\n";
  return kExitBadInput;
}

struct ReportArgs {
  std::string session, db, out, format = "md", server, user, password_file, cohort;
  bool json = false;
};

int ParseArgs(const std::vector<std::string>& args, ReportArgs* a) {
  std::vector<std::string> seen;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg == "-h" || arg == "--help") {
      std::cout << kReportUsage;
      return kExitOk;
    }
    if (arg == "--json") { a->json = true; continue; }
    if (arg.rfind("-", 0) != 0) {
      if (!a->session.empty()) return Usage("more than one SESSION (\"" + a->session + "\" and \"" + arg + "\")");
      a->session = arg;
      continue;
    }
    std::string name, value;
    if (const std::string error = TakeValuedOption(args, &i, {"--db", "--out", "--format", "--server", "--user", "--password-file",
                                                               "--cohort"},
                                                        &seen, &name, &value);
        !error.empty()) {
      return Usage(error);
    }
    if (value.empty()) return Usage(name + " needs a non-empty value");
    if (name == "--db") a->db = value;
    else if (name == "--server") a->server = value;
    else if (name == "--user") a->user = value;
    else if (name == "--password-file") a->password_file = value;
    else if (name == "--out") a->out = value;
    else if (name == "--cohort") a->cohort = value;
    else if (name == "--format") {
      if (value != "md" && value != "html") return Usage("--format must be md or html (got \"" + value + "\")");
      a->format = value;
    }
  }
  if (!a->cohort.empty() && !a->session.empty())
    return Usage("give SESSION (a session's report) or --cohort C (a cohort's), not both");
  if (a->session.empty() && a->cohort.empty())
    return Usage("missing SESSION (a session id; see pliant db sessions), or --cohort C");
  if (a->out.empty()) return Usage("missing --out DIR");
  return -1;
}


std::string ShortTime(const std::string& iso) {
  if (iso.size() < 19) return iso.empty() ? "-" : iso;
  std::string s = iso.substr(0, 19);
  s[10] = ' ';
  return s + " UTC";
}

double Number(const json& j, const char* key, double fallback = 0.0) {
  return j.is_object() && j.contains(key) && j[key].is_number() ? j[key].get<double>() : fallback;
}

std::string Text(const json& j, const char* key) {
  return j.is_object() && j.contains(key) && j[key].is_string() ? j[key].get<std::string>() : std::string();
}

std::vector<std::string> Strings(const json& j, const char* key) {
  std::vector<std::string> out;
  if (j.is_object() && j.contains(key) && j[key].is_array())
    for (const json& v : j[key])
      if (v.is_string()) out.push_back(v.get<std::string>());
  return out;
}

std::string Join(const std::vector<std::string>& v, const std::string& sep) {
  std::string s;
  for (const std::string& x : v) s += (s.empty() ? "" : sep) + x;
  return s;
}

// The breakdown components in ScoreBreakdown order, with the matching ScoringWeights field.
struct ComponentName {
  const char* key;
  const char* title;
  double curriculum::ScoringWeights::*weight;
};
constexpr ComponentName kComponents[] = {
    {"coverage", "coverage", &curriculum::ScoringWeights::coverage},
    {"force_band", "force_band (time in band)", &curriculum::ScoringWeights::force_band},
    {"overshoot", "overshoot", &curriculum::ScoringWeights::overshoot},
    {"forbidden", "forbidden (zone contacts)", &curriculum::ScoringWeights::forbidden},
    {"time", "time", &curriculum::ScoringWeights::time},
    {"path", "path (deviation)", &curriculum::ScoringWeights::path},
    {"smoothness", "smoothness (jerk)", &curriculum::ScoringWeights::smoothness},
};

const json* Component(const json& b, const char* key) {
  if (b.is_object() && b.contains(key) && b[key].is_number()) return &b[key];
  if (b.is_object() && b.contains("components") && b["components"].is_object() &&
      b["components"].contains(key) && b["components"][key].is_number())
    return &b["components"][key];
  return nullptr;
}

// An event's value with its unit (EventKind of scoring.h): forces in N, lengths in mm.
std::string EventValue(const EventRow& e) {
  if (e.kind == "force_violation" || e.kind == "apical_violation") return "peak " + Fixed(e.value, 3) + " N";
  if (e.kind == "site_probed") return "depth " + Fixed(e.value * 1e3, 2) + " mm";
  if (e.kind == "working_length") return "arc " + Fixed(e.value * 1e3, 2) + " mm";
  if (e.kind == "deviation") return "max " + Fixed(e.value * 1e3, 2) + " mm";
  return e.value != 0.0 ? Fixed(e.value, 4) : "";
}

// A short plot label for an event marker.
std::string EventLabel(const EventRow& e) {
  if (e.kind == "force_violation") return "over " + Fixed(e.value, 2) + " N";
  if (e.kind == "apical_violation") return "apical " + Fixed(e.value, 2) + " N";
  if (e.kind == "target_reached") return "target " + e.detail;
  if (e.kind == "site_probed") return "site " + e.detail;
  if (e.kind == "working_length") return "working length";
  if (e.kind == "forbidden_contact") return "forbidden " + e.detail;
  if (e.kind == "deviation") return "deviation";
  if (e.kind == "safety_event") return "safety " + e.detail;
  if (e.kind == "time_limit") return "time limit";
  return e.kind;
}

PlotColor EventColor(const std::string& kind) {
  if (kind == "target_reached" || kind == "site_probed" || kind == "working_length") return {44, 160, 44};
  if (kind == "time_limit") return {90, 90, 90};
  return {214, 39, 40};
}

// A session as a report names it: its id on this station, its UUID's first 8 digits on the server.
std::string SessionLabel(const SessionRow& s) { return s.id > 0 ? std::to_string(s.id) : s.uuid.substr(0, 8); }
// Whether a learning-curve point is this session.
bool SamePoint(const curriculum::LearningPoint& p, const SessionRow& s) {
  return s.id > 0 ? p.session_id == s.id : (!s.uuid.empty() && p.uuid == s.uuid);
}

// Everything the report shows, gathered before anything is written.
struct ReportData {
  SessionRow session;
  curriculum::ScenarioRow scenario_row;
  bool has_spec = false;
  curriculum::ScenarioSpec spec;
  json breakdown, quality;
  std::vector<EventRow> events;
  std::vector<haptics::ServoSample> samples;
  std::vector<curriculum::LearningPoint> curve;
  std::vector<std::string> warnings;  ///< shown in the report and on stderr.
  std::vector<std::string> notes;     ///< recovered problems: shown on stderr only.
};

// The fields of a stored scenario's JSON the report needs (docs/SCENARIOS.md: "title", "force"
// {"band": [min, max], "limit"}, "weights", "sites" [{"name", "reference_depth"}]), for when the
// full parse fails. False (with `why`) when the band or limit is not there.
bool ReadStoredScenario(const std::string& content, curriculum::ScenarioSpec* spec, std::string* why) {
  json j;
  if (core::JsonNestingExceeded(content) >= 0) {
    *why = "not usable JSON: it " + core::JsonNestingRule();
    return false;
  }
  try {
    j = json::parse(content);
  } catch (const json::exception& e) {
    *why = std::string("not JSON: ") + e.what();
    return false;
  }
  const json* force = j.is_object() && j.contains("force") ? &j["force"] : nullptr;
  if (force == nullptr || !force->is_object() || !force->contains("band") || !(*force)["band"].is_array() ||
      (*force)["band"].size() != 2 || !(*force)["band"][0].is_number() || !(*force)["band"][1].is_number() ||
      !force->contains("limit") || !(*force)["limit"].is_number()) {
    *why = "no \"force\": {\"band\": [min, max], \"limit\"} in it";
    return false;
  }
  spec->title = Text(j, "title");
  spec->force.band_min_n = (*force)["band"][0].get<double>();
  spec->force.band_max_n = (*force)["band"][1].get<double>();
  spec->force.limit_n = (*force)["limit"].get<double>();
  if (j.contains("weights") && j["weights"].is_object()) {
    const json& w = j["weights"];
    curriculum::ScoringWeights* out = &spec->weights;
    for (auto [key, field] : {std::pair{"coverage", &out->coverage}, {"force_band", &out->force_band},
                              {"overshoot", &out->overshoot}, {"forbidden", &out->forbidden},
                              {"time", &out->time}, {"path", &out->path}, {"smoothness", &out->smoothness}})
      *field = Number(w, key, *field);
  }
  if (j.contains("sites") && j["sites"].is_array()) {
    for (const json& site : j["sites"]) {
      curriculum::ProbingSiteSpec ps;
      ps.name = Text(site, "name");
      ps.reference_depth_m = Number(site, "reference_depth");
      spec->sites.push_back(ps);
    }
  }
  return true;
}

// Markdown/HTML emitters over the same content.
class Doc {
 public:
  explicit Doc(bool html) : html_(html) {}
  void Heading(int level, const std::string& s) {
    if (html_) out_ += "<h" + std::to_string(level) + ">" + Esc(s) + "</h" + std::to_string(level) + ">\n";
    else out_ += std::string(level, '#') + " " + Md(s) + "\n\n";
  }
  void Para(const std::string& s) {
    if (html_) out_ += "<p>" + Esc(s) + "</p>\n";
    else out_ += Md(s) + "\n\n";
  }
  void Warning(const std::string& s) {
    if (html_) out_ += "<p class=\"warning\"><strong>Warning:</strong> " + Esc(s) + "</p>\n";
    else out_ += "> **Warning:** " + Md(s) + "\n\n";
  }
  void Table(const std::vector<std::string>& head, const std::vector<std::vector<std::string>>& rows) {
    if (html_) {
      out_ += "<table>\n<tr>";
      for (const std::string& h : head) out_ += "<th>" + Esc(h) + "</th>";
      out_ += "</tr>\n";
      for (const auto& r : rows) {
        out_ += "<tr>";
        for (const std::string& c : r) out_ += "<td>" + Esc(c) + "</td>";
        out_ += "</tr>\n";
      }
      out_ += "</table>\n";
      return;
    }
    out_ += "|";
    for (const std::string& h : head) out_ += " " + Md(h) + " |";
    out_ += "\n|";
    for (size_t i = 0; i < head.size(); ++i) out_ += "---|";
    out_ += "\n";
    for (const auto& r : rows) {
      out_ += "|";
      for (const std::string& c : r) out_ += " " + Cell(c) + " |";
      out_ += "\n";
    }
    out_ += "\n";
  }
  void Image(const std::string& file, const std::string& alt) {
    if (html_) out_ += "<p><img src=\"" + Esc(file) + "\" alt=\"" + Esc(alt) + "\"></p>\n";
    else out_ += "![" + Md(alt) + "](" + file + ")\n\n";
  }
  std::string Finish(const std::string& title) const {
    if (!html_) return out_;
    return "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>" + Esc(title) +
           "</title>\n<style>body{font-family:sans-serif;max-width:60em;margin:2em auto}"
           "table{border-collapse:collapse;margin-bottom:1em}td,th{border:1px solid #ccc;padding:2px 8px;"
           "text-align:left}.warning{background:#fdd;border-left:4px solid #c00;padding:6px}</style>\n"
           "</head>\n<body>\n" + out_ + "</body>\n</html>\n";
  }

 private:
  static std::string Esc(const std::string& s) {
    std::string o;
    for (char c : s) {
      switch (c) {
        case '&': o += "&amp;"; break;
        case '<': o += "&lt;"; break;
        case '>': o += "&gt;"; break;
        case '"': o += "&quot;"; break;
        default: o += c;
      }
    }
    return o;
  }
  // Markdown text: characters that would start markup are escaped (not '_': intraword
  // underscores are literal in CommonMark, and snake_case names stay readable and searchable).
  static std::string Md(const std::string& s) {
    std::string o;
    for (char c : s) {
      if (std::string("\\`*[]<>|#").find(c) != std::string::npos) o += '\\';
      o += (c == '\n' || c == '\r') ? ' ' : c;
    }
    return o;
  }
  static std::string Cell(const std::string& s) { return s.empty() ? "-" : Md(s); }
  bool html_;
  std::string out_;
};

std::string BuildDocument(const ReportData& d, bool html, const std::string& force_png, const std::string& curve_png) {
  const SessionRow& s = d.session;
  const std::string title = d.has_spec && !d.spec.title.empty() ? d.spec.title
                            : !d.scenario_row.title.empty()  ? d.scenario_row.title
                                                             : s.scenario;
  Doc doc(html);
  doc.Heading(1, title + ": session " + SessionLabel(s));
  for (const std::string& w : d.warnings) doc.Warning(w);
  doc.Table({"", ""},
            {{"trainee", s.trainee},
             {"scenario", s.scenario + " (" + (d.scenario_row.type.empty() ? "-" : d.scenario_row.type) +
                              ", hash " + s.scenario_hash + ")"},
             {"date", ShortTime(s.started)},
             {"ended", ShortTime(s.ended)},
             {"status", curriculum::SessionStatusName(s.status)},
             {"device", s.device + ", " + (s.realtime ? "real time" : "virtual time") + ", " + Fixed(s.rate_hz, 0) + " Hz"},
             {"script", s.script.empty() ? "live device" : s.script},
             {"run", std::to_string(s.ticks) + " ticks, " + Fixed(s.duration_s, 3) + " s"},
             {"recording", std::to_string(s.recorded_ticks) + " ticks in " + std::to_string(s.chunks) + " chunks"}});

  // Score and breakdown.
  if (!s.has_score) {
    doc.Heading(2, "Score: none");
    doc.Para(std::string("The session is ") + curriculum::SessionStatusName(s.status) + ": it has no score.");
  } else {
    doc.Heading(2, "Score: " + Fixed(s.total, 1) + " / 100");
    if (!s.trustworthy) {
      const std::vector<std::string> reasons = Strings(d.quality, "reasons");
      doc.Warning("this score is NOT TRUSTWORTHY" + (reasons.empty() ? std::string() : " (" + Join(reasons, "; ") + ")") +
                  ": the run behind it missed deadlines, lost samples or had safety faults. Do not use it to assess the trainee.");
    }
    std::vector<std::vector<std::string>> rows;
    for (const ComponentName& c : kComponents) {
      const json* v = Component(d.breakdown, c.key);
      rows.push_back({c.title, v ? Fixed(v->get<double>(), 3) : "-", d.has_spec ? Fixed(d.spec.weights.*c.weight, 1) : "-"});
    }
    doc.Table({"component", "score (0..1)", "weight"}, rows);
    const json& b = d.breakdown;
    if (b.is_object()) {
      std::vector<std::vector<std::string>> m = {
          {"targets reached", Fixed(Number(b, "targets_reached"), 0) + " / " + Fixed(Number(b, "targets_total"), 0)},
          {"completed", b.value("completed", false) ? "yes, at " + Fixed(Number(b, "completion_time_s"), 2) + " s" : "no"},
          {"time in band", Fixed(Number(b, "time_in_band_s"), 2) + " s of " + Fixed(Number(b, "time_in_contact_s"), 2) + " s in contact"},
          {"overshoots", Fixed(Number(b, "overshoot_count"), 0) + ", peak |F| " + Fixed(Number(b, "peak_force_n"), 3) + " N"},
          {"forbidden contacts", Fixed(Number(b, "forbidden_contacts"), 0)},
          {"tip path", Fixed(Number(b, "path_length_m") * 1e3, 1) + " mm, log dimensionless jerk " +
                           Fixed(Number(b, "log_dimensionless_jerk"), 2)}};
      const std::vector<std::string> missed = Strings(b, "targets_missed");
      if (!missed.empty()) m.push_back({"missed", Join(missed, ", ")});
      if (Number(b, "peak_apical_force_n") > 0.0) m.push_back({"peak apical force", Fixed(Number(b, "peak_apical_force_n"), 3) + " N"});
      if (Number(b, "rms_deviation_m") > 0.0)
        m.push_back({"path deviation", "rms " + Fixed(Number(b, "rms_deviation_m") * 1e3, 2) + " mm, max " +
                                           Fixed(Number(b, "max_deviation_m") * 1e3, 2) + " mm"});
      if (Number(b, "reached_length_m") > 0.0) m.push_back({"reached length", Fixed(Number(b, "reached_length_m") * 1e3, 2) + " mm"});
      doc.Table({"measurement", "value"}, m);
      // Probing depths per site, with the anatomy's reference depth when the scenario is known.
      if (b.contains("sites") && b["sites"].is_array() && !b["sites"].empty()) {
        std::vector<std::vector<std::string>> sites;
        for (const json& site : b["sites"]) {
          const std::string name = Text(site, "name");
          std::string reference = "-";
          if (d.has_spec)
            for (const curriculum::ProbingSiteSpec& ps : d.spec.sites)
              if (ps.name == name) reference = Fixed(ps.reference_depth_m * 1e3, 2);
          sites.push_back({name, site.value("probed", false) ? "yes" : "no", Fixed(Number(site, "depth_m") * 1e3, 2),
                           reference, Fixed(Number(site, "force_at_depth_n"), 3),
                           site.value("force_in_band", false) ? "yes" : "no"});
        }
        doc.Heading(3, "Probing depths");
        doc.Table({"site", "probed", "depth (mm)", "reference (mm)", "force (N)", "in band"}, sites);
      }
    }
  }

  // Quality stamp.
  doc.Heading(2, "Quality stamp");
  if (!d.quality.is_object()) {
    doc.Para("No quality stamp is stored for this session.");
  } else {
    const json& q = d.quality;
    const bool ok = q.value("trustworthy", true);
    if (!ok) doc.Warning("the run is not trustworthy: " + Join(Strings(q, "reasons"), "; "));
    // The tick period histogram (real time only) as its share near the nominal period and two
    // quantiles (upper bin edges: the histogram's resolution).
    std::string periods = q.value("realtime", false) ? "-" : "virtual time (not timed)";
    if (q.value("realtime", false) && q.contains("period_histogram") && q["period_histogram"].is_array()) {
      const double bin = Number(q, "period_bin_us", 50.0);
      const double nominal = Number(q, "rate_hz") > 0.0 ? 1e6 / Number(q, "rate_hz") : 0.0;
      std::vector<double> counts;
      for (const json& c : q["period_histogram"]) counts.push_back(c.is_number() ? c.get<double>() : 0.0);
      double total = 0.0, near = 0.0;
      for (size_t i = 0; i < counts.size(); ++i) {
        total += counts[i];
        // Bins overlapping nominal +- one bin width.
        if ((i + 1) * bin > nominal - bin && i * bin < nominal + bin) near += counts[i];
      }
      auto quantile = [&](double f) {
        double sum = 0.0;
        for (size_t i = 0; i < counts.size(); ++i) {
          sum += counts[i];
          if (sum >= f * total) return i + 1 == counts.size() ? "> " + Fixed(i * bin, 0) : "<= " + Fixed((i + 1) * bin, 0);
        }
        return std::string("-");
      };
      if (total > 0.0) {
        periods = Fixed(total, 0) + " periods: " + Fixed(100.0 * near / total, 1) + " % within " + Fixed(bin, 0) +
                  " us of " + Fixed(nominal, 0) + " us; median " + quantile(0.5) + " us, 99 % " + quantile(0.99) +
                  " us; " + Fixed(counts.back(), 0) + " at or over " + Fixed((counts.size() - 1) * bin, 0) + " us";
      }
    }
    doc.Table({"", ""},
              {{"trustworthy", ok ? "yes" : "NO"},
               {"pliant version", Text(q, "pliant_version")},
               {"scenario hash", Text(q, "scenario_hash")},
               {"device", Text(q, "device") + ", " + (q.value("realtime", false) ? "real time" : "virtual time")},
               {"servo rate", Fixed(Number(q, "rate_hz"), 0) + " Hz"},
               {"ticks", Fixed(Number(q, "ticks"), 0)},
               {"overruns", Fixed(Number(q, "overruns"), 0)},
               {"safety events", Fixed(Number(q, "safety_events"), 0)},
               {"samples dropped", Fixed(Number(q, "samples_dropped"), 0)},
               {"tick periods", periods}});
  }

  // Events.
  doc.Heading(2, "Events (" + std::to_string(d.events.size()) + ")");
  if (d.events.empty()) {
    doc.Para("No events.");
  } else {
    std::vector<std::vector<std::string>> rows;
    for (const EventRow& e : d.events)
      rows.push_back({Fixed(e.time_s, 3), e.kind, e.duration_s > 0.0 ? Fixed(e.duration_s, 3) : "", EventValue(e), e.detail});
    doc.Table({"time (s)", "kind", "duration (s)", "value", "detail"}, rows);
  }

  // Plots.
  doc.Heading(2, "Force");
  doc.Image(force_png, "handle force magnitude over time");
  doc.Heading(2, "Learning curve");
  bool on_curve = false;
  for (const curriculum::LearningPoint& p : d.curve) on_curve = on_curve || SamePoint(p, s);
  doc.Para(std::to_string(d.curve.size()) + " scored attempt" + (d.curve.size() == 1 ? "" : "s") + " of " +
           s.trainee + " on " + s.scenario + (on_curve ? ", this one highlighted." : "; this session has no score, so it is not on the curve."));
  doc.Image(curve_png, "totals per attempt");
  return doc.Finish(title);
}

PlotSpec ForcePlot(const ReportData& d) {
  PlotSpec p;
  p.title = "Session " + SessionLabel(d.session) + ": handle force |F|";
  p.x_label = "time (s)";
  p.y_label = "|F| (N)";
  p.y_from_zero = true;
  p.empty_message = "no recorded ticks";
  PlotSeries s;
  s.label = "|F|";
  s.thickness = 1;
  s.x.reserve(d.samples.size());
  s.y.reserve(d.samples.size());
  for (const haptics::ServoSample& sample : d.samples) {
    s.x.push_back(sample.time_s);
    s.y.push_back(sample.force_n.norm());
  }
  p.series.push_back(std::move(s));
  if (d.has_spec) {
    p.bands.push_back({d.spec.force.band_min_n, d.spec.force.band_max_n, {200, 235, 200},
                       "band " + Fixed(d.spec.force.band_min_n, 2) + "-" + Fixed(d.spec.force.band_max_n, 2) + " N"});
    p.hlines.push_back({d.spec.force.limit_n, {214, 39, 40}, 1, "limit " + Fixed(d.spec.force.limit_n, 2) + " N"});
  }
  // A marker per event, labelled where there is room (the events table lists them all); the
  // scored events claim the label rows before the safety events.
  for (const bool safety : {false, true})
    for (const EventRow& e : d.events)
      if ((e.kind == "safety_event") == safety) p.markers.push_back({e.time_s, EventColor(e.kind), EventLabel(e)});
  return p;
}

// A plot of totals (0..100) per attempt: a learning curve's axes.
PlotSpec AttemptPlot(const std::string& title) {
  PlotSpec p;
  p.title = title;
  p.x_label = "attempt";
  p.y_label = "total";
  p.fixed_y = true;
  p.y_min = 0.0;
  p.y_max = 100.0;
  p.integer_x_ticks = true;
  return p;
}

PlotSpec CurvePlot(const ReportData& d) {
  PlotSpec p = AttemptPlot(d.session.trainee + " on " + d.session.scenario + ": total per attempt");
  p.empty_message = "no scored attempts";
  PlotSeries s;
  s.label = "total";
  s.marker_radius = 3;
  for (size_t i = 0; i < d.curve.size(); ++i) {
    const curriculum::LearningPoint& lp = d.curve[i];
    s.x.push_back(static_cast<double>(i + 1));
    s.y.push_back(lp.total);
    // Untrustworthy attempts: a hollow grey ring around the point.
    if (!lp.trustworthy) p.points.push_back({static_cast<double>(i + 1), lp.total, {127, 127, 127}, 7, false, "untrusted"});
    if (SamePoint(lp, d.session))
      p.points.push_back({static_cast<double>(i + 1), lp.total, {255, 127, 14}, 7, true, "this session"});
  }
  // Half an attempt of room on each side so the first and last points are not on the frame.
  if (!d.curve.empty()) {
    p.fixed_x = true;
    p.x_min = 0.5;
    p.x_max = static_cast<double>(d.curve.size()) + 0.5;
  }
  p.series.push_back(std::move(s));
  return p;
}

// Removes the temporary files (and nothing else) on every exit path that has not committed.
struct TempFiles {
  std::vector<fs::path> paths;
  bool committed = false;
  ~TempFiles() {
    if (committed) return;
    std::error_code ec;
    for (const fs::path& p : paths) fs::remove(p, ec);
  }
};

}  // namespace

// A file-name-safe form of a scenario name.
std::string FileSafe(const std::string& name) {
  std::string o;
  for (char c : name) o += (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-') ? c : '_';
  return o.empty() ? "scenario" : o.substr(0, 64);
}

// `pliant report --cohort C`: every trainee of the cohort, per scenario their attempts and curves.
int RunCohortReport(const ReportArgs& a) {
  const bool remote = !a.server.empty() || !a.user.empty();
  if (remote && !a.db.empty()) return Usage("--db and --server name two different databases: give one");
  std::vector<SessionRow> sessions;
  std::vector<curriculum::TraineeRow> trainees;
  std::string source;
  if (remote) {
    std::unique_ptr<curriculum::ClassroomServer> server;
    if (const int code = ConnectForCommand("report", a.server, a.user, a.password_file, &server); code >= 0) return code;
    source = "server " + server->describe() + " (every station; what " + server->describe().substr(0, server->describe().find('@')) +
             " may read)";
    if (core::Status st = server->ListSessions({}, a.cohort, &sessions); !st.ok()) return Fail(st.message());
    if (core::Status st = server->ListTrainees(&trainees); !st.ok()) return Fail(st.message());
  } else {
    const std::string db_path = a.db.empty() ? Database::DefaultPath() : a.db;
    std::error_code ec;
    if (!fs::exists(db_path, ec)) return Fail("no database at " + db_path + " (give --db FILE, or record a session with pliant run)");
    std::unique_ptr<Database> db;
    if (core::Status st = Database::Open(db_path, /*create=*/false, &db); !st.ok()) return Fail(st.message());
    source = db_path + " (this station)";
    if (core::Status st = db->ListTrainees(&trainees); !st.ok()) return Fail(st.message());
    std::vector<SessionRow> all;
    if (core::Status st = db->ListSessions({}, &all); !st.ok()) return Fail(st.message());
    for (const SessionRow& r : all)
      for (const curriculum::TraineeRow& t : trainees)
        if (t.name == r.trainee && t.cohort == a.cohort) sessions.push_back(r);
  }
  std::vector<std::string> members;
  for (const curriculum::TraineeRow& t : trainees)
    if (t.cohort == a.cohort) members.push_back(t.name);
  // Per scenario, per trainee: the scored totals in order (oldest first, as listed).
  std::map<std::string, std::map<std::string, std::vector<const SessionRow*>>> by_scenario;
  std::map<std::string, int> per_trainee, scored_per_trainee;
  for (const SessionRow& r : sessions) {
    ++per_trainee[r.trainee];
    if (!r.has_score) continue;
    ++scored_per_trainee[r.trainee];
    by_scenario[r.scenario][r.trainee].push_back(&r);
  }
  for (const auto& [name, n] : per_trainee)
    if (std::find(members.begin(), members.end(), name) == members.end()) members.push_back(name);
  std::sort(members.begin(), members.end());

  Doc doc(a.format == "html");
  const std::string title = "Cohort " + a.cohort;
  doc.Heading(1, title);
  doc.Para("From " + source + ": " + std::to_string(members.size()) + " trainees, " + std::to_string(sessions.size()) +
           " sessions.");
  std::vector<std::vector<std::string>> rows;
  for (const std::string& m : members)
    rows.push_back({m, std::to_string(per_trainee[m]), std::to_string(scored_per_trainee[m])});
  doc.Table({"trainee", "sessions", "scored"}, rows);
  json scenarios_json = json::array();
  std::vector<std::pair<std::string, PlotSpec>> plots;
  static const PlotColor kPalette[] = {{31, 119, 180}, {255, 127, 14}, {44, 160, 44}, {214, 39, 40}, {148, 103, 189},
                                       {140, 86, 75},  {227, 119, 194}, {127, 127, 127}, {188, 189, 34}, {23, 190, 207}};
  for (const auto& [scenario, by_trainee] : by_scenario) {
    doc.Heading(2, scenario);
    std::vector<std::vector<std::string>> srows;
    json tj = json::array();
    PlotSpec p = AttemptPlot("Cohort " + a.cohort + " on " + scenario + ": total per attempt");
    std::size_t most = 1, k = 0;
    for (const auto& [trainee, attempts] : by_trainee) {
      double best = 0.0;
      int untrusted = 0;
      PlotSeries line;
      line.label = trainee;
      line.marker_radius = 3;
      line.color = kPalette[k++ % (sizeof(kPalette) / sizeof(kPalette[0]))];
      for (std::size_t i = 0; i < attempts.size(); ++i) {
        best = std::max(best, attempts[i]->total);
        untrusted += attempts[i]->trustworthy ? 0 : 1;
        line.x.push_back(static_cast<double>(i + 1));
        line.y.push_back(attempts[i]->total);
      }
      most = std::max(most, attempts.size());
      const double first = attempts.front()->total, last = attempts.back()->total;
      srows.push_back({trainee, std::to_string(attempts.size()), Fixed(best, 1), Fixed(last, 1),
                       (last >= first ? "+" : "") + Fixed(last - first, 1), std::to_string(untrusted)});
      tj.push_back({{"trainee", trainee}, {"attempts", attempts.size()}, {"best", best}, {"first", first},
                    {"last", last}, {"untrustworthy", untrusted}});
      p.series.push_back(std::move(line));
    }
    p.fixed_x = true;
    p.x_min = 0.5;
    p.x_max = static_cast<double>(most) + 0.5;
    doc.Table({"trainee", "scored attempts", "best", "last", "first to last", "not trustworthy"}, srows);
    const std::string png = "curves_" + FileSafe(scenario) + ".png";
    doc.Image(png, "Cohort " + a.cohort + " on " + scenario);
    plots.emplace_back(png, std::move(p));
    scenarios_json.push_back({{"scenario", scenario}, {"trainees", tj}, {"plot", png}});
  }
  if (by_scenario.empty()) doc.Para("No scored sessions yet.");

  // Written under temporary names, renamed at the end.
  const fs::path out = a.out;
  std::error_code ec;
  fs::create_directories(out, ec);
  if (!fs::is_directory(out, ec))
    return Fail("--out " + a.out + ": cannot create the directory (" + (ec ? ec.message() : std::string("a file of that name exists")) + ")");
  const std::string doc_name = a.format == "html" ? "cohort.html" : "cohort.md";
  const std::string tag = ".tmp-" + std::to_string(getpid());
  TempFiles temp;
  std::vector<std::pair<fs::path, fs::path>> moves;
  for (const auto& [png, spec] : plots) {
    const fs::path tmp = out / ("." + png.substr(0, png.size() - 4) + tag + ".png");
    temp.paths.push_back(tmp);
    PlotLayout layout;
    if (core::Status st = WritePlotPng(spec, tmp.string(), &layout); !st.ok()) return Fail("--out " + a.out + ": " + st.message());
    moves.emplace_back(tmp, out / png);
  }
  const fs::path doc_tmp = out / ("." + doc_name + tag);
  temp.paths.push_back(doc_tmp);
  {
    std::ofstream f(doc_tmp, std::ios::binary | std::ios::trunc);
    f << doc.Finish(title);
    f.close();
    if (!f) return Fail("--out " + a.out + ": cannot write " + doc_tmp.string());
  }
  moves.emplace_back(doc_tmp, out / doc_name);
  for (const auto& [from, to] : moves) {
    fs::rename(from, to, ec);
    if (ec) return Fail("--out " + a.out + ": cannot rename " + from.string() + " to " + to.string() + " (" + ec.message() + ")");
  }
  temp.committed = true;
  if (a.json) {
    json files = json::array();
    for (const auto& m : moves) files.push_back(m.second.string());
    std::cout << JsonText(json{{"cohort", a.cohort}, {"source", source}, {"trainees", members},
                               {"sessions", sessions.size()}, {"scenarios", scenarios_json}, {"files", files}},
                          2)
              << "\n";
    return kExitOk;
  }
  std::cout << "report of cohort " << a.cohort << ": " << members.size() << " trainees, " << sessions.size()
            << " sessions, " << by_scenario.size() << " scenarios\n";
  for (const auto& m : moves) std::cout << "  wrote " << m.second.string() << "\n";
  return kExitOk;
}

int RunReportCommand(const std::vector<std::string>& args) {
  ReportArgs a;
  if (const int code = ParseArgs(args, &a); code >= 0) return code;
  if (!a.cohort.empty()) return RunCohortReport(a);
  const bool remote = !a.server.empty() || !a.user.empty();
  if (remote && !a.db.empty()) return Usage("--db and --server name two different databases: give one");
  std::int64_t id = 0;
  if (!remote && (!ParseInteger(a.session, &id) || id < 1))
    return Usage("SESSION must be a session id, an integer >= 1 (got \"" + a.session + "\")");

  // 1. The database and the session: every input read before anything is written.
  ReportData d;
  std::string db_path;
  std::unique_ptr<Database> db;
  std::unique_ptr<curriculum::ClassroomServer> server;
  if (remote) {
    if (const int code = ConnectForCommand("report", a.server, a.user, a.password_file, &server); code >= 0) return code;
    db_path = "server " + server->describe();
    if (core::Status st = server->GetSession(a.session, &d.session, &d.scenario_row); !st.ok()) return Fail(st.message());
  } else {
    db_path = a.db.empty() ? Database::DefaultPath() : a.db;
    std::error_code ec;
    if (!fs::exists(db_path, ec)) return Fail("no database at " + db_path + " (give --db FILE, or record a session with pliant run)");
    if (fs::is_directory(db_path, ec)) return Fail(db_path + " is a directory, not a database file");
    if (core::Status st = Database::Open(db_path, /*create=*/false, &db); !st.ok()) return Fail(st.message());
    if (core::Status st = db->GetSession(id, &d.session); !st.ok())
      return Fail("session " + std::to_string(id) + ": " + st.message() + " (in " + db_path + ")");
    if (core::Status st = db->GetScenario(d.session.scenario_id, &d.scenario_row); !st.ok())
      return Fail("session " + std::to_string(id) + ": its scenario: " + st.message());
  }
  const std::string label = SessionLabel(d.session);
  std::error_code ec;
  // The stored scenario text gives the title, the force band, the limit, the weights and the
  // probing sites' reference depths. The full parse also checks the scene's mesh files; when they
  // moved, the few fields the report needs are read from the stored JSON (docs/SCENARIOS.md).
  {
    const std::string base = fs::path(d.scenario_row.source).parent_path().string();
    const std::string source = d.scenario_row.source.empty() ? "scenario " + d.scenario_row.name : d.scenario_row.source;
    const core::Status st = curriculum::ParseScenarioText(d.scenario_row.content, source + " (stored)",
                                                          d.scenario_row.scene_content, source + " (stored scene)",
                                                          base, &d.spec);
    if (st.ok()) {
      d.has_spec = true;
    } else {
      std::string why;
      d.has_spec = ReadStoredScenario(d.scenario_row.content, &d.spec, &why);
      if (d.has_spec) {
        d.notes.push_back("the stored scenario did not parse in full (" + st.message() +
                          "); its force band, weights and sites were read from the stored text");
      } else {
        d.warnings.push_back("the stored scenario could not be read, so the force band and weights are missing: " +
                             st.message() + "; " + why);
      }
    }
  }
  auto parse_stored = [&](const std::string& text, const char* what, json* target) {
    if (text.empty()) return;
    if (core::JsonNestingExceeded(text) >= 0) {
      d.warnings.push_back(std::string("the stored ") + what + " is not usable JSON (it " +
                           core::JsonNestingRule() + ")");
      return;
    }
    try {
      *target = json::parse(text);
    } catch (const json::exception& e) {
      d.warnings.push_back(std::string("the stored ") + what + " is not valid JSON (" + e.what() + ")");
    }
  };
  parse_stored(d.session.breakdown_json, "score breakdown", &d.breakdown);
  parse_stored(d.session.quality_json, "quality stamp", &d.quality);
  if (core::Status st = remote ? server->ListEvents(d.session.uuid, &d.events) : db->ListEvents(id, &d.events); !st.ok())
    return Fail(st.message());
  if (core::Status st = remote ? server->ReadRecording(d.session.uuid, &d.samples) : db->ReadRecording(id, &d.samples);
      !st.ok()) {
    d.samples.clear();
    d.warnings.push_back("the recording could not be read, the force plot is empty: " + st.message());
  }
  if (core::Status st = remote ? server->LearningCurve(d.session.trainee, d.session.scenario, &d.curve)
                               : db->LearningCurve(d.session.trainee_id, d.session.scenario, &d.curve);
      !st.ok())
    return Fail(st.message());

  // 2. The output directory.
  const fs::path out = a.out;
  fs::create_directories(out, ec);
  if (ec || !fs::is_directory(out)) {
    return Fail("--out " + a.out + ": cannot create the directory (" +
                (ec ? ec.message() : std::string("a file of that name exists")) + ")");
  }

  // 3. Temporary files, renamed at the end.
  const std::string doc_name = a.format == "html" ? "report.html" : "report.md";
  const std::string tag = ".tmp-" + std::to_string(getpid());
  TempFiles temp;
  const fs::path force_tmp = out / (".force" + tag + ".png");
  const fs::path curve_tmp = out / (".learning_curve" + tag + ".png");
  const fs::path doc_tmp = out / ("." + doc_name + tag);
  temp.paths = {force_tmp, curve_tmp, doc_tmp};
  PlotLayout layout;
  if (core::Status st = WritePlotPng(ForcePlot(d), force_tmp.string(), &layout); !st.ok())
    return Fail("--out " + a.out + ": " + st.message());
  if (core::Status st = WritePlotPng(CurvePlot(d), curve_tmp.string(), &layout); !st.ok())
    return Fail("--out " + a.out + ": " + st.message());
  {
    std::ofstream f(doc_tmp, std::ios::binary | std::ios::trunc);
    f << BuildDocument(d, a.format == "html", "force.png", "learning_curve.png");
    f.close();
    if (!f) return Fail("--out " + a.out + ": cannot write " + doc_tmp.string());
  }
  const std::vector<std::pair<fs::path, fs::path>> moves = {
      {force_tmp, out / "force.png"}, {curve_tmp, out / "learning_curve.png"}, {doc_tmp, out / doc_name}};
  for (const auto& [from, to] : moves) {
    fs::rename(from, to, ec);
    if (ec) return Fail("--out " + a.out + ": cannot rename " + from.string() + " to " + to.string() + " (" + ec.message() + ")");
  }
  temp.committed = true;

  // 4. What was written.
  for (const std::string& w : d.warnings) std::cerr << "pliant report: warning: session " << id << ": " << w << "\n";
  for (const std::string& n : d.notes) std::cerr << "pliant report: note: session " << label << ": " << n << "\n";
  if (a.json) {
    json files = json::array();
    for (const auto& m : moves) files.push_back(m.second.string());
    const json j = {{"session", remote ? json(d.session.uuid) : json(id)},
                    {"database", db_path},
                    {"out", out.string()},
                    {"format", a.format},
                    {"files", files},
                    {"has_score", d.session.has_score},
                    {"total", d.session.has_score ? json(d.session.total) : json()},
                    {"trustworthy", d.session.trustworthy},
                    {"recorded_ticks", d.samples.size()},
                    {"events", d.events.size()},
                    {"attempts", d.curve.size()},
                    {"warnings", d.warnings}};
    std::cout << JsonText(j, 2) << "\n";
    return kExitOk;
  }
  std::cout << "report of session " << label << " (" << d.session.scenario << ", " << d.session.trainee << ")";
  if (d.session.has_score) std::cout << ", total " << Fixed(d.session.total, 1) << (d.session.trustworthy ? "" : " (NOT TRUSTWORTHY)");
  std::cout << "\n";
  for (const auto& m : moves) std::cout << "  wrote " << m.second.string() << "\n";
  return kExitOk;
}

}  // namespace pliant::app
