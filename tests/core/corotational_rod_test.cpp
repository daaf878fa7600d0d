// Co-rotational rod (large deflection) against the linear model at small load, the exact
// elastica of a tip-loaded cantilever, the 45-degree bend cantilever (Bathe & Bolourchi 1979),
// an end moment rolling a beam into a half and a full circle, and stale-tangent reuse.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "pliant/core/block_tridiagonal.h"
#include "pliant/core/corotational_rod.h"
#include "pliant/core/rod_problem.h"
#include "pliant/core/rotation.h"
#include "test_tolerance.h"

namespace pliant::core {
namespace {

using test::Check;
using test::RelNear;
using test::Tolerance;
using test::VecNear;

constexpr double kPi = 3.14159265358979323846;

LoadDef TipLoad(int node, const Eigen::Vector3d& f, const Eigen::Vector3d& m) {
  LoadDef l;
  l.kind = LoadDef::Kind::kNode;
  l.node = node;
  l.force_n = f;
  l.moment_nm = m;
  return l;
}

// A straight unit cantilever along x: L = 1, EI = 1 about both axes, GJ = 1; EA = 1e6 (default)
// makes it practically inextensible (axial strain P / EA <= 1e-5 at the loads used) like the
// elastica. A pure end moment causes no axial force, so the rolled-up cases use EA = 1e4
// (a rod of radius 0.02 L), which keeps the tangent better conditioned.
RodProblem UnitCantilever(int elements, double area = 1e6) {
  RodProblem p;
  p.rod.shape.length_m = 1.0;
  p.rod.section.kind = SectionDef::Kind::kExplicit;
  p.rod.section.area_m2 = area;
  p.rod.section.iy_m4 = p.rod.section.iz_m4 = 1.0;
  p.rod.section.j_m4 = 2.0;
  p.rod.material.youngs_modulus_pa = 1.0;
  p.rod.material.shear_modulus_pa = 0.5;
  p.rod.elements = elements;
  p.model = RodModelKind::kCorotational;
  return p;
}

// ---- (a) small load ------------------------------------------------------------------------

TEST(CorotationalRod, SmallLoadMatchesLinear) {
  // Tip deflection 1e-3 L in one plane: the geometric nonlinearity changes the answer by
  // O((w/L)^2) = 1e-6 relative; kSmallLoadLinear = 1e-5. (At 1e-4 L the co-rotational solve
  // stops at its round-off floor, 2e-5 relative out of plane at 4 elements, and does not
  // converge at 10: reported, docs/ACCURACY.md.)
  for (int n : {1, 4, 10, 30}) {
    SCOPED_TRACE(n);
    RodProblem p;
    p.rod.shape.length_m = 0.03;
    p.rod.shape.direction = Eigen::Vector3d(1, 1, 0);
    p.rod.section.radius_base_m = 0.0005;
    p.rod.section.radius_tip_m = 0.0003;
    p.rod.material = StainlessSteelMaterial();
    p.rod.elements = n;
    p.rod.torsion = TorsionMode::kOn;
    const double ei = 200e9 * 0.25 * kPi * std::pow(0.0004, 4);
    const double f = 1e-3 * 3 * ei / (0.03 * 0.03);  // ~1e-3 L deflection
    // One bending plane (x-z of the rod) and no axial force: twist-bend or two-plane coupling
    // of finite rotations would differ from linear at O(theta) = 1e-3 relative, an axial force
    // at O(N L^2 / EI); in-plane bending alone differs at O((w/L)^2) = 1e-8.
    const Eigen::Vector3d axis = Eigen::Vector3d(1, 1, 0).normalized();
    p.loads = {TipLoad(n, {0, 0, -f}, axis.cross(Eigen::Vector3d::UnitZ()) * 0.2 * f * 0.03),
               TipLoad(std::max(1, n / 2), {0, 0, 0.5 * f}, {0, 0, 0})};
    p.handle.rotation = Eigen::AngleAxisd(0.5 * kPi, Eigen::Vector3d::UnitY()).toRotationMatrix();
    RodSolution lin, cor;
    ASSERT_TRUE(SolveRodProblem(p, &lin, nullptr).ok());
    p.model = RodModelKind::kCorotational;
    const Status st = SolveRodProblem(p, &cor, nullptr);
    ASSERT_TRUE(st.ok()) << st.message();
    // Transverse to the rod the difference is O((w/L)^2); along it the co-rotational tip moves
    // back by the arc-length shortening ~0.6 w^2 / L (first order in w/L relative to w), which
    // the linear model lacks: compare the transverse part, bound the axial one by w^2 / L.
    const Eigen::Vector3d a_world = p.handle.rotation * axis;
    const Eigen::Vector3d d_cor = cor.tip_displacement_m - cor.tip_displacement_m.dot(a_world) * a_world;
    const Eigen::Vector3d d_lin = lin.tip_displacement_m - lin.tip_displacement_m.dot(a_world) * a_world;
    const double w = lin.tip_displacement_m.norm();
    EXPECT_TRUE(VecNear(d_cor, d_lin, Tolerance(Check::kSmallLoadLinear), w));
    EXPECT_LE(std::abs(cor.tip_displacement_m.dot(a_world)), w * w / 0.03);
    EXPECT_GT(std::abs(cor.tip_displacement_m.dot(a_world)), 0.1 * w * w / 0.03);
    EXPECT_TRUE(VecNear(cor.reaction_force_n, lin.reaction_force_n, Tolerance(Check::kSmallLoadLinear),
                        lin.reaction_force_n.norm()));
    EXPECT_TRUE(VecNear(cor.reaction_moment_nm, lin.reaction_moment_nm,
                        Tolerance(Check::kSmallLoadLinear), lin.reaction_moment_nm.norm()));
    EXPECT_TRUE(RelNear(cor.tip_rotation_angle_rad, lin.tip_rotation_angle_rad,
                        Tolerance(Check::kSmallLoadLinear)));
  }
}

// ---- (b) elastica ---------------------------------------------------------------------------

// Exact elastica of a cantilever (length 1, EI 1) under a dead transverse tip load alpha = P L^2
// / EI: theta'' = -alpha cos theta, theta(0) = 0, theta'(1) = 0 (Bisshopp & Drucker 1945). With
// phi0 the tip angle, k^2 = (1 + sin phi0) / 2 and sin phi1 = 1 / (k sqrt 2):
//   sqrt(alpha) = K(k) - F(k, phi1)                         (solved for phi0 by bisection)
//   v / L = 1 - (2 / sqrt(alpha)) (E(k) - E(k, phi1))       (tip deflection along the load)
//   h / L = 1 - sqrt(2 sin(phi0) / alpha)                   (tip shortening along the rod)
struct Elastica {
  double v, h, phi0;
};
Elastica ExactElastica(double alpha) {
  auto gap = [&](double phi0) {
    const double k = std::sqrt(0.5 * (1 + std::sin(phi0)));
    const double phi1 = std::asin(1 / (k * std::sqrt(2.0)));
    return std::comp_ellint_1(k) - std::ellint_1(k, phi1) - std::sqrt(alpha);
  };
  double lo = 1e-12, hi = 0.5 * kPi - 1e-15;
  for (int i = 0; i < 200; ++i) {
    const double m = 0.5 * (lo + hi);
    (gap(m) > 0 ? hi : lo) = m;
  }
  Elastica e;
  e.phi0 = 0.5 * (lo + hi);
  const double k = std::sqrt(0.5 * (1 + std::sin(e.phi0)));
  const double phi1 = std::asin(1 / (k * std::sqrt(2.0)));
  e.v = 1 - 2 / std::sqrt(alpha) * (std::comp_ellint_2(k) - std::ellint_2(k, phi1));
  e.h = 1 - std::sqrt(2 * std::sin(e.phi0) / alpha);
  return e;
}

// The same by RK4 shooting on theta'(0) (20000 steps, error ~1e-15), an independent check.
Elastica ShootElastica(double alpha) {
  auto run = [&](double k0, Elastica* out) {
    const int n = 20000;
    const double h = 1.0 / n;
    double t = 0, w = k0, x = 0, z = 0;
    auto d = [&](double tt, double ww, double* dt, double* dw, double* dx, double* dz) {
      *dt = ww;
      *dw = -alpha * std::cos(tt);
      *dx = std::cos(tt);
      *dz = std::sin(tt);
    };
    for (int i = 0; i < n; ++i) {
      double a[4], b[4], c[4], e[4];
      d(t, w, &a[0], &b[0], &c[0], &e[0]);
      d(t + 0.5 * h * a[0], w + 0.5 * h * b[0], &a[1], &b[1], &c[1], &e[1]);
      d(t + 0.5 * h * a[1], w + 0.5 * h * b[1], &a[2], &b[2], &c[2], &e[2]);
      d(t + h * a[2], w + h * b[2], &a[3], &b[3], &c[3], &e[3]);
      t += h / 6 * (a[0] + 2 * a[1] + 2 * a[2] + a[3]);
      w += h / 6 * (b[0] + 2 * b[1] + 2 * b[2] + b[3]);
      x += h / 6 * (c[0] + 2 * c[1] + 2 * c[2] + c[3]);
      z += h / 6 * (e[0] + 2 * e[1] + 2 * e[2] + e[3]);
    }
    out->phi0 = t;
    out->v = z;
    out->h = 1 - x;
    return w;  // theta'(1), zero at the solution
  };
  double lo = 0, hi = alpha;  // theta'(0) = alpha x_tip in (0, alpha]
  Elastica e;
  for (int i = 0; i < 80; ++i) {
    const double m = 0.5 * (lo + hi);
    (run(m, &e) > 0 ? hi : lo) = m;
  }
  run(0.5 * (lo + hi), &e);
  return e;
}

TEST(CorotationalRod, ElasticaReferenceIsSelfConsistentAndMatchesMattiasson) {
  for (double alpha : {1.0, 2.0, 3.0, 5.0, 10.0}) {
    const Elastica a = ExactElastica(alpha), b = ShootElastica(alpha);
    EXPECT_NEAR(a.v, b.v, 1e-10) << alpha;
    EXPECT_NEAR(a.h, b.h, 1e-10) << alpha;
    EXPECT_NEAR(a.phi0, b.phi0, 1e-10) << alpha;
  }
  // Mattiasson (1981), Table 1, alpha = 1 (5 digits).
  const Elastica e = ExactElastica(1.0);
  EXPECT_NEAR(e.v, 0.30172, 5e-6);
  EXPECT_NEAR(e.h, 0.05643, 5e-6);
  EXPECT_NEAR(e.phi0, 0.46135, 5e-6);
}

TEST(CorotationalRod, TipLoadedCantileverMatchesElastica) {
  // Dead load P along -z; tip displacement (-h, 0, -v) L, tip rotation phi0 about +y.
  // Tolerance kPublished (0.5 %) relative to each exact value, at 8, 10 and 20 elements.
  if (test::PrintTables()) {
    std::printf("| alpha | elements | v/L exact | v error | h/L exact | h error | phi0 exact | phi0 error | iterations |\n");
  }
  for (double alpha : {1.0, 2.0, 3.0, 5.0, 10.0}) {
    const Elastica ref = ExactElastica(alpha);
    for (int n : {8, 10, 20}) {
      SCOPED_TRACE(testing::Message() << "alpha " << alpha << " elements " << n);
      RodProblem p = UnitCantilever(n);
      p.loads = {TipLoad(n, {0, 0, -alpha}, {0, 0, 0})};
      RodSolution s;
      const Status st = SolveRodProblem(p, &s, nullptr);
      ASSERT_TRUE(st.ok()) << st.message();
      const double v = -s.tip_displacement_m.z(), h = -s.tip_displacement_m.x();
      if (test::PrintTables()) {
        std::printf("| %g | %d | %.5f | %+.2e | %.5f | %+.2e | %.5f | %+.2e | %d |\n", alpha, n, ref.v,
                    (v - ref.v) / ref.v, ref.h, (h - ref.h) / ref.h, ref.phi0,
                    (s.tip_rotation_angle_rad - ref.phi0) / ref.phi0, s.iterations);
      }
      EXPECT_TRUE(RelNear(v, ref.v, Tolerance(Check::kPublished)));
      EXPECT_TRUE(RelNear(h, ref.h, Tolerance(Check::kPublished)));
      EXPECT_TRUE(RelNear(s.tip_rotation_angle_rad, ref.phi0, Tolerance(Check::kPublished)));
      EXPECT_LE(std::abs(s.tip_displacement_m.y()), 1e-9);  // stays in the x-z plane
      // Newton stops at its tolerance or at the round-off floor (measured 3e-11..2e-10).
      EXPECT_LE(s.residual, Tolerance(Check::kExtremeResidual));
      // The clamp holds the dead load: R = -P.
      EXPECT_TRUE(VecNear(s.reaction_force_n, Eigen::Vector3d(0, 0, alpha), 1e-8, alpha));
    }
  }
}

// ---- (c) 45-degree bend ---------------------------------------------------------------------

TEST(CorotationalRod, FortyFiveDegreeBendMatchesPublishedTipPositions) {
  // Bathe & Bolourchi (1979): arc of radius 100 over 45 degrees, 8 elements, A = 1,
  // Iy = Iz = 1/12, J = 1/6, E = 1e7, G = 5e6, dead tip load P out of plane. Published tip
  // positions (Simo & Vu-Quoc 1986; Cardona & Geradin 1988) have the clamp at the origin, the arc
  // starting along +y and curving toward +x (centre (100, 0, 0)), the load along +z; the
  // undeformed tip is (29.29, 70.71, 0). Tolerance: 0.5 % of the tip displacement magnitude.
  struct Published {
    double p;
    Eigen::Vector3d tip;
  };
  const Published cases[] = {{300, {22.33, 58.84, 40.08}}, {450, {18.62, 52.32, 48.39}},
                             {600, {15.79, 47.23, 53.37}}};
  for (const Published& c : cases) {
    SCOPED_TRACE(c.p);
    RodProblem p;
    p.rod.shape.kind = RestShapeDef::Kind::kArc;
    p.rod.shape.arc_radius_m = 100;
    p.rod.shape.arc_angle_rad = 0.25 * kPi;
    p.rod.shape.direction = Eigen::Vector3d(0, 1, 0);
    p.rod.shape.toward = Eigen::Vector3d(1, 0, 0);
    p.rod.section.kind = SectionDef::Kind::kExplicit;
    p.rod.section.area_m2 = 1;
    p.rod.section.iy_m4 = p.rod.section.iz_m4 = 1.0 / 12;
    p.rod.section.j_m4 = 1.0 / 6;
    p.rod.material.youngs_modulus_pa = 1e7;
    p.rod.material.shear_modulus_pa = 5e6;
    p.rod.elements = 8;
    p.model = RodModelKind::kCorotational;
    p.loads = {TipLoad(8, {0, 0, c.p}, {0, 0, 0})};
    RodSolution s;
    RodProblemReport rep;
    const Status st = SolveRodProblem(p, &s, &rep);
    ASSERT_TRUE(st.ok()) << st.message();
    ASSERT_TRUE(VecNear(rep.model.rest_position_m.back(),
                        Eigen::Vector3d(100 - 100 / std::sqrt(2.0), 100 / std::sqrt(2.0), 0), 1e-12, 100));
    const double disp = (c.tip - rep.model.rest_position_m.back()).norm();
    if (test::PrintTables()) {
      std::printf("| %g | (%.2f, %.2f, %.2f) | (%.2f, %.2f, %.2f) | %.2e | %d |\n", c.p, s.tip_position_m.x(),
                  s.tip_position_m.y(), s.tip_position_m.z(), c.tip.x(), c.tip.y(), c.tip.z(),
                  (s.tip_position_m - c.tip).norm() / disp, s.iterations);
    }
    EXPECT_TRUE(VecNear(s.tip_position_m, c.tip, Tolerance(Check::kPublished), disp));
  }
}

// ---- (d) end moment rolls the beam up -------------------------------------------------------

TEST(CorotationalRod, EndMomentRollsBeamIntoFullCircle) {
  // M = 2 pi EI / L: constant curvature 2 pi / L. Chord elements of a co-rotational model take
  // equal end rotations +-kappa l / 2 relative to their chord, so the nodes form a regular
  // polygon whose turning angles sum to exactly 2 pi: the tip closes onto the clamp to round-off
  // of the Newton tolerance (1e-11 backward error -> ~1e-9 L), and the tip triad has turned 2 pi.
  for (int n : {8, 10, 20, 50}) {
    SCOPED_TRACE(n);
    RodProblem p = UnitCantilever(n, 1e4);
    p.corotational.load_steps = 20;
    p.loads = {TipLoad(n, {0, 0, 0}, {0, 0, 2 * kPi})};
    RodSolution s;
    const Status st = SolveRodProblem(p, &s, nullptr);
    ASSERT_TRUE(st.ok()) << st.message();
    EXPECT_LE(s.tip_position_m.norm(), 1e-9);
    EXPECT_NEAR(s.tip_rotation_angle_rad, 2 * kPi, 1e-9);
    EXPECT_LE(s.residual, Tolerance(Check::kExtremeResidual));
    if (test::PrintTables()) {
      std::printf("| full circle | %d | |tip|/L %.2e | angle - 2pi %.2e | iterations %d | steps %d |\n", n,
                  s.tip_position_m.norm(), s.tip_rotation_angle_rad - 2 * kPi, s.iterations, s.load_steps);
    }
  }
}

TEST(CorotationalRod, EndMomentRollsBeamIntoHalfCircle) {
  // M = pi EI / L: the continuum tip is at (0, 2L/pi, 0). The n-gon inscribed as above has edge
  // l = L/n and turning kappa l, so its tip is at distance l / sin(kappa l / 2) from the clamp,
  // exactly: checked tightly (1e-9); the continuum value to kPublished for n >= 10
  // ((pi/2n) / sin(pi/2n) - 1 = 0.10 % at n = 20, 0.41 % at n = 10).
  for (int n : {10, 20, 50}) {
    SCOPED_TRACE(n);
    RodProblem p = UnitCantilever(n, 1e4);
    p.loads = {TipLoad(n, {0, 0, 0}, {0, 0, kPi})};
    RodSolution s;
    const Status st = SolveRodProblem(p, &s, nullptr);
    ASSERT_TRUE(st.ok()) << st.message();
    const double l = 1.0 / n, polygon = l / std::sin(0.5 * kPi * l);
    EXPECT_TRUE(VecNear(s.tip_position_m, Eigen::Vector3d(0, polygon, 0), 1e-9, 1.0));
    EXPECT_TRUE(VecNear(s.tip_position_m, Eigen::Vector3d(0, 2 / kPi, 0), Tolerance(Check::kPublished),
                        2 / kPi));
    EXPECT_NEAR(s.tip_rotation_angle_rad, kPi, 1e-9);
    // The clamp holds the moment: R_m = -M, no force.
    EXPECT_TRUE(VecNear(s.reaction_moment_nm, Eigen::Vector3d(0, 0, -kPi), 1e-8, kPi));
    EXPECT_LE(s.reaction_force_n.norm(), 1e-8);
  }
}

// ---- (e) stale tangent ----------------------------------------------------------------------

TEST(CorotationalRod, StaleTangentConvergesToSameAnswerWithMoreIterations) {
  // Modified Newton (re-factor every k iterations) converges to the same equilibrium; being
  // linearly convergent it needs more iterations than full Newton.
  RodProblem p = UnitCantilever(10);
  p.loads = {TipLoad(10, {0, 0.5, -3.0}, {0.1, 0, 0})};
  RodSolution ref;
  p.corotational.tangent_reuse = 1;
  ASSERT_TRUE(SolveRodProblem(p, &ref, nullptr).ok());
  for (int k : {2, 5}) {
    SCOPED_TRACE(k);
    p.corotational.tangent_reuse = k;
    RodSolution s;
    const Status st = SolveRodProblem(p, &s, nullptr);
    ASSERT_TRUE(st.ok()) << st.message();
    for (size_t i = 0; i < s.node_position_m.size(); ++i) {
      EXPECT_TRUE(VecNear(s.node_position_m[i], ref.node_position_m[i], Tolerance(Check::kConvergedAgreement),
                          ref.tip_displacement_m.norm()));
    }
    EXPECT_GT(s.iterations, ref.iterations);
    EXPECT_LT(s.factorizations, s.iterations);
    if (test::PrintTables()) {
      std::printf("| converged, k = %d | iterations %d (k=1: %d) | factorizations %d (k=1: %d) |\n", k,
                  s.iterations, ref.iterations, s.factorizations, ref.factorizations);
    }
  }
}

TEST(CorotationalRod, StaleTangentTrackingErrorGrowsWithReuse) {
  // Quasi-static tracking as in the tick: the load ramps linearly to full over T ticks, one
  // Newton iteration per tick, the tangent re-factored every k ticks. Error at the end of the
  // ramp against the converged solution (tip position / tip displacement, reaction force).
  // Only a robust invariant is asserted (k = 1 no worse than k = 20, everything finite); the
  // numbers go to docs/ACCURACY.md.
  RodProblem p = UnitCantilever(10);
  p.loads = {TipLoad(10, {0, 0, -3.0}, {0, 0, 0})};
  RodSolution ref;
  ASSERT_TRUE(SolveRodProblem(p, &ref, nullptr).ok());
  RodModel m;
  RodDef def = p.rod;
  def.torsion = TorsionMode::kOn;
  ASSERT_TRUE(CompileRod(def, &m).ok());
  CorotationalRod rod;
  ASSERT_TRUE(CorotationalRod::Create(m, &rod).ok());
  const int ticks = 200;
  std::vector<double> tip_err, force_err;
  std::vector<int> failed_at;
  const std::vector<int> ks = {1, 2, 5, 10, 20};
  const double inf = std::numeric_limits<double>::infinity();
  for (int k : ks) {
    CorotationalState state = rod.MakeState();
    int failed = 0;
    for (int t = 1; t <= ticks && failed == 0; ++t) {
      const IterationReport r = rod.Iterate(p.loads, static_cast<double>(t) / ticks, (t - 1) % k == 0, &state);
      if (!r.ok) failed = t;  // the stale iteration diverged: recorded as an infinite error
    }
    failed_at.push_back(failed);
    if (failed) {
      tip_err.push_back(inf);
      force_err.push_back(inf);
      continue;
    }
    rod.Evaluate(p.loads, 1.0, false, &state);  // internal forces (reaction) of the final state
    RodSolution s;
    s.Resize(m.num_nodes);
    rod.Fill(state, Pose(), &s);
    tip_err.push_back((s.tip_position_m - ref.tip_position_m).norm() / ref.tip_displacement_m.norm());
    force_err.push_back((s.reaction_force_n - ref.reaction_force_n).norm() / ref.reaction_force_n.norm());
  }
  if (test::PrintTables()) {
    std::printf("tracking: alpha 3, 10 elements, ramp over %d ticks, one iteration per tick\n", ticks);
    std::printf("| k | tip error | reaction force error |\n");
    for (size_t i = 0; i < ks.size(); ++i) {
      std::printf("| %d | %.3e | %.3e | %s |\n", ks[i], tip_err[i], force_err[i],
                  failed_at[i] ? ("diverged at tick " + std::to_string(failed_at[i])).c_str() : "");
    }
  }
  // Full Newton must track; a diverged stale run counts as an infinite error (reported, and
  // documented in docs/ACCURACY.md, not hidden).
  ASSERT_EQ(failed_at.front(), 0);
  EXPECT_TRUE(std::isfinite(tip_err.front()) && std::isfinite(force_err.front()));
  EXPECT_LE(tip_err.front(), tip_err.back());
  EXPECT_LE(force_err.front(), force_err.back());
  EXPECT_LT(tip_err.front(), 1e-2);  // full Newton tracks a slow ramp closely
}

TEST(CorotationalRod, TangentFromTheKeptKinematicsIsTheEvaluatedTangentToTheBit) {
  // AssembleTangent after a force-only Evaluate must give the tangent Evaluate(tangent) gives at
  // the same shape, to the bit (the contact tick's lazy tangent relies on it: same answer,
  // whether the forces were evaluated once or twice). A bent, twisted, stretched 12-element rod
  // far from rest, so every term of the element tangent is non-zero.
  RodProblem p = UnitCantilever(12, 1e4);
  RodModel model;
  ASSERT_TRUE(CompileRodProblem(p, &model).ok());
  CorotationalRod rod;
  ASSERT_TRUE(CorotationalRod::Create(model, &rod).ok());
  CorotationalState s = rod.MakeState();
  for (int i = 1; i < model.num_nodes; ++i) {
    const double a = static_cast<double>(i) / (model.num_nodes - 1);
    s.displacement_m[i] = Eigen::Vector3d(-0.2 * a * a + 1e-3 * a, 0.5 * a * a, 0.1 * std::sin(3.0 * a));
    s.position_m[i] = model.rest_position_m[i] + s.displacement_m[i];
    s.rotation[i] = QuaternionFromRotationVector(Eigen::Vector3d(0.3 * a, -0.4 * a, 0.9 * a * a));
  }
  const std::vector<LoadDef> no_loads;
  const double rho_full = rod.Evaluate(no_loads, 1.0, true, &s);
  const BlockTridiagonal<6> full = s.tangent;
  const Eigen::VectorXd residual_full = s.residual;
  s.tangent.SetZero();
  const double rho_forces = rod.Evaluate(no_loads, 1.0, false, &s);
  // A force-only evaluation leaves the tangent alone.
  for (int b = 0; b < s.tangent.num_blocks(); ++b) EXPECT_TRUE(s.tangent.diag(b).isZero(0.0));
  rod.AssembleTangent(&s);
  EXPECT_EQ(rho_forces, rho_full);
  EXPECT_TRUE(s.residual == residual_full);
  double largest = 0.0;
  for (int b = 0; b < full.num_blocks(); ++b) {
    EXPECT_TRUE(s.tangent.diag(b) == full.diag(b)) << "diagonal block " << b;
    largest = std::max(largest, full.diag(b).cwiseAbs().maxCoeff());
    if (b + 1 < full.num_blocks()) {
      EXPECT_TRUE(s.tangent.lower(b) == full.lower(b)) << "lower block " << b;
      EXPECT_TRUE(s.tangent.upper(b) == full.upper(b)) << "upper block " << b;
    }
  }
  EXPECT_GT(largest, 0.0);
  // The shape is far from rest: its tangent is not the rest stiffness (the geometric terms and
  // rotated frames are in it), so the comparison above covers them.
  CorotationalState rest = rod.MakeState();
  rod.Evaluate(no_loads, 1.0, true, &rest);
  double change = 0.0;
  for (int b = 0; b < full.num_blocks(); ++b) {
    change = std::max(change, (full.diag(b) - rest.tangent.diag(b)).cwiseAbs().maxCoeff());
  }
  EXPECT_GT(change, 1e-2 * largest);
}

}  // namespace
}  // namespace pliant::core
