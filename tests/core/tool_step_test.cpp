// The tool tick (ToolStep) for either rod model: it runs exactly the contact step it wraps, its
// budget knob collide_every trades force error for collision calls (measured here on a slide over
// a curved surface), and bad settings are rejected with the field named.

#include "pliant/core/tool_step.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "allocation_count.h"
#include "procedural_meshes.h"
#include "test_tolerance.h"

namespace pliant::core {
namespace {

constexpr double kDt = 1e-3;

RodDef Probe() {
  RodDef def;
  def.shape.kind = RestShapeDef::Kind::kStraight;
  def.shape.length_m = 20e-3;
  def.shape.direction = -Eigen::Vector3d::UnitZ();
  def.section.radius_base_m = def.section.radius_tip_m = 0.25e-3;
  def.material = StainlessSteelMaterial();
  def.elements = 10;
  return def;
}

struct Ball {
  CollisionBody body;
  std::vector<CollisionObject> objects;
  explicit Ball(double stiffness) {
    EXPECT_TRUE(MakeCollisionBody(test::Icosphere(4, 5e-3), true, &body).ok());
    CollisionObject o;
    o.body = &body;
    o.material.stiffness_n_per_m = stiffness;
    o.material.damping_n_s_per_m = 0.0;
    objects.push_back(o);
  }
};

/// Handle pose at tick i of a slide: the probe tip 0.3 mm into the top of a 5 mm ball, moving
/// sideways at 20 mm/s, so the contact normal turns as the tip slides down the curved surface.
Pose SlidePose(int i) {
  Pose p;
  const double x = -1.5e-3 + 20e-3 * kDt * i;
  p.position_m = Eigen::Vector3d(x, 0.0, 5e-3 + 20e-3 - 0.3e-3);
  return p;
}

/// Handle pose at tick i of a press: the tip goes 0.6 mm into the top of the ball at 8 mm/s and
/// back out, 1 mm to the side of the apex (normal 11 degrees off the motion).
Pose PressPose(int i) {
  Pose p;
  const double depth = 8e-3 * kDt * (i < 75 ? i : 150 - i);
  p.position_m = Eigen::Vector3d(1e-3, 0.0, 5e-3 + 20e-3 + 0.25e-3 - depth);
  return p;
}

TEST(ToolStep, AFieldsBandHoldsTheRodsContactReach) {
  // A 0.9 mm rod (the 0.035 in guidewire's radius, 0.445 mm) with the 0.1 mm margin reaches
  // 0.545 mm from its axis: a field baked by the step gets that band, and a field baked with the
  // default 0.3 mm band is refused (its blocks stop short of where the rod's contacts begin).
  RodDef thick = Probe();
  thick.section.radius_base_m = thick.section.radius_tip_m = 0.445e-3;
  ToolStepDef def;
  def.collision = CollisionMethod::kDistanceField;
  def.margin_m = 0.1e-3;
  const DistanceFieldOptions widened = FieldOptionsForRod(def.field, thick, def.margin_m);
  EXPECT_NEAR(widened.band_m, 0.545e-3, 1e-12);
  EXPECT_EQ(widened.voxel_m, def.field.voxel_m);
  // A thin rod (0.15 mm + 0.1 mm < 0.3 mm) keeps the requested band.
  RodDef thin = Probe();
  thin.section.radius_base_m = thin.section.radius_tip_m = 0.15e-3;
  EXPECT_EQ(FieldOptionsForRod(def.field, thin, def.margin_m).band_m, def.field.band_m);

  Ball ball(1000.0);
  DistanceField narrow;
  ASSERT_TRUE(DistanceField::Bake(ball.body.mesh, ball.body.bvh, def.field, &narrow).ok());
  std::vector<CollisionObject> given = ball.objects;
  given[0].field = &narrow;
  ToolStep refused;
  const Status st = ToolStep::Create(thick, given, def, kDt, &refused);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("object 0"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("contact reach"), std::string::npos) << st.message();

  // Baked by the step with the wide band: the press (tip 0.6 mm into the ball's top, 1 mm off the
  // apex) starts touching on the same tick as the exact query (a missed reach would delay it), and
  // its peak force agrees within 10 %: the field samples the tip element at the radius' spacing
  // and the deep tip gets a second contact the exact query's one closest point does not have
  // (measured 0.521 N against 0.483 N, 7.9 %).
  ToolStep field_step, exact_step;
  ASSERT_TRUE(ToolStep::Create(thick, ball.objects, def, kDt, &field_step).ok());
  ToolStepDef exact_def = def;
  exact_def.collision = CollisionMethod::kExact;
  ASSERT_TRUE(ToolStep::Create(thick, ball.objects, exact_def, kDt, &exact_step).ok());
  RodContactStepOutput a = field_step.MakeOutput(), b = exact_step.MakeOutput();
  int first_a = -1, first_b = -1;
  double peak_a = 0.0, peak_b = 0.0;
  for (int i = 0; i < 150; ++i) {
    Pose p = PressPose(i);
    p.position_m.z() += 0.445e-3 - 0.25e-3;  // the same press for the thicker tip
    field_step.Step(p, &a);
    exact_step.Step(p, &b);
    const double fa = a.solve.handle_force_n.norm(), fb = b.solve.handle_force_n.norm();
    if (first_a < 0 && fa > 0.0) first_a = i;
    if (first_b < 0 && fb > 0.0) first_b = i;
    peak_a = std::max(peak_a, fa);
    peak_b = std::max(peak_b, fb);
  }
  ASSERT_GT(first_b, 0);
  EXPECT_LE(std::abs(first_a - first_b), 1) << "field " << first_a << ", exact " << first_b;
  EXPECT_GT(peak_b, 0.1);
  EXPECT_NEAR(peak_a, peak_b, 0.10 * peak_b);
  std::printf("thick rod press: onset tick field %d exact %d, peak field %.4f N exact %.4f N\n", first_a,
              first_b, peak_a, peak_b);
}

TEST(ToolStep, LinearModelRunsExactlyTheContactStepItWraps) {
  Ball ball(1000.0);
  ToolStepDef def;
  ToolStep tool;
  ASSERT_TRUE(ToolStep::Create(Probe(), ball.objects, def, kDt, &tool).ok());
  // The same rod and step built by hand.
  RodModel model;
  ASSERT_TRUE(CompileRod(Probe(), &model).ok());
  LinearRod rod;
  ASSERT_TRUE(LinearRod::Create(model, LinearSolverKind::kBlockCholesky, &rod).ok());
  RodContactStepDef step_def;
  step_def.filter.dt_s = kDt;
  RodContactStep step;
  ASSERT_TRUE(RodContactStep::Create(rod, ball.objects, step_def, &step).ok());
  NodalLoads none;
  none.Resize(model.num_nodes);
  none.SetZero();
  RodContactStepOutput a = tool.MakeOutput(), b = step.MakeOutput();
  int pressing = 0;
  for (int i = 0; i < 150; ++i) {
    tool.Step(SlidePose(i), &a);
    step.Step(SlidePose(i), none, kDt, &b);
    ASSERT_EQ(a.handle_force_n, b.handle_force_n) << "tick " << i;  // bit-identical
    ASSERT_EQ(a.contacts.size(), b.contacts.size());
    pressing += a.solve.handle_force_n.norm() > 0.0;
  }
  EXPECT_GT(pressing, 100);  // the slide really is in contact
  EXPECT_EQ(tool.ticks(), 150);
  EXPECT_EQ(tool.full_updates(), 150);
}

void CompareCollideEvery(Pose (*pose)(int), const char* name) {
  // Reference: collide every tick. Approximation: collide every k ticks, contacts kept on their
  // tangent planes between. The honest yardstick is what a loop without an intermediate model
  // would render between full updates: the last full update's force held (zero-order hold). The
  // tangent-plane model must do better than holding, in RMS over the slide, for every k; its
  // remaining error comes from facet changes of the meshed sphere (the reference force jumps by
  // up to ~30 mN when the closest triangle changes; the kept plane sees the change up to k - 1
  // ticks late) and from the plane's departure from the sphere, (v k dt)^2 / (2 R) = 4 um at k = 10.
  Ball ball(1000.0);
  ToolStepDef def;
  def.filter.kind = ForceFilterKind::kNone;  // compare raw forces
  ToolStep reference;
  ASSERT_TRUE(ToolStep::Create(Probe(), ball.objects, def, kDt, &reference).ok());
  RodContactStepOutput ref_out = reference.MakeOutput();
  std::vector<Eigen::Vector3d> ref_force;
  constexpr int kTicks = 150;
  for (int i = 0; i < kTicks; ++i) {
    reference.Step(pose(i), &ref_out);
    ref_force.push_back(ref_out.handle_force_n);
  }
  double peak = 0.0;
  for (const Eigen::Vector3d& f : ref_force) peak = std::max(peak, f.norm());
  if (test::PrintTables())
    std::printf("%s\ncollide_every  max|dF| (mN)  rms|dF| (mN)  hold rms (mN)  peak|F| (mN)  full updates\n", name);
  double previous_rms = -1.0;
  for (int k : {1, 2, 5, 10}) {
    def.collide_every = k;
    ToolStep tool;
    ASSERT_TRUE(ToolStep::Create(Probe(), ball.objects, def, kDt, &tool).ok());
    RodContactStepOutput out = tool.MakeOutput();
    double max_error = 0.0, sum_sq = 0.0, hold_sq = 0.0;
    for (int i = 0; i < kTicks; ++i) {
      tool.Step(pose(i), &out);
      const double e = (out.handle_force_n - ref_force[i]).norm();
      max_error = std::max(max_error, e);
      sum_sq += e * e;
      const double hold = (ref_force[i - i % k] - ref_force[i]).norm();
      hold_sq += hold * hold;
    }
    const double rms = std::sqrt(sum_sq / kTicks), hold_rms = std::sqrt(hold_sq / kTicks);
    if (test::PrintTables())
      std::printf("%13d  %12.3f  %12.3f  %13.3f  %12.1f  %ld\n", k, 1e3 * max_error, 1e3 * rms,
                  1e3 * hold_rms, 1e3 * peak, tool.full_updates());
    EXPECT_EQ(tool.full_updates(), (kTicks + k - 1) / k);
    if (k == 1) {
      EXPECT_EQ(max_error, 0.0);  // the same computation
    } else {
      EXPECT_LT(rms, hold_rms) << name << ", k = " << k;  // better than holding the last full force
    }
    EXPECT_GE(rms, previous_rms);  // fewer collisions, no smaller error
    previous_rms = rms;
  }
}

TEST(ToolStep, CollideEveryTradesForceErrorForCollisionCalls) {
  // Sliding over the ball: the error is dominated by facet changes (both models see them late).
  CompareCollideEvery(SlidePose, "slide over a 5 mm ball at 20 mm/s");
  // Pressing into it: holding the force errs by K v k dt; the plane follows the depth exactly.
  CompareCollideEvery(PressPose, "press 0.6 mm into a 5 mm ball at 8 mm/s and back");
}

TEST(ToolStep, StepAllocatesNothing) {
  Ball ball(1000.0);
  for (int k : {1, 3}) {
    ToolStepDef def;
    def.collide_every = k;
    ToolStep tool;
    ASSERT_TRUE(ToolStep::Create(Probe(), ball.objects, def, kDt, &tool).ok());
    RodContactStepOutput out = tool.MakeOutput();
    tool.Step(SlidePose(0), &out);
    const long n = pliant::test::CountAllocations([&] {
      for (int i = 1; i < 100; ++i) tool.Step(SlidePose(i), &out);
    });
    EXPECT_EQ(n, 0) << "collide_every " << k;
  }
}

TEST(ToolStep, ElementsOverrideRefinesTheInstrument) {
  Ball ball(1000.0);
  ToolStepDef def;
  def.elements = 25;
  ToolStep tool;
  ASSERT_TRUE(ToolStep::Create(Probe(), ball.objects, def, kDt, &tool).ok());
  EXPECT_EQ(tool.rod_model().num_elements, 25);
  EXPECT_DOUBLE_EQ(tool.def().filter.dt_s, kDt);
}

// The guard: a raw force over force_bound_n is a fault of the solve. The press gives about
// 0.35 N at its deepest (the contact in series with the rod); a bound of 0.2 N must fire there (zero
// force on that tick, the flag), never before the raw force exceeds it, and the tool must come
// back to producing forces once the press is shallow again. Both models.
TEST(ToolStep, ForceOverThePhysicalBoundIsImplausibleZeroAndRestarts) {
  Ball ball(1000.0);
  for (const ToolModelKind model : {ToolModelKind::kLinear, ToolModelKind::kCorotational}) {
    SCOPED_TRACE(ToolModelKindName(model));
    ToolStepDef free_def;
    free_def.model = model;
    free_def.filter.kind = ForceFilterKind::kNone;
    ToolStepDef guarded = free_def;
    guarded.force_bound_n = 0.2;
    ToolStep a, b;
    ASSERT_TRUE(ToolStep::Create(Probe(), ball.objects, free_def, kDt, &a).ok());
    ASSERT_TRUE(ToolStep::Create(Probe(), ball.objects, guarded, kDt, &b).ok());
    RodContactStepOutput oa = a.MakeOutput(), ob = b.MakeOutput();
    long fired = 0, fired_below = 0, after_fire_forces = 0;
    double peak = 0.0;
    for (int i = 0; i < 150; ++i) {
      a.Step(PressPose(i), &oa);
      b.Step(PressPose(i), &ob);
      peak = std::max(peak, oa.solve.handle_force_n.norm());
      if ((ob.solve.flags & kContactFlagImplausible) != 0) {
        ++fired;
        EXPECT_EQ(ob.handle_force_n.norm(), 0.0) << "tick " << i;
        if (ob.solve.handle_force_n.norm() <= 0.2) ++fired_below;
      } else if (fired > 0 && ob.handle_force_n.norm() > 0.0) {
        ++after_fire_forces;
      }
      EXPECT_LE(ob.handle_force_n.norm(), 0.2 + 1e-12) << "tick " << i;
    }
    EXPECT_GT(peak, 0.3) << "the unguarded press must exceed the bound";
    EXPECT_GT(fired, 0);
    EXPECT_EQ(fired_below, 0) << "the guard fired under its bound";
    EXPECT_GT(after_fire_forces, 0) << "the tool never recovered";
    EXPECT_EQ(b.implausible_ticks(), fired);
    EXPECT_EQ(a.implausible_ticks(), 0);
  }
}

// PhysicalForceBound: the hand's force plus the rod's clamp reaction at a deflection of its whole
// length, 3 E I / L^2 (closed form for the probe: steel, r = 0.25 mm, L = 20 mm).
TEST(ToolStep, PhysicalForceBoundIsHandPlusTheRodsOwnReaction) {
  RodModel model;
  ASSERT_TRUE(CompileRod(Probe(), &model).ok());
  const double r = 0.25e-3, i = 3.14159265358979323846 * r * r * r * r / 4.0, l = 20e-3;
  const double rod = 3.0 * StainlessSteelMaterial().youngs_modulus_pa * i / (l * l);
  EXPECT_NEAR(PhysicalForceBound(model, 20.0), 20.0 + rod, 1e-9 * (20.0 + rod));
  EXPECT_NEAR(PhysicalForceBound(model, 0.0), rod, 1e-9 * rod);
}

TEST(ToolStep, BadSettingsAreRejectedNamingTheField) {
  Ball ball(1000.0);
  auto message = [&](ToolStepDef def, double dt = kDt) {
    ToolStep tool;
    return ToolStep::Create(Probe(), ball.objects, def, dt, &tool).message();
  };
  ToolStepDef d;
  d.collide_every = 0;
  EXPECT_NE(message(d).find("\"collide_every\" must be >= 1 (got 0)"), std::string::npos) << message(d);
  d = ToolStepDef();
  d.newton_iterations = 0;
  EXPECT_NE(message(d).find("\"newton_iterations\""), std::string::npos);
  d = ToolStepDef();
  d.refactor_every = -1;
  EXPECT_NE(message(d).find("\"refactor_every\""), std::string::npos);
  d = ToolStepDef();
  d.elements = 5000;
  EXPECT_NE(message(d).find("\"elements\""), std::string::npos);
  d = ToolStepDef();
  d.margin_m = std::nan("");
  EXPECT_NE(message(d).find("\"margin\""), std::string::npos);
  d = ToolStepDef();
  d.model = ToolModelKind::kCorotational;
  d.scheme = ContactScheme::kStaggered;
  EXPECT_NE(message(d).find("staggered"), std::string::npos);
  EXPECT_NE(message(ToolStepDef(), 0.0).find("servo period"), std::string::npos);
  // A bad instrument is named as such.
  ToolStep tool;
  RodDef rod = Probe();
  rod.shape.length_m = -1.0;
  EXPECT_EQ(ToolStep::Create(rod, ball.objects, ToolStepDef(), kDt, &tool).message().rfind("instrument: ", 0), 0u);
}

}  // namespace
}  // namespace pliant::core
