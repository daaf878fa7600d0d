// Instrument presets: each compiles, its dimensions are the stated ones, and its tip stiffness
// matches a closed form computed here from the stated numbers (not from the preset's fields), so a
// typo in a modulus, a radius or a length fails a test.

#include "pliant/core/instrument_preset.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "pliant/core/rod_collision.h"
#include "pliant/core/rod_problem.h"

namespace pliant::core {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kMm = 1e-3;
// The stated materials (instrument_preset.cpp's sources), written out again on purpose.
constexpr double kStainlessE = 200e9;
constexpr double kStainlessNu = 0.30;
constexpr double kNiTiE = 75e9;

bool PrintTables() {
  const char* v = std::getenv("PLIANT_PRINT_TABLES");
  return v != nullptr && v[0] == '1';
}

InstrumentPreset Preset(const std::string& name) {
  InstrumentPreset p;
  const Status s = FindInstrumentPreset(name, &p);
  EXPECT_TRUE(s.ok()) << s.message();
  return p;
}

// Tip compliance (m/N) along `direction` of `rod` refined to `elements`, linear model, from a
// 10 mN tip force.
double FemTipCompliance(RodDef rod, int elements, const Eigen::Vector3d& direction) {
  RodProblem problem;
  problem.rod = std::move(rod);
  problem.rod.elements = elements;
  problem.rod.torsion = TorsionMode::kOn;
  LoadDef load;
  load.kind = LoadDef::Kind::kNode;
  load.node = elements;
  const double force = 0.01;
  load.force_n = force * direction;
  problem.loads.push_back(load);
  RodSolution solution;
  RodProblemReport report;
  const Status s = SolveRodProblem(problem, &solution, &report);
  EXPECT_TRUE(s.ok()) << s.message();
  if (!s.ok()) return 0.0;
  const Eigen::Vector3d d =
      solution.node_position_m.back() - report.model.rest_position_m.back();
  return d.dot(direction) / force;
}

// Euler-Bernoulli tip compliance of a straight cantilever of length L whose radius tapers
// linearly from rb (clamp) to rt (tip) under a transverse tip force: by the unit-load method
// delta / P = int_0^L (L - s)^2 / (E I(s)) ds with I = pi r^4 / 4. With u = r(s), k = (rt - rb)/L:
// (4 / (pi E k^3)) [F(rt) - F(rb)], F(u) = -rt^2 / (3 u^3) + rt / u^2 - 1 / u; uniform: L^3/(3EI).
double TaperedCantileverCompliance(double length, double rb, double rt, double e) {
  if (std::abs(rb - rt) < 1e-15) return std::pow(length, 3) / (3.0 * e * 0.25 * kPi * std::pow(rb, 4));
  const double k = (rt - rb) / length;
  auto f = [rt](double u) { return -rt * rt / (3.0 * u * u * u) + rt / (u * u) - 1.0 / u; };
  return 4.0 / (kPi * e * k * k * k) * (f(rt) - f(rb));
}

// Castigliano tip compliance of a polyline rod (circular section tapering linearly in arc length
// from rb to rt) under a tip force along `dir`: c = int |M_b|^2/(EI) + T^2/(GJ) + N^2/(EA) ds
// for a unit force, with M(s) = (x_tip - x(s)) x dir, T = M.t, M_b = M - T t, N = dir.t. Composite
// Simpson with 400 panels per segment (the integrand is smooth within a segment).
double PolylineCompliance(const std::vector<Eigen::Vector3d>& p, double rb, double rt, double e,
                          double nu, const Eigen::Vector3d& dir) {
  const double g = e / (2.0 * (1.0 + nu));
  double total = 0.0;
  for (size_t k = 0; k + 1 < p.size(); ++k) total += (p[k + 1] - p[k]).norm();
  const Eigen::Vector3d tip = p.back();
  double s0 = 0.0;
  double c = 0.0;
  for (size_t k = 0; k + 1 < p.size(); ++k) {
    const double len = (p[k + 1] - p[k]).norm();
    const Eigen::Vector3d t = (p[k + 1] - p[k]) / len;
    auto integrand = [&](double a) {  // a in [0, len]
      const Eigen::Vector3d x = p[k] + a * t;
      const double r = rb + (rt - rb) * (s0 + a) / total;
      const double i = 0.25 * kPi * std::pow(r, 4);
      const Eigen::Vector3d m = (tip - x).cross(dir);
      const double torque = m.dot(t);
      const Eigen::Vector3d mb = m - torque * t;
      const double n = dir.dot(t);
      return mb.squaredNorm() / (e * i) + torque * torque / (g * 2.0 * i) +
             n * n / (e * kPi * r * r);
    };
    const int panels = 400;
    const double h = len / panels;
    double sum = integrand(0.0) + integrand(len);
    for (int j = 1; j < panels; ++j) sum += (j % 2 ? 4.0 : 2.0) * integrand(j * h);
    c += sum * h / 3.0;
    s0 += len;
  }
  return c;
}

TEST(InstrumentPreset, NamesAreSortedAndEveryOneCompiles) {
  const std::vector<std::string> names = InstrumentPresetNames();
  ASSERT_EQ(names.size(), 4u);
  EXPECT_TRUE(std::is_sorted(names.begin(), names.end()));
  for (const std::string& name : names) {
    InstrumentPreset p = Preset(name);
    EXPECT_EQ(p.name, name);
    EXPECT_FALSE(p.description.empty());
    RodModel model;
    const Status s = CompileRod(p.rod, &model);
    EXPECT_TRUE(s.ok()) << name << ": " << s.message();
    // The working end points along -z of the handle frame: the tip is below the clamp.
    EXPECT_LT(model.rest_position_m.back().z(), -10.0 * kMm) << name;
  }
}

TEST(InstrumentPreset, UnknownNameErrorListsTheKnownOnes) {
  InstrumentPreset p;
  const Status s = FindInstrumentPreset("curette", &p);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("\"curette\""), std::string::npos) << s.message();
  for (const std::string& name : InstrumentPresetNames()) {
    EXPECT_NE(s.message().find("\"" + name + "\""), std::string::npos) << s.message();
  }
}

