#include "contact_report.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <string>

namespace pliant::bench {
namespace {

/// A target of issue 3: a speedup (peer / case), a tick fraction (case / 1 ms) or a growth
/// (case at `size_b` / case at `size`).
struct ContactTarget {
  enum class Kind { kSpeedup, kTickFraction, kGrowth };
  std::string key;
  Kind kind;
  std::string name, peer;
  int size = 0, size_b = 0;
  double threshold = 0.0;  ///< speedup >= it; fraction and growth <= it; 0 = no target.
};

std::vector<ContactTarget> Targets(const std::vector<CaseInfo>& cases) {
  std::set<int> sizes;
  for (const CaseInfo& c : cases) sizes.insert(c.nodes);
  std::vector<ContactTarget> out;
  const bool has_tick = std::any_of(cases.begin(), cases.end(),
                                    [](const CaseInfo& c) { return c.name == "rod_contact_tick"; });
  if (has_tick) {
    out.push_back({"rod_contact_tick_at_100000_tick_fraction", ContactTarget::Kind::kTickFraction,
                   "rod_contact_tick", "", 100000, 0, 0.02});
    out.push_back({"rod_contact_tick_growth_100000_to_1000000", ContactTarget::Kind::kGrowth,
                   "rod_contact_tick", "", 100000, 1000000, 2.0});
  }
  for (const int t : sizes) {
    out.push_back({"capsule_query_vs_cgal_segment_distance_at_" + std::to_string(t),
                   ContactTarget::Kind::kSpeedup, "capsule_query", "cgal_segment_distance", t, 0,
                   5.0});
    out.push_back({"segment_distance_vs_cgal_segment_distance_at_" + std::to_string(t),
                   ContactTarget::Kind::kSpeedup, "segment_distance", "cgal_segment_distance", t, 0,
                   0.0});
    out.push_back({"capsule_query_vs_fcl_capsule_distance_at_" + std::to_string(t),
                   ContactTarget::Kind::kSpeedup, "capsule_query", "fcl_capsule_distance", t, 0,
                   0.0});
    out.push_back({"capsule_query_parallel_vs_cgal_segment_distance_parallel_at_" +
                       std::to_string(t),
                   ContactTarget::Kind::kSpeedup, "capsule_query_parallel",
                   "cgal_segment_distance_parallel", t, 0, 0.0});
  }
  out.push_back({"capsule_query_growth_100000_to_1000000", ContactTarget::Kind::kGrowth,
                 "capsule_query", "", 100000, 1000000, 0.0});
  return out;
}

/// Value of a target, NaN when a case is missing.
double Value(RodReporter& r, const ContactTarget& t) {
  const CaseResult* a = r.Find(t.name, t.size);
  if (a == nullptr) return std::nan("");
  switch (t.kind) {
    case ContactTarget::Kind::kTickFraction:
      return a->median_ns / kTickNs;
    case ContactTarget::Kind::kGrowth: {
      const CaseResult* b = r.Find(t.name, t.size_b);
      return b == nullptr ? std::nan("") : b->median_ns / a->median_ns;
    }
    case ContactTarget::Kind::kSpeedup: {
      const CaseResult* p = r.Find(t.peer, t.size);
      return p == nullptr ? std::nan("") : p->median_ns / a->median_ns;
    }
  }
  return std::nan("");
}

bool Pass(const ContactTarget& t, double v) {
  if (!std::isfinite(v)) return false;
  return t.kind == ContactTarget::Kind::kSpeedup ? v >= t.threshold : v <= t.threshold;
}

nlohmann::json Num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

}  // namespace

void PrintContactJson(RodReporter& reporter, const std::vector<CaseInfo>& cases,
                      const std::vector<DistanceCheck>& checks, const MachineInfo& m,
                      std::ostream& out) {
  reporter.Finish();
  nlohmann::json j;
  j["machine"] = {{"cpu_count", m.cpu_count},   {"cpu_model", m.cpu_model},
                  {"mhz", Num(m.mhz)},          {"load_avg", m.load_avg},
                  {"date", m.date_utc},         {"compiler", m.compiler},
                  {"benchmark_flags", m.benchmark_flags},
                  {"time", "wall, median over repetitions"}};
  nlohmann::json list = nlohmann::json::array();
  for (const CaseInfo& c : cases) {
    const CaseResult* r = reporter.Find(c.name, c.nodes);
    nlohmann::json e = {{"name", c.name}, {"triangles", c.nodes}};
    e["median_ns"] = Num(r ? r->median_ns : std::nan(""));
    e["tick_fraction"] = Num(r ? r->median_ns / kTickNs : std::nan(""));
    e["min_ns"] = Num(r ? r->min_ns : std::nan(""));
    e["max_ns"] = Num(r ? r->max_ns : std::nan(""));
    e["repetitions"] = r ? r->samples_ns.size() : 0;
    e["allocs_per_iter"] = Num(r && r->allocs_per_iter >= 0.0 ? r->allocs_per_iter : std::nan(""));
    list.push_back(e);
  }
  j["cases"] = list;
  nlohmann::json cj = nlohmann::json::array();
  for (const DistanceCheck& c : checks) {
    cj.push_back({{"name", c.name}, {"triangles", c.triangles},
                  {"max_abs_difference_m", c.max_abs_difference_m}});
  }
  j["checks"] = cj;
  nlohmann::json rj = nlohmann::json::object();
  for (const ContactTarget& t : Targets(cases)) {
    const double v = Value(reporter, t);
    const char* kind = t.kind == ContactTarget::Kind::kSpeedup
                           ? "speedup"
                           : (t.kind == ContactTarget::Kind::kGrowth ? "growth" : "tick_fraction");
    rj[t.key] = {{"value", Num(v)},
                 {"kind", kind},
                 {"target", t.threshold > 0 ? nlohmann::json(t.threshold) : nlohmann::json()},
                 {"comparison", t.kind == ContactTarget::Kind::kSpeedup ? ">=" : "<="},
                 {"pass", t.threshold > 0 ? nlohmann::json(Pass(t, v)) : nlohmann::json()}};
  }
  j["ratios"] = rj;
  out << j.dump(1) << "\n";
}

void PrintContactTable(RodReporter& reporter, const std::vector<CaseInfo>& cases,
                       const std::vector<DistanceCheck>& checks, const MachineInfo& m,
                       std::ostream& out) {
  reporter.Finish();
  out << "pliant_bench contact: " << m.cpu_count << " CPUs (" << m.cpu_model << "), " << m.date_utc
      << "\nflags: " << m.benchmark_flags << "\nmedian wall time per call in microseconds\n\n";
  std::vector<std::string> names;
  std::set<int> size_set;
  for (const CaseInfo& c : cases) {
    if (std::find(names.begin(), names.end(), c.name) == names.end()) names.push_back(c.name);
    size_set.insert(c.nodes);
  }
  char buf[256];
  std::snprintf(buf, sizeof(buf), "%-26s", "median (us) / triangles");
  out << buf;
  for (const int t : size_set) {
    std::snprintf(buf, sizeof(buf), "%11d", t);
    out << buf;
  }
  out << "\n";
  for (const std::string& name : names) {
    std::snprintf(buf, sizeof(buf), "%-26s", name.c_str());
    out << buf;
    for (const int t : size_set) {
      const CaseResult* r = reporter.Find(name, t);
      if (r == nullptr) {
        std::snprintf(buf, sizeof(buf), "%11s", "n/a");
      } else {
        std::snprintf(buf, sizeof(buf), "%11.3g", r->median_ns / 1e3);
      }
      out << buf;
    }
    out << "\n";
  }
  out << "\nsetup checks (max |distance - Pliant's| over 64 queries, m)\n";
  for (const DistanceCheck& c : checks) {
    std::snprintf(buf, sizeof(buf), "  %-24s %9d  %.3g\n", c.name.c_str(), c.triangles,
                  c.max_abs_difference_m);
    out << buf;
  }
  out << "\nratios (same run, medians)\n";
  for (const ContactTarget& t : Targets(cases)) {
    const double v = Value(reporter, t);
    std::snprintf(buf, sizeof(buf), "  %-56s %9.3g", t.key.c_str(),
                  t.kind == ContactTarget::Kind::kTickFraction ? 100.0 * v : v);
    out << buf << (t.kind == ContactTarget::Kind::kTickFraction ? " %" : " x");
    if (t.threshold > 0) {
      const bool speed = t.kind == ContactTarget::Kind::kSpeedup;
      std::snprintf(buf, sizeof(buf), "  target %s %g%s  %s", speed ? ">=" : "<=",
                    t.kind == ContactTarget::Kind::kTickFraction ? 100.0 * t.threshold : t.threshold,
                    t.kind == ContactTarget::Kind::kTickFraction ? " %" : " x",
                    Pass(t, v) ? "PASS" : "MISS");
      out << buf;
    } else {
      out << "  (no target)";
    }
    out << "\n";
  }
}

}  // namespace pliant::bench
