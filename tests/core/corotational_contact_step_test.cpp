// The co-rotational contact tick (CorotationalContactStep): against the linear tick at small
// deflection, force and moment balance and the static solution at large deflection, the stiffness
// ratio sweep against the series spring, the Newton / re-factor budget against a converged run,
// zero allocations, bit-identical repeats, bad input, and collision every k ticks.

#include "pliant/core/corotational_contact_step.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>
#include <vector>

#include "allocation_count.h"
#include "pliant/core/rod_contact_step.h"
#include "procedural_meshes.h"
#include "test_tolerance.h"

namespace pliant::core {
namespace {

constexpr double kRadius = 0.25e-3;  // dental explorer wire (m)
constexpr double kLength = 20e-3;    // free length (m)
constexpr double kDt = 1e-3;         // 1 kHz
constexpr double kPi = 3.14159265358979323846;

using test::TablePrinter;

RodModel StraightRod(int elements) {
  RodDef def;
  def.shape.kind = RestShapeDef::Kind::kStraight;
  def.shape.length_m = kLength;
  def.section.radius_base_m = def.section.radius_tip_m = kRadius;
  def.material = StainlessSteelMaterial();
  def.elements = elements;
  def.torsion = TorsionMode::kOn;
  RodModel m;
  EXPECT_TRUE(CompileRod(def, &m).ok());
  return m;
}

Pose HandleAt(const Eigen::Vector3d& position, const Eigen::Matrix3d& rotation) {
  Pose p;
  p.position_m = position;
  p.rotation = rotation;
  return p;
}

// Rotation that tilts the rod (along handle x) down by `deg` degrees: the tip goes to -z.
Eigen::Matrix3d TiltDown(double deg) {
  return Eigen::AngleAxisd(deg * kPi / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
}

/// A co-rotational rod against one flat grid (z = 0 in its frame, normals +z), kept alive together.
struct Scene {
  RodModel model;
  CorotationalRod rod;
  CollisionBody body;
  CollisionObject object;
  CorotationalContactStep step;
  RodContactStepOutput out;
};

// A 40 x 40 mm grid of 1 mm squares whose corner is at `corner` (world).
// (Or `mesh`, placed at `corner`, instead of the grid.)
void MakeScene(const Eigen::Vector3d& corner, const ContactMaterial& material,
               const CorotationalContactStepDef& def, Scene* s,
               TriangleMesh mesh = test::FlatGrid(40, 1e-3)) {
  s->model = StraightRod(10);
  ASSERT_TRUE(CorotationalRod::Create(s->model, &s->rod).ok());
  ASSERT_TRUE(MakeCollisionBody(std::move(mesh), true, &s->body).ok());
  s->object.body = &s->body;
  s->object.pose.position_m = corner;
  s->object.material = material;
  const Status st = CorotationalContactStep::Create(s->rod, {s->object}, def, &s->step);
  ASSERT_TRUE(st.ok()) << st.message();
  s->out = s->step.MakeOutput();
}

CorotationalContactStepDef RawDef(int iterations = 2, int refactor_every = 1) {
  CorotationalContactStepDef def;
  def.filter.kind = ForceFilterKind::kNone;
  def.newton_iterations = iterations;
  def.refactor_every = refactor_every;
  return def;
}

// Corner of the grid so that it lies under the tip of a rod at `handle`, `delta` above the
// unloaded tip's lowest point (so the unloaded tip penetrates by delta).
Eigen::Vector3d GridUnderTip(const Pose& handle, double delta) {
  const Eigen::Vector3d tip = handle.position_m + handle.rotation * Eigen::Vector3d(kLength, 0, 0);
  return Eigen::Vector3d(tip.x() - 20e-3, tip.y() - 20e-3, tip.z() - kRadius + delta);
}

// FEM tip compliance of the linear rod along world z at `handle` (m/N): the series-spring partner.
double LinearTipCompliance(const RodModel& model, const Pose& handle) {
  LinearRod rod;
  EXPECT_TRUE(LinearRod::Create(model, LinearSolverKind::kBlockCholesky, &rod).ok());
  LinearRodWorkspace ws = rod.MakeWorkspace();
  RodSolution sol;
  sol.Resize(model.num_nodes);
  NodalLoads unit;
  unit.Resize(model.num_nodes);
  unit.force_n.back() = Eigen::Vector3d::UnitZ();
  rod.Solve(handle, unit, &ws, &sol, LinearSolveOptions{});
  return sol.tip_displacement_m.z();
}

// ---- 1. small deflection: the linear tick ----------------------------------------------------

// The tip of a rod tilted 5 degrees down pressed delta into a plane (K = 2000 N/m, about 9 k_rod),
// both models stepped 30 ticks at the same pose. Their handle forces differ only by the geometric
// nonlinearity, which is first order here: the tip's slope turns by theta_tip ~ 1.5 w / L under
// the load, which changes the tip's compliance along the plane normal by ~2 tan(5 deg) theta_tip
// relative (the compliance along a direction at angle phi to the rod's normal goes as cos^2
// phi). So the difference must be below 4 tan(5 deg) theta_tip and shrink in proportion to delta.
TEST(CorotationalContactStep, SmallDeflectionMatchesLinearStep) {
  const Pose handle = HandleAt(Eigen::Vector3d::Zero(), TiltDown(5.0));
  ContactMaterial material;
  material.stiffness_n_per_m = 2000.0;
  TablePrinter table("delta (m)  linear (N)  co-rotational (N)  rel. diff  bound  tip rot (rad)");
  double last_diff = 0.0;
  for (const double delta : {20e-6, 5e-6}) {
    SCOPED_TRACE(delta);
    const Eigen::Vector3d corner = GridUnderTip(handle, delta);
    // Linear.
    const RodModel model = StraightRod(10);
    LinearRod linear;
    ASSERT_TRUE(LinearRod::Create(model, LinearSolverKind::kBlockCholesky, &linear).ok());
    CollisionBody body;
    ASSERT_TRUE(MakeCollisionBody(test::FlatGrid(40, 1e-3), true, &body).ok());
    CollisionObject object;
    object.body = &body;
    object.pose.position_m = corner;
    object.material = material;
    RodContactStepDef ldef;
    ldef.filter.kind = ForceFilterKind::kNone;
    RodContactStep lstep;
    ASSERT_TRUE(RodContactStep::Create(linear, {object}, ldef, &lstep).ok());
    RodContactStepOutput lout = lstep.MakeOutput();
    NodalLoads no_loads;
    no_loads.Resize(model.num_nodes);
    for (int tick = 0; tick < 30; ++tick) lstep.Step(handle, no_loads, kDt, &lout);
    // Co-rotational.
    Scene s;
    MakeScene(corner, material, RawDef(), &s);
    for (int tick = 0; tick < 30; ++tick) s.step.Step(handle, kDt, &s.out);
    ASSERT_TRUE(s.out.solve.converged);
    const double fl = lout.handle_force_n.norm(), fc = s.out.handle_force_n.norm();
    ASSERT_GT(fl, 0.0);
    const double diff = std::abs(fc - fl) / fl;
    const double theta = s.out.solve.rod.tip_rotation_angle_rad;
    const double bound = 4.0 * std::tan(5.0 * kPi / 180.0) * theta;
    EXPECT_LT(diff, bound);
    // The force direction: the plane's normal in both (frictionless; the plane pushes the rod,
    // and it the handle, up).
    EXPECT_NEAR(s.out.handle_force_n.normalized().z(), 1.0, 1e-12);
    table.Row("%9.1e  %10.4e  %17.4e  %9.2e  %5.1e  %9.2e", delta, fl, fc, diff, bound, theta);
    // A quarter of the penetration: the difference, first order in the deflection, is about a
    // quarter (the range allows the second-order part and round-off).
    if (last_diff > 0.0) {
      EXPECT_GT(diff, 0.15 * last_diff);
      EXPECT_LT(diff, 0.35 * last_diff);
    }
    last_diff = diff;
  }
}

// ---- 2. large deflection: balance and the static solution --------------------------------------

// A rod tilted 45 degrees down is pushed 6 mm into a frictionless plane (K = 2000 N/m) over 150
// ticks and held for 60: the tip slides out and bends up by more than 30 degrees. At the held pose
// the step must have found equilibrium: the force residual at its round-off floor, the handle
// force equal to the sum of contact forces on the rod and the handle moment to their moment about
// the clamp (both to the residual: the nodal contact loads carry exactly the contact's
// force and moment, corotational_contact_step.cpp), and the shape that of an independent static
// solve (CorotationalRod::Solve, load stepping) under the contact forces as dead loads.
TEST(CorotationalContactStep, LargeDeflectionBalancesContactsAndMatchesStaticSolve) {
  const Eigen::Matrix3d rotation = TiltDown(45.0);
  const Pose start = HandleAt(Eigen::Vector3d::Zero(), rotation);
  ContactMaterial material;
  material.stiffness_n_per_m = 2000.0;
  Scene s;
  MakeScene(GridUnderTip(start, 0.0), material, RawDef(4), &s);
  const double depth = 8e-3;
  const int ramp = 150, hold = 60;
  Pose handle = start;
  long steps = 0;
  for (int tick = 0; tick < ramp + hold; ++tick) {
    handle.position_m = Eigen::Vector3d(0, 0, -depth * std::min(1.0, (tick + 1.0) / ramp));
    s.step.Step(handle, kDt, &s.out);
    ASSERT_EQ(s.out.solve.flags, 0u) << "tick " << tick;
    steps += s.out.solve.rod.iterations;
  }
  // Chord steps (kChordContraction): during the ramp a tick's first Newton step cuts the residual
  // well and the next step reuses its factor, so there are fewer factorisations than steps (counted
  // here: 300 for 485 steps; with kChordContraction 0, 452 for 452). The checks below find the
  // same equilibrium (the static solve's tip within 2e-11 m, against 5e-17 m without chords).
  EXPECT_LT(s.step.factorizations(), steps);
  const RodContactResult& r = s.out.solve;
  EXPECT_GT(r.rod.tip_rotation_angle_rad, 30.0 * kPi / 180.0);
  // Converged to the step's stop rule: the normwise backward error at round-off (below), where
  // the force residual relative to the load is at most 1e-8 (22 nN of the 2.2 N here). The last
  // ramp tick ends on a chord step (kChordContraction) at 4.4e-9; the held ticks then stop on the
  // backward error (8.7e-15) without a step. With a fresh tangent for every step it ended at the
  // floor of the co-rotational residual, below 1e-9.
  EXPECT_LT(s.step.residual(), 1e-8);
  EXPECT_LT(r.rod.residual, 1e-13);
  Eigen::Vector3d sum_f = Eigen::Vector3d::Zero(), sum_m = Eigen::Vector3d::Zero();
  int pressed = 0;
  for (const ContactForce& c : r.contacts) {
    if (c.normal_force_n <= 0.0) continue;
    ++pressed;
    sum_f += c.force_n;
    sum_m += (c.point_m - handle.position_m).cross(c.force_n);
  }
  ASSERT_GE(pressed, 1);
  const double f = r.handle_force_n.norm();
  // Balance to the residual: the sum of nodal residuals, at most num_nodes times the max norm.
  const double tol = s.model.num_nodes * std::max(s.step.residual(), 1e-13);
  EXPECT_LT((r.handle_force_n - sum_f).norm(), tol * f);
  EXPECT_LT((r.handle_moment_nm - sum_m).norm(), tol * f * kLength);
  // The same equilibrium from a static solve with the contact forces as dead point loads.
  std::vector<LoadDef> loads;
  for (size_t i = 0; i < r.contacts.size(); ++i) {
    if (r.contacts[i].normal_force_n <= 0.0) continue;
    const RodContact& c = s.out.contacts[i];
    LoadDef l;
    l.kind = LoadDef::Kind::kPoint;
    l.arc_fraction = (s.model.node_arc_length_m[c.element] +
                      c.segment_t * s.model.element_length_m[c.element]) / kLength;
    l.force_n = rotation.transpose() * r.contacts[i].force_n;
    loads.push_back(l);
  }
  CorotationalState cs = s.rod.MakeState();
  RodSolution sol;
  ASSERT_TRUE(s.rod.Solve(loads, CorotationalOptions{}, handle, &cs, &sol).ok());
  // Two converged solves of the same equilibrium: the tip positions agree to the residual times
  // the tip compliance (~1e-2 m/N x 1e-9 x ~0.1 N), far below 1e-9 m.
  EXPECT_LT((sol.tip_position_m - r.rod.tip_position_m).norm(), 1e-9);
  EXPECT_LT((sol.reaction_force_n - r.rod.reaction_force_n).norm(), 1e-9 * f);
  if (test::PrintTables()) {
    std::printf("large deflection: tip rotation %.1f deg, handle force %.4e N, residual %.2e, "
                "backward error %.2e, force balance %.2e N, static solve tip offset %.2e m, "
                "factorisations %ld of %ld steps\n",
                r.rod.tip_rotation_angle_rad * 180.0 / kPi, f, s.step.residual(), r.rod.residual,
                (r.handle_force_n - sum_f).norm(),
                (sol.tip_position_m - r.rod.tip_position_m).norm(), s.step.factorizations(), steps);
  }
}

// ---- 2b. the reach: no node leaves the collision margin within a tick -------------------------

// The 45-degree rod's tip put 2 mm into the grid at once (the handle jumps), then held there. The
// unbounded Newton answer lies 2 mm away, twenty margins; the collider only looked 0.1 mm around
// the rod. So every colliding tick ends with every node within the margin of the shape the
// collider looked at (the predicted shape, world), ticks that stop on the reach say so
// (kContactFlagTransit), and the rod then arrives at the equilibrium of a step without the bound
// (margin 0: no reach, the design note) to 1e-9 m at the tip: the bound changes the way, not the
// answer. Frictionless, so that the way cannot choose another equilibrium.
TEST(CorotationalContactStep, ReachKeepsEachTickWithinTheMarginAndArrivesAtTheSameEquilibrium) {
  const Eigen::Matrix3d rotation = TiltDown(45.0);
  const Pose start = HandleAt(Eigen::Vector3d::Zero(), rotation);
  ContactMaterial material;
  material.stiffness_n_per_m = 2000.0;
  CorotationalContactStepDef bounded = RawDef(2);
  bounded.collision.margin_m = 1e-4;
  CorotationalContactStepDef unbounded = bounded;
  unbounded.collision.margin_m = 0.0;
  Scene a, b;
  MakeScene(GridUnderTip(start, 0.0), material, bounded, &a);
  MakeScene(GridUnderTip(start, 0.0), material, unbounded, &b);
  const Pose pressed = HandleAt(Eigen::Vector3d(0, 0, -2e-3), rotation);
  int transits = 0, first_settled = -1;
  double largest_move = 0.0;
  for (int tick = 0; tick < 200; ++tick) {
    a.step.Step(pressed, kDt, &a.out);
    b.step.Step(pressed, kDt, &b.out);
    double move = 0.0;
    for (int i = 0; i < a.model.num_nodes; ++i) {
      move = std::max(move, (a.out.solve.rod.node_position_m[i] - a.out.predicted.node_position_m[i]).norm());
    }
    largest_move = std::max(largest_move, move);
    ASSERT_LE(move, 1e-4 * (1.0 + 1e-9)) << "tick " << tick;
    ASSERT_EQ(a.out.solve.flags & kContactFlagImplausible, 0u) << "tick " << tick;
    const bool transit = (a.out.solve.flags & kContactFlagTransit) != 0;
    transits += transit;
    if (!transit && first_settled < 0 && tick > 0) first_settled = tick;
  }
  // The tip had 2 mm to go at 0.1 mm a tick at most: at least 15 ticks in transit (the nodes
  // nearer the handle move less than the tip).
  EXPECT_GE(transits, 15);
  EXPECT_NEAR(largest_move, 1e-4, 1e-9);
  EXPECT_GT(first_settled, 0);
  EXPECT_EQ(a.out.solve.flags, 0u);
  EXPECT_EQ(a.step.warnings().transit, transits);
  EXPECT_EQ(b.step.warnings().transit, 0);
  EXPECT_LT((a.out.solve.rod.tip_position_m - b.out.solve.rod.tip_position_m).norm(), 1e-9);
  const double f = b.out.solve.handle_force_n.norm();
  EXPECT_GT(f, 0.3);  // a real press: 0.65 N, the rod taking up most of the 2 mm
  EXPECT_LT((a.out.solve.handle_force_n - f * b.out.solve.handle_force_n.normalized()).norm(), 1e-9 * f);
  if (test::PrintTables()) {
    std::printf("reach: %d transit ticks, settled from tick %d, largest move %.3e m, force %.4e N, "
                "tip offset from the unbounded answer %.2e m\n",
                transits, first_settled, largest_move, f,
                (a.out.solve.rod.tip_position_m - b.out.solve.rod.tip_position_m).norm());
  }
}

// ---- 3. stiffness ratio sweep -----------------------------------------------------------------

// The 5-degree rod pressed 20 um into planes of K = 1e-3 .. 1e6 times the rod's tip stiffness, 40
// ticks at a fixed pose with the default budget (2 Newton iterations a tick). The implicit penalty
// must converge at every ratio without oscillation (the staggered scheme diverges above 1): the
// force settles, never overshoots its final value by more than 1e-3 relative, and equals the
// series spring delta / (c_rod + 1/K) within the geometric-nonlinearity bound of the first test.
TEST(CorotationalContactStep, StiffnessSweepConvergesToSeriesSpring) {
  const Pose handle = HandleAt(Eigen::Vector3d::Zero(), TiltDown(5.0));
  const double delta = 20e-6;
  const double c_rod = LinearTipCompliance(StraightRod(10), handle);
  ASSERT_GT(c_rod, 0.0);
  const double k_rod = 1.0 / c_rod;
  TablePrinter table("K/k_rod  force (N)  series spring (N)  rel. error  ticks to 1e-9  facts");
  for (const double ratio : {1e-3, 1e-1, 1.0, 1e1, 1e3, 1e6}) {
    SCOPED_TRACE(ratio);
    ContactMaterial material;
    material.stiffness_n_per_m = ratio * k_rod;
    Scene s;
    MakeScene(GridUnderTip(handle, delta), material, RawDef(), &s);
    std::vector<double> force;
    for (int tick = 0; tick < 40; ++tick) {
      s.step.Step(handle, kDt, &s.out);
      force.push_back(s.out.handle_force_n.z());
    }
    const double final_force = force.back();
    const double expected = delta / (c_rod + 1.0 / material.stiffness_n_per_m);
    ASSERT_GT(final_force, 0.0);
    int settled = 0;  // first tick from which every later force is within 1e-9 of the final one
    for (int k = static_cast<int>(force.size()) - 1; k >= 0; --k) {
      if (std::abs(force[k] - final_force) > 1e-9 * final_force) {
        settled = k + 1;
        break;
      }
    }
    EXPECT_LT(settled, 10);
    EXPECT_LE(*std::max_element(force.begin(), force.end()), (1.0 + 1e-3) * final_force);
    const double theta = s.out.solve.rod.tip_rotation_angle_rad;
    const double err = std::abs(final_force - expected) / expected;
    EXPECT_LT(err, 4.0 * std::tan(5.0 * kPi / 180.0) * theta + 1e-9);
    table.Row("%7.0e  %9.4e  %17.4e  %10.2e  %13d  %5ld", ratio, final_force, expected, err,
              settled, s.step.factorizations());
  }
}

// ---- 4. budget --------------------------------------------------------------------------------

// Press and slide, frictionless and with friction: 1 mm down at 10 mm/s into a plane (K = 2000
// N/m, mu_s 0 or 0.3, mu_d = 2/3 mu_s), then 4 mm sideways at 20 mm/s. Each budget's handle force is compared tick by tick with a
// converged run (up to 30 iterations a tick, to tolerance 1e-12). Honest invariants only: more
// iterations per tick never increase the error, re-factoring less often takes fewer
// factorisations, and every budget stays within 10 % of the converged force (bounded). The
// numbers go to docs/ACCURACY.md.
struct BudgetRun {
  std::vector<Eigen::Vector3d> force;
  long factorizations = 0;
};

BudgetRun RunPressAndSlide(double mu, int iterations, int refactor_every,
                           double tolerance = 1e-11) {
  const Eigen::Matrix3d rotation = TiltDown(30.0);
  const Pose start = HandleAt(Eigen::Vector3d::Zero(), rotation);
  ContactMaterial material;
  material.stiffness_n_per_m = 2000.0;
  material.mu_static = mu;
  material.mu_dynamic = (2.0 / 3.0) * mu;
  CorotationalContactStepDef def = RawDef(iterations, refactor_every);
  def.tolerance = tolerance;
  // The budget alone: no recovery past it (the guard is measured in its own tests).
  def.recovery_residual = 1e300;
  def.implausible_residual = 1e300;
  Scene s;
  MakeScene(GridUnderTip(start, 0.0), material, def, &s);
  BudgetRun run;
  Pose handle = start;
  for (int tick = 0; tick < 300; ++tick) {
    const double down = 1e-3 * std::min(1.0, (tick + 1) / 100.0);
    const double side = tick < 100 ? 0.0 : 20e-6 * (tick - 99);
    handle.position_m = Eigen::Vector3d(0.0, side, -down);
    s.step.Step(handle, kDt, &s.out);
    EXPECT_EQ(s.out.solve.flags, 0u);
    run.force.push_back(s.out.handle_force_n);
  }
  run.factorizations = s.step.factorizations();
  return run;
}

double MaxRelativeError(const BudgetRun& run, const BudgetRun& ref) {
  double err = 0.0, scale = 0.0;
  for (size_t k = 0; k < ref.force.size(); ++k) {
    err = std::max(err, (run.force[k] - ref.force[k]).norm());
    scale = std::max(scale, ref.force[k].norm());
  }
  return err / scale;
}

TEST(CorotationalContactStep, NewtonBudgetErrorFallsWithIterations) {
  TablePrinter table("mu_s  iterations  refactor_every  max force error (rel.)  factorisations");
  for (const double mu : {0.0, 0.3}) {
    SCOPED_TRACE(mu);
    const BudgetRun ref = RunPressAndSlide(mu, 30, 1, 1e-12);
    struct Case {
      int iterations, refactor_every;
    };
    const Case cases[] = {{1, 1}, {2, 1}, {4, 1}, {1, 5}, {1, 20}, {2, 5}};
    double err[6];
    long facts[6];
    for (int k = 0; k < 6; ++k) {
      const BudgetRun run = RunPressAndSlide(mu, cases[k].iterations, cases[k].refactor_every);
      err[k] = MaxRelativeError(run, ref);
      facts[k] = run.factorizations;
      table.Row("%4.1f  %10d  %14d  %22.2e  %14ld", mu, cases[k].iterations,
                cases[k].refactor_every, err[k], facts[k]);
      EXPECT_LT(err[k], 0.1);
    }
    table.Row("%4.1f  %10d  %14d  %22s  %14ld", mu, 30, 1, "(reference)", ref.factorizations);
    EXPECT_GE(err[0], err[1]);
    EXPECT_GE(err[1], err[2]);
    // A stale factor is re-factored when it stops contracting (the divergence guard), so a longer
    // interval saves factorisations only while the old tangent still works: never more than
    // re-factoring every iteration, and no more for 20 than for 5.
    EXPECT_LT(facts[3], facts[0]);
    EXPECT_LE(facts[4], facts[3]);
  }
}

// ---- 5. tick properties -----------------------------------------------------------------------

// A press-and-slide with friction, refactor_every 1 and 5, collide_every 1 and 3: no Step
// allocates once warm; a second scene, and the first after Reset(), repeat the forces bit for bit.
TEST(CorotationalContactStep, TickAllocatesNothingAndRepeatsBitForBit) {
  for (const int collide_every : {1, 3}) {
    for (const int refactor_every : {1, 5}) {
      SCOPED_TRACE(collide_every * 10 + refactor_every);
      const Pose start = HandleAt(Eigen::Vector3d::Zero(), TiltDown(30.0));
      ContactMaterial material;
      material.stiffness_n_per_m = 5000.0;
      material.damping_n_s_per_m = 0.5;
      material.mu_static = 0.4;
      material.mu_dynamic = 0.3;
      CorotationalContactStepDef def = RawDef(2, refactor_every);
      def.collide_every = collide_every;
      def.filter.kind = ForceFilterKind::kCriticallyDamped;
      Scene a, b;
      MakeScene(GridUnderTip(start, 0.0), material, def, &a);
      MakeScene(GridUnderTip(start, 0.0), material, def, &b);
      auto pose_at = [&](int tick) {
        Pose p = start;
        p.position_m = Eigen::Vector3d(0.0, 30e-6 * std::max(0, tick - 40),
                                       -20e-6 * std::min(tick, 40));
        return p;
      };
      std::vector<Eigen::Vector3d> first;
      long allocations = 0;
      int pressed_ticks = 0;
      for (int tick = 0; tick < 120; ++tick) {
        const Pose p = pose_at(tick);
        if (tick < 5) {
          a.step.Step(p, kDt, &a.out);  // warm-up
        } else {
          allocations += pliant::test::CountAllocations([&] { a.step.Step(p, kDt, &a.out); });
        }
        first.push_back(a.out.handle_force_n);
        if (a.out.solve.handle_force_n.norm() > 0.0) ++pressed_ticks;
      }
      EXPECT_EQ(allocations, 0);
      EXPECT_GT(pressed_ticks, 60);
      a.step.Reset();
      for (int tick = 0; tick < 120; ++tick) {
        const Pose p = pose_at(tick);
        a.step.Step(p, kDt, &a.out);
        b.step.Step(p, kDt, &b.out);
        ASSERT_TRUE(a.out.handle_force_n == first[tick]) << "after Reset, tick " << tick;
        ASSERT_TRUE(b.out.handle_force_n == first[tick]) << "second scene, tick " << tick;
        ASSERT_TRUE(b.out.handle_moment_nm == a.out.handle_moment_nm) << "tick " << tick;
      }
    }
  }
}

// A non-finite pose, a non-rotation, a NaN, zero or negative time step: zero force at once (not
// through the filter), the bad-tick flag and counter; the next good tick presses again.
TEST(CorotationalContactStep, BadPoseOrTimeStepGivesZeroForceAndFlag) {
  const Pose handle = HandleAt(Eigen::Vector3d::Zero(), TiltDown(5.0));
  ContactMaterial material;
  material.stiffness_n_per_m = 2000.0;
  CorotationalContactStepDef def = RawDef();
  def.filter.kind = ForceFilterKind::kCriticallyDamped;
  Scene s;
  MakeScene(GridUnderTip(handle, 20e-6), material, def, &s);
  for (int tick = 0; tick < 20; ++tick) s.step.Step(handle, kDt, &s.out);
  ASSERT_GT(s.out.handle_force_n.norm(), 0.0);
  Pose nan_pose = handle;
  nan_pose.position_m.x() = std::nan("");
  Pose skewed = handle;
  skewed.rotation(0, 1) += 0.1;
  struct Bad {
    Pose pose;
    double dt;
  };
  const Bad bad[] = {{nan_pose, kDt}, {skewed, kDt}, {handle, std::nan("")}, {handle, 0.0},
                     {handle, -kDt}};
  long expected_bad = 0;
  for (const Bad& b : bad) {
    s.step.Step(b.pose, b.dt, &s.out);
    ++expected_bad;
    EXPECT_EQ(s.out.solve.flags, static_cast<std::uint32_t>(kContactFlagBadTick));
    EXPECT_EQ(s.out.handle_force_n, Eigen::Vector3d::Zero());
    EXPECT_EQ(s.out.handle_moment_nm, Eigen::Vector3d::Zero());
    EXPECT_EQ(s.out.solve.handle_force_n, Eigen::Vector3d::Zero());
    EXPECT_EQ(s.step.warnings().bad_ticks, expected_bad);
  }
  s.step.Step(handle, kDt, &s.out);
  EXPECT_EQ(s.out.solve.flags, 0u);
  EXPECT_GT(s.out.solve.handle_force_n.z(), 0.0);
}

// Collision every 2, 4 and 8 ticks on a press-and-slide (frictionless), on a flat grid and on a
// faceted sphere (icosphere, R = 10 mm, 1280 faces). Between collisions the contact is kept on its
// tangent plane. On the grid, with a tip contact (segment_t 1), that plane is the surface itself:
// the force must follow the every-tick run to round-off (1e-9 relative, the solves' round-off with
// margin). On the sphere the kept plane leaves the surface where the contact crosses a facet edge:
// the depth error is at most the dihedral angle (< 2 a / R for edges of length <= a) times the
// distance the contact point moved since the last collision (<= k times the handle's 20 um per
// tick, doubled for the rod's own motion), so the force error is below K times that.
TEST(CorotationalContactStep, CollideEveryKTicksKeepsContactOnTangentPlane) {
  const Pose start = HandleAt(Eigen::Vector3d::Zero(), TiltDown(30.0));
  ContactMaterial material;
  material.stiffness_n_per_m = 2000.0;
  const double sphere_r = 10e-3;
  const TriangleMesh sphere = test::Icosphere(3, sphere_r);
  double edge = 0.0;  // longest edge (m)
  for (const Eigen::Vector3i& t : sphere.triangles) {
    for (int k = 0; k < 3; ++k) {
      edge = std::max(edge, (sphere.vertices_m[t[k]] - sphere.vertices_m[t[(k + 1) % 3]]).norm());
    }
  }
  const double speed = 20e-6;  // handle motion per tick while sliding (m)
  auto run = [&](bool on_sphere, int collide_every, std::vector<Eigen::Vector3d>* force) {
    CorotationalContactStepDef def = RawDef(3);
    def.collide_every = collide_every;
    Scene s;
    if (on_sphere) {
      const Eigen::Vector3d tip = start.rotation * Eigen::Vector3d(kLength, 0, 0);
      MakeScene(tip - Eigen::Vector3d(0, 0, kRadius + sphere_r), material, def, &s, sphere);
    } else {
      MakeScene(GridUnderTip(start, 0.0), material, def, &s);
    }
    for (int tick = 0; tick < 200; ++tick) {
      Pose p = start;
      p.position_m = Eigen::Vector3d(0.0, speed * std::max(0, tick - 100),
                                     -10e-6 * std::min(tick, 100));
      s.step.Step(p, kDt, &s.out);
      force->push_back(s.out.handle_force_n);
    }
  };
  TablePrinter table("surface  collide_every  max force error vs every tick (N, rel.)  bound (N)");
  for (const bool on_sphere : {false, true}) {
    std::vector<Eigen::Vector3d> every;
    run(on_sphere, 1, &every);
    double scale = 0.0;
    for (const auto& f : every) scale = std::max(scale, f.norm());
    ASSERT_GT(scale, 0.1);
    for (const int k : {2, 4, 8}) {
      std::vector<Eigen::Vector3d> force;
      run(on_sphere, k, &force);
      double err = 0.0;
      for (size_t i = 0; i < force.size(); ++i) err = std::max(err, (force[i] - every[i]).norm());
      const double bound = on_sphere ? material.stiffness_n_per_m * (2.0 * edge / sphere_r) *
                                           (2.0 * k * speed)
                                     : 1e-9 * scale;
      table.Row("%7s  %13d  %.2e (%.2e)  %.2e", on_sphere ? "sphere" : "plane", k, err,
                err / scale, bound);
      EXPECT_LT(err, bound) << "collide_every " << k;
    }
  }
}

// Definitions out of range are rejected, naming the field.
TEST(CorotationalContactStep, BadDefinitionRejectedNamingField) {
  CorotationalContactStepDef def;
  def.newton_iterations = 0;
  Status st = ValidateCorotationalContactStepDef(def);
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("newton_iterations"), std::string::npos);
  def = CorotationalContactStepDef();
  def.refactor_every = 0;
  st = ValidateCorotationalContactStepDef(def);
  EXPECT_NE(st.message().find("refactor_every"), std::string::npos);
  def = CorotationalContactStepDef();
  def.collide_every = 0;
  st = ValidateCorotationalContactStepDef(def);
  EXPECT_NE(st.message().find("collide_every"), std::string::npos);
  def = CorotationalContactStepDef();
  def.tangential_stiffness_ratio = -1.0;
  st = ValidateCorotationalContactStepDef(def);
  EXPECT_NE(st.message().find("tangential_stiffness_ratio"), std::string::npos);
  EXPECT_TRUE(ValidateCorotationalContactStepDef(CorotationalContactStepDef()).ok());
}

}  // namespace
}  // namespace pliant::core