// Compiled length and the capsule radii at the clamp and the tip (node radii of MakeRodCapsules,
// exact for a linear taper).
struct Dimensions {
  double length = 0.0;
  double base_radius = 0.0;
  double tip_radius = 0.0;
};
Dimensions Measure(const RodDef& rod) {
  RodModel model;
  EXPECT_TRUE(CompileRod(rod, &model).ok());
  const RodCapsules capsules = MakeRodCapsules(model);
  return {model.length_m, capsules.radius_a_m.front(), capsules.radius_b_m.back()};
}

// Radii and lengths are exact decimal numbers stored as doubles: 1e-12 relative covers the
// arithmetic of compiling them (a few operations of relative error eps each).
constexpr double kExactDimension = 1e-12;

TEST(InstrumentPreset, PeriodontalProbeHasAHalfMillimetreBallTip) {
  const Dimensions d = Measure(Preset("periodontal_probe").rod);
  EXPECT_NEAR(d.length, 20.0 * kMm, kExactDimension * 20 * kMm);
  EXPECT_NEAR(d.base_radius, 0.5 * kMm, kExactDimension * kMm);
  // The end cap of the tip capsule is the ball: radius 0.25 mm = a 0.5 mm ball.
  EXPECT_NEAR(d.tip_radius, 0.25 * kMm, kExactDimension * kMm);
}

TEST(InstrumentPreset, NiTiFileIsIso25Taper02) {
  const InstrumentPreset p = Preset("niti_file_25_02");
  const Dimensions d = Measure(p.rod);
  EXPECT_NEAR(d.length, 25.0 * kMm, kExactDimension * 25 * kMm);
  EXPECT_NEAR(2.0 * d.tip_radius, 0.25 * kMm, kExactDimension * kMm);  // ISO size 25: D0
  // Diameter taper 0.02 mm per mm: D16 = 0.57 mm at the end of the 16 mm flutes.
  const double taper = 2.0 * (d.base_radius - d.tip_radius) / d.length;
  EXPECT_NEAR(taper, 0.02, 1e-12);
  EXPECT_NEAR(2.0 * d.tip_radius + 16.0 * kMm * taper, 0.57 * kMm, kExactDimension * kMm);
  EXPECT_DOUBLE_EQ(p.rod.material.youngs_modulus_pa, kNiTiE);
}

TEST(InstrumentPreset, SurgicalProbeIsA035InchWire) {
  const Dimensions d = Measure(Preset("surgical_probe").rod);
  EXPECT_NEAR(d.length, 60.0 * kMm, kExactDimension * 60 * kMm);
  EXPECT_NEAR(2.0 * d.tip_radius, 0.889 * kMm, 1e-9);  // 0.035 in = 0.889 mm
  EXPECT_NEAR(d.base_radius, d.tip_radius, kExactDimension * kMm);
}

TEST(InstrumentPreset, DentalExplorerHookGeometry) {
  const InstrumentPreset p = Preset("dental_explorer");
  const Dimensions d = Measure(p.rod);
  // 14 mm shank, 6 chords of 15 deg and 8 chords of 15 deg on 3 mm radius, 2 mm point.
  const double chord = 2.0 * 3.0 * kMm * std::sin(7.5 * kPi / 180.0);
  EXPECT_NEAR(d.length, 14.0 * kMm + 14 * chord + 2.0 * kMm, 1e-12);
  EXPECT_NEAR(d.base_radius, 0.6 * kMm, kExactDimension * kMm);
  EXPECT_NEAR(d.tip_radius, 0.1 * kMm, kExactDimension * kMm);
  // Point of the hook: the second bend ends at (3 + 3 sin 120, 0, -17 - 3 (1 - cos 120)) mm,
  // then 2 mm along (-sin 30, 0, -cos 30).
  const Eigen::Vector3d end2(3.0 + 3.0 * std::sin(2 * kPi / 3), 0.0,
                             -17.0 - 3.0 * (1.0 - std::cos(2 * kPi / 3)));
  const Eigen::Vector3d tip = (end2 + 2.0 * Eigen::Vector3d(-0.5, 0, -std::sqrt(0.75))) * kMm;
  EXPECT_LT((p.rod.shape.points_m.back() - tip).norm(), 1e-15);
  EXPECT_DOUBLE_EQ(p.rod.material.youngs_modulus_pa, kStainlessE);
}

// Transverse tip stiffness against the closed forms. Straight uniform rods: the linear
// Euler-Bernoulli element is exact for a tip load (cubic field), so only round-off remains
// (1e-9: condition ~1e7-1e9 times eps). Tapered rods: each element takes the section at its
// mid-length, a midpoint rule of the unit-load integral with O(h^2) error; at 200 elements it is
// measured at 1.5e-5 (probe) and 2.8e-5 (file) relative, so 1e-4 holds with margin while a 1 %
// typo in a modulus or a 0.3 % typo in a radius (stiffness ~ r^4) still fails.
TEST(InstrumentPreset, StraightPresetTipStiffnessMatchesClosedForm) {
  struct Case {
    const char* name;
    double length, rb, rt, e;
    double tolerance;
  };
  const double wire = 0.5 * 0.889 * kMm;
  const Case cases[] = {
      {"periodontal_probe", 20 * kMm, 0.5 * kMm, 0.25 * kMm, kStainlessE, 1e-4},
      {"niti_file_25_02", 25 * kMm, 0.375 * kMm, 0.125 * kMm, kNiTiE, 1e-4},
      {"surgical_probe", 60 * kMm, wire, wire, kNiTiE, 1e-4},
  };
  for (const Case& c : cases) {
    const InstrumentPreset p = Preset(c.name);
    const double expected = TaperedCantileverCompliance(c.length, c.rb, c.rt, c.e);
    const int elements = c.rb == c.rt ? p.rod.elements : 200;
    const double fem = FemTipCompliance(p.rod, elements, Eigen::Vector3d::UnitX());
    if (PrintTables()) {
      std::printf("%-18s tip stiffness %.6g N/m (closed form %.6g), relative error %.2e\n", c.name,
                  1.0 / fem, 1.0 / expected, fem / expected - 1.0);
    }
    EXPECT_NEAR(fem / expected, 1.0, c.rb == c.rt ? 1e-9 : c.tolerance)
        << c.name << ": stiffness " << 1.0 / fem << " N/m, closed form " << 1.0 / expected;
  }
}

// The hooked explorer against Castigliano's theorem (bending, torsion and axial energy, the
// theory of the element) along the same polyline: in the hook's plane (x) and out of it (y),
// the latter loading the hook in torsion. Same midpoint-section error as above: measured 1.4e-4
// (x) and 1.2e-4 (y) at 10 elements per segment, so 1e-3, still below a 1 % modulus typo.
TEST(InstrumentPreset, DentalExplorerTipStiffnessMatchesCastigliano) {
  const InstrumentPreset p = Preset("dental_explorer");
  const std::vector<Eigen::Vector3d>& pts = p.rod.shape.points_m;
  const int elements = 10 * static_cast<int>(pts.size() - 1);
  const Eigen::Vector3d directions[] = {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY()};
  for (const Eigen::Vector3d& dir : directions) {
    const double expected =
        PolylineCompliance(pts, 0.6 * kMm, 0.1 * kMm, kStainlessE, kStainlessNu, dir);
    const double fem = FemTipCompliance(p.rod, elements, dir);
    if (PrintTables()) {
      std::printf("dental_explorer    tip stiffness along (%g %g %g) %.6g N/m (Castigliano %.6g), "
                  "relative error %.2e\n",
                  dir.x(), dir.y(), dir.z(), 1.0 / fem, 1.0 / expected, fem / expected - 1.0);
    }
    EXPECT_NEAR(fem / expected, 1.0, 1e-3)
        << "direction " << dir.transpose() << ": stiffness " << 1.0 / fem
        << " N/m, Castigliano " << 1.0 / expected;
  }
}

}  // namespace
}  // namespace pliant::core
