// The whole contact tick (RodContactStep: predict, collide, solve, filter) on meshes: the thin wall
// at 0.5 m/s, the stiffness-ratio sweep against the series-spring closed form, sliding over an edge
// and a vertex, zero allocations, bit-identical repeats, a kinked rod's node pressed on a plane
// (one spring) and slid over a sphere (one contact, continuous force).

#include "pliant/core/rod_contact_step.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <vector>

#include <filesystem>

#include "allocation_count.h"
#include "pliant/core/mesh_bake.h"
#include "pliant/core/mesh_import.h"
#include "procedural_meshes.h"
#include "test_tolerance.h"

namespace pliant::core {
namespace {

constexpr double kRadius = 0.25e-3;  // dental explorer wire (m)
constexpr double kLength = 20e-3;    // free length (m)
constexpr double kDt = 1e-3;         // 1 kHz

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

/// Everything one scene needs, kept alive together.
struct Scene {
  RodModel model;
  LinearRod rod;
  CollisionBody body;
  RodContactStep step;
  RodContactStepOutput out;
  NodalLoads no_loads;
};

void MakeScene(int elements, TriangleMesh mesh, const Pose& object_pose,
               const ContactMaterial& material, const RodContactStepDef& def, Scene* s) {
  s->model = StraightRod(elements);
  ASSERT_TRUE(LinearRod::Create(s->model, LinearSolverKind::kBlockCholesky, &s->rod).ok());
  ASSERT_TRUE(MakeCollisionBody(std::move(mesh), true, &s->body).ok());
  CollisionObject object;
  object.body = &s->body;
  object.pose = object_pose;
  object.material = material;
  const Status st = RodContactStep::Create(s->rod, {object}, def, &s->step);
  ASSERT_TRUE(st.ok()) << st.message();
  s->out = s->step.MakeOutput();
  s->no_loads.Resize(s->model.num_nodes);
  s->no_loads.SetZero();
}

RodContactStepDef RawDef() {
  RodContactStepDef def;
  def.filter.kind = ForceFilterKind::kNone;
  return def;
}

// A 1 mm wall (a box 1 x 10 x 10 mm) and the rod driven at it tip first at 0.5 mm per tick
// (0.5 m/s at 1 kHz), straight on and at 30 degrees, 3 mm beyond the wall's far face. The rod must
// never have a node past the near face without a contact pushing it back toward the entry side
// (normal . x < 0), no contact may push it through (normal . x > 0), and the handle force must
// oppose the motion and grow while the handle advances: no pop-through.
TEST(RodContactStep, ThinWallAtHalfMetrePerSecondNeverPopsThrough) {
  for (const double angle_deg : {0.0, 30.0}) {
    SCOPED_TRACE(angle_deg);
    const double near_face = 21e-3;  // wall from x = 21 mm to 22 mm
    Pose wall;
    wall.position_m = Eigen::Vector3d(near_face + 0.5e-3, 0.0, 0.0);
    ContactMaterial material;
    material.stiffness_n_per_m = 2000.0;
    Scene s;
    MakeScene(10, test::Box(Eigen::Vector3d(0.5e-3, 5e-3, 5e-3)), wall, material, RawDef(), &s);
    const Eigen::Matrix3d rotation =
        Eigen::AngleAxisd(angle_deg * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    // Start with the tip 1 mm before the near face.
    const Eigen::Vector3d tip0 = rotation * Eigen::Vector3d(kLength, 0, 0);
    const Eigen::Vector3d start(near_face - 1e-3 - tip0.x(), -tip0.y(), 0.0);
    double last_force = 0.0;
    int ticks_in_contact = 0;
    for (int tick = 0; tick <= 10; ++tick) {  // 5 mm: 1 mm to the wall, 1 mm through, 3 mm beyond
      const Pose handle = HandleAt(start + Eigen::Vector3d(0.5e-3 * tick, 0, 0), rotation);
      s.step.Step(handle, s.no_loads, kDt, &s.out);
      double deepest_x = -1.0;
      for (const Eigen::Vector3d& x : s.out.solve.rod.node_position_m) {
        deepest_x = std::max(deepest_x, x.x());
      }
      bool pushed_back = false;
      for (size_t i = 0; i < s.out.solve.contacts.size(); ++i) {
        const ContactForce& f = s.out.solve.contacts[i];
        if (f.normal_force_n <= 0.0) continue;
        EXPECT_LT(s.out.contacts[i].normal.x(), 0.0) << "tick " << tick << ": pushed through";
        if (s.out.contacts[i].normal.x() < -0.99) pushed_back = true;
      }
      if (deepest_x > near_face) {
        EXPECT_TRUE(pushed_back) << "tick " << tick << ": node at x = " << deepest_x
                                 << " past the near face without a contact";
      }
      if (pushed_back) ++ticks_in_contact;
      const double fx = s.out.handle_force_n.x();
      EXPECT_LE(fx, 0.0) << "tick " << tick;
      // The handle force grows while the handle advances (within round-off of the solve).
      EXPECT_GE(-fx, last_force - 1e-12 * std::abs(last_force)) << "tick " << tick;
      last_force = -fx;
    }
    // The tip reaches the face at tick 2 (1 mm at 0.5 mm per tick) and is pushed back from then on.
    EXPECT_GE(ticks_in_contact, 8);
    EXPECT_GT(last_force, 1.0);      // and pushed back hard at the end
  }
}

// The tip of a rod tilted 5 degrees down pressed into a flat mesh: at steady state the contact
// force is the series spring F = delta / (c_rod + 1/K), with c_rod the FEM compliance of the tip
// along the normal (an independent solve with a unit force) and delta the unloaded penetration.
// Exact for a plane, at every ratio K/k_rod from 1e-3 to 1e6 (the seed's staggered scheme
// diverges above 1).
TEST(RodContactStep, StiffnessSweepOnMeshConvergesToSeriesSpring) {
  const double tilt = 5.0 * M_PI / 180.0;
  const Eigen::Matrix3d rotation =
      Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitY()).toRotationMatrix();  // tip goes down
  // FEM tip compliance along z (unit downward load of the plane's reaction: +z on the rod).
  const RodModel model = StraightRod(10);
  LinearRod rod;
  ASSERT_TRUE(LinearRod::Create(model, LinearSolverKind::kBlockCholesky, &rod).ok());
  LinearRodWorkspace ws = rod.MakeWorkspace();
  RodSolution sol;
  sol.Resize(model.num_nodes);
  NodalLoads unit;
  unit.Resize(model.num_nodes);
  unit.SetZero();
  unit.force_n.back() = Eigen::Vector3d::UnitZ();
  const Pose handle = HandleAt(Eigen::Vector3d::Zero(), rotation);
  rod.Solve(handle, unit, &ws, &sol, LinearSolveOptions{});
  const double c_rod = sol.tip_displacement_m.z();  // m/N
  ASSERT_GT(c_rod, 0.0);
  const double k_rod = 1.0 / c_rod;
  // The plane z = z_tip + r - delta under the tip: delta = 0.1 mm of unloaded penetration.
  const Eigen::Vector3d tip = rotation * Eigen::Vector3d(kLength, 0, 0);
  const double delta = 0.1e-3;
  Pose grid;
  grid.position_m = Eigen::Vector3d(tip.x() - 5e-3, -5e-3, tip.z() - kRadius + delta);
  TablePrinter table("K/k_rod  force (N)  closed form (N)  rel. error  sweeps");
  for (const double ratio : {1e-3, 1e-1, 1.0, 1e1, 1e3, 1e6}) {
    SCOPED_TRACE(ratio);
    ContactMaterial material;
    material.stiffness_n_per_m = ratio * k_rod;
    Scene s;
    MakeScene(10, test::FlatGrid(20, 0.5e-3), grid, material, RawDef(), &s);
    for (int tick = 0; tick < 30; ++tick) s.step.Step(handle, s.no_loads, kDt, &s.out);
    ASSERT_TRUE(s.out.solve.converged);
    const double expected = delta / (c_rod + 1.0 / material.stiffness_n_per_m);
    const double force = s.out.handle_force_n.z();  // the plane pushes the rod, and it the handle, up
    // Tolerance: the linear solve's backward error (~1e-15) times the condition (~1e8 at 10
    // elements) bounds the FEM part; PGS stops at 1e-13 relative.
    EXPECT_NEAR(force, expected, 1e-9 * expected);
    table.Row("%8.0e  %9.4e  %15.4e  %10.2e  %6d", ratio, force, expected,
              std::abs(force - expected) / expected, s.out.solve.sweeps);
  }
}

// Slides the tilted rod's pressed tip across a box's top edge (and, diagonally, over its corner)
// at 10 mm/s. The normal at a feature turns continuously (capsule_mesh_query.h: |dn| <= 2 |dx| / d
// per tick for an axis point moving by dx at distance d from the surface), so the raw handle force
// direction turns by less than that bound per tick, and the filtered force by less again.
TEST(RodContactStep, SlidingOverEdgeAndVertexTurnsForceWithinBound) {
  const double tilt = 30.0 * M_PI / 180.0;
  const Eigen::Matrix3d rotation =
      Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Vector3d tip = rotation * Eigen::Vector3d(kLength, 0, 0);
  const double half = 2e-3;  // box 4 x 4 x 4 mm at the origin
  const double press = 0.05e-3;
  TablePrinter table("feature  ticks  max raw turn (rad)  bound (rad)  max filtered turn");
  for (const bool corner : {false, true}) {
    SCOPED_TRACE(corner ? "corner" : "edge");
    ContactMaterial material;
    material.stiffness_n_per_m = 500.0;
    RodContactStepDef def;  // default filter: critically damped 30 Hz
    Scene s;
    MakeScene(10, test::Box(Eigen::Vector3d(half, half, half)), Pose{}, material, def, &s);
    // Unloaded tip 0.05 mm below the top face, 1 mm inside the edge x = +half (and y = +half for
    // the corner path, moving diagonally).
    const Eigen::Vector3d dir =
        corner ? Eigen::Vector3d(1, 1, 0).normalized() : Eigen::Vector3d::UnitX();
    const Eigen::Vector3d start_tip = Eigen::Vector3d(half, corner ? half : 0.0, half + kRadius -
                                                      press) - 1e-3 * dir;
    const double step = 1e-5;  // 10 um per tick = 10 mm/s
    Eigen::Vector3d last_raw = Eigen::Vector3d::Zero(), last_filtered = Eigen::Vector3d::Zero();
    double max_raw = 0.0, max_filtered = 0.0, max_bound_ratio = 0.0, bound_at_max = 0.0;
    int ticks_touching = 0;
    for (int tick = 0; tick < 250; ++tick) {  // 2.5 mm: over the edge and off it
      const Eigen::Vector3d tip_target = start_tip + step * tick * dir;
      s.step.Step(HandleAt(tip_target - tip, rotation), s.no_loads, kDt, &s.out);
      const Eigen::Vector3d raw = s.out.solve.handle_force_n;
      const Eigen::Vector3d filtered = s.out.handle_force_n;
      // Compare directions only while the force is well defined (above 1 mN).
      if (raw.norm() > 1e-3 && last_raw.norm() > 1e-3) {
        ++ticks_touching;
        const double turn = std::acos(std::clamp(raw.normalized().dot(last_raw.normalized()), -1.0, 1.0));
        // Bound of the file comment with d the smallest axis distance among this tick's contacts
        // and dx the handle step (the rod's deflection changes add to the axis motion: factor 2).
        double d = kRadius;
        for (const RodContact& c : s.out.contacts) {
          if (c.penetration_depth_m > 0.0) d = std::min(d, kRadius - c.penetration_depth_m);
        }
        const double bound = 2.0 * (2.0 * step) / d;
        if (turn / bound > max_bound_ratio) {
          max_bound_ratio = turn / bound;
          bound_at_max = bound;
        }
        EXPECT_LE(turn, bound) << "tick " << tick;
        max_raw = std::max(max_raw, turn);
      }
      if (filtered.norm() > 1e-3 && last_filtered.norm() > 1e-3) {
        max_filtered = std::max(
            max_filtered,
            std::acos(std::clamp(filtered.normalized().dot(last_filtered.normalized()), -1.0, 1.0)));
      }
      last_raw = raw;
      last_filtered = filtered;
    }
    EXPECT_GT(ticks_touching, 100);
    EXPECT_LE(max_filtered, max_raw);
    table.Row("%-7s  %5d  %18.3e  %11.3e  %17.3e", corner ? "corner" : "edge", ticks_touching,
              max_raw, bound_at_max, max_filtered);
  }
}

// The contact tick allocates nothing and repeats bit for bit.
TEST(RodContactStep, TickAllocatesNothingAndRepeatsBitForBit) {
  const Eigen::Matrix3d rotation =
      Eigen::AngleAxisd(30.0 * M_PI / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Vector3d tip = rotation * Eigen::Vector3d(kLength, 0, 0);
  ContactMaterial material;
  material.stiffness_n_per_m = 800.0;
  material.damping_n_s_per_m = 0.5;
  material.mu_static = 0.4;
  material.mu_dynamic = 0.3;
  auto run = [&](std::vector<double>* trace, long* allocations) {
    Scene s;
    MakeScene(10, test::Icosphere(3, 5e-3), Pose{}, material, RodContactStepDef{}, &s);
    *allocations = 0;
    for (int tick = 0; tick < 300; ++tick) {
      const double a = 0.002 * tick;
      const double x = 3e-3 * std::sin(a), y = 2e-3 * std::cos(a);
      // The unloaded tip 0.1 mm inside the sphere's surface.
      const Eigen::Vector3d target(x, y, std::sqrt(25e-6 - x * x - y * y) + kRadius - 1e-4);
      const Pose handle = HandleAt(target - tip, rotation);
      const long n = pliant::test::CountAllocations([&] { s.step.Step(handle, s.no_loads, kDt, &s.out); });
      if (tick > 0) *allocations += n;  // the first Collide reserves the contact list
      for (int k = 0; k < 3; ++k) trace->push_back(s.out.handle_force_n[k]);
    }
  };
  std::vector<double> a, b;
  long alloc_a = 0, alloc_b = 0;
  run(&a, &alloc_a);
  run(&b, &alloc_b);
  EXPECT_EQ(alloc_a, 0);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) ASSERT_EQ(a[i], b[i]) << i;
  double peak = 0.0;
  for (const double v : a) peak = std::max(peak, std::abs(v));
  EXPECT_GT(peak, 1e-3);  // the rod did touch the sphere
}

// Triangle budget against force error: the FDI 36 molar crown (5,588 triangles) baked to 2,000, 1,000
// and 500 triangles, the explorer's tip pressed 0.1 mm along the outward normal at 24 surface points
// spread over the crown. A penalty contact's force moves by at most K times the surface's
// displacement, which the bake bounds by its Hausdorff error: |F_budget - F_full| <= K (H + tol)
// with tol the Hausdorff bound's own tolerance. Prints the measured errors (docs/ACCURACY.md).
TEST(RodContactStep, TriangleBudgetForceErrorIsBoundedByStiffnessTimesHausdorff) {
  namespace fs = std::filesystem;
  const fs::path file = fs::path(PLIANT_SHARED_MESH_DIR) / "molar_crown_fdi36.obj";
  if (!fs::exists(file)) GTEST_SKIP() << file << " not found";
  MeshImportOptions import;
  import.unit_scale_m = 1e-3;
  std::vector<TriangleMesh> meshes;
  ASSERT_TRUE(ImportMesh(file.string(), import, &meshes, nullptr).ok());
  const TriangleMesh& full = meshes[0];
  // Press points: every 233rd vertex (24 of 5,588), pressed along its pseudo-normal.
  std::vector<Eigen::Vector3d> points, normals;
  for (int v = 0; v < full.num_vertices() && points.size() < 24; v += 233) {
    points.push_back(full.vertices_m[v]);
    normals.push_back(full.vertex_normals[v]);
  }
  ContactMaterial material;
  material.stiffness_n_per_m = 1000.0;
  // Steady contact force of the rod pressed at each point into `mesh`.
  auto forces = [&](const TriangleMesh& mesh) {
    std::vector<double> out;
    for (size_t k = 0; k < points.size(); ++k) {
      Scene s;
      MakeScene(10, mesh, Pose{}, material, RawDef(), &s);
      // The rod arrives along -normal: its axis (handle x) is -normal.
      const Eigen::Matrix3d rotation =
          Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitX(), -normals[k]).toRotationMatrix();
      const Eigen::Vector3d tip_target = points[k] + (kRadius - 0.1e-3) * normals[k];
      const Pose handle = HandleAt(tip_target - kLength * (-normals[k]), rotation);
      for (int tick = 0; tick < 20; ++tick) s.step.Step(handle, s.no_loads, kDt, &s.out);
      out.push_back(s.out.handle_force_n.norm());
    }
    return out;
  };
  const std::vector<double> reference = forces(full);
  double reference_mean = 0.0;
  for (const double f : reference) reference_mean += f / reference.size();
  TablePrinter table("triangles  hausdorff (um)  max |dF| (mN)  bound K(H+tol) (mN)  mean |dF| (mN)");
  table.Row("%9d  full mesh, mean force %.3f mN", full.num_triangles(), reference_mean * 1e3);
  for (const int budget : {2000, 1000, 500}) {
    SCOPED_TRACE(budget);
    BakeOptions options;
    options.max_triangles = budget;
    options.hausdorff_tolerance_fraction = 1e-3;  // 16 um on the crown: keeps the bake under a second
    TriangleMesh baked;
    BakeReport report;
    ASSERT_TRUE(BakeMesh(full, options, &baked, &report).ok());
    const std::vector<double> f = forces(baked);
    double worst = 0.0, mean = 0.0;
    for (size_t k = 0; k < f.size(); ++k) {
      const double df = std::abs(f[k] - reference[k]);
      worst = std::max(worst, df);
      mean += df / f.size();
    }
    const double bound =
        material.stiffness_n_per_m * (report.hausdorff_error_m + report.hausdorff_tolerance_m);
    EXPECT_LE(worst, bound);
    table.Row("%9d  %14.1f  %13.3f  %19.3f  %14.3f", report.triangles,
              report.hausdorff_error_m * 1e6, worst * 1e3, bound * 1e3, mean * 1e3);
  }
}


/// A V-shaped cantilever of stainless wire: from the clamp down to the kink node at
/// (half_length, 0, -sag), then back up to (2 half_length, 0, 0); `elements` split evenly, so the
/// kink is node elements / 2.
RodModel KinkedRod(int elements, double half_length, double sag) {
  RodDef def;
  def.shape.kind = RestShapeDef::Kind::kPolyline;
  def.shape.points_m = {Eigen::Vector3d::Zero(), Eigen::Vector3d(half_length, 0.0, -sag),
                        Eigen::Vector3d(2.0 * half_length, 0.0, 0.0)};
  def.section.radius_base_m = def.section.radius_tip_m = kRadius;
  def.material = StainlessSteelMaterial();
  def.elements = elements;
  def.torsion = TorsionMode::kOn;
  RodModel m;
  EXPECT_TRUE(CompileRod(def, &m).ok());
  return m;
}

/// MakeScene for a given rod model.
void MakeSceneOf(const RodModel& model, TriangleMesh mesh, const Pose& object_pose,
                 const ContactMaterial& material, const RodContactStepDef& def, Scene* s) {
  s->model = model;
  ASSERT_TRUE(LinearRod::Create(s->model, LinearSolverKind::kBlockCholesky, &s->rod).ok());
  ASSERT_TRUE(MakeCollisionBody(std::move(mesh), true, &s->body).ok());
  CollisionObject object;
  object.body = &s->body;
  object.pose = object_pose;
  object.material = material;
  const Status st = RodContactStep::Create(s->rod, {object}, def, &s->step);
  ASSERT_TRUE(st.ok()) << st.message();
  s->out = s->step.MakeOutput();
  s->no_loads.Resize(s->model.num_nodes);
  s->no_loads.SetZero();
}

/// Compliance (m/N) of `model` at node `node` along +z: an independent solve with a unit load.
double NodeComplianceZ(const RodModel& model, int node, const Pose& handle) {
  LinearRod rod;
  EXPECT_TRUE(LinearRod::Create(model, LinearSolverKind::kBlockCholesky, &rod).ok());
  LinearRodWorkspace ws = rod.MakeWorkspace();
  RodSolution sol;
  sol.Resize(model.num_nodes);
  NodalLoads unit;
  unit.Resize(model.num_nodes);
  unit.SetZero();
  unit.force_n[node] = Eigen::Vector3d::UnitZ();
  rod.Solve(handle, unit, &ws, &sol, LinearSolveOptions{});
  return sol.node_position_m[node].z() - (handle.rotation * model.rest_position_m[node]).z() -
         handle.position_m.z();
}

// The kink node of a V-shaped rod (10 elements, 10 mm arms sagging 1 mm: an 11.4 degree kink)
// pressed 0.1 mm (unloaded) into a flat mesh. Both elements at the kink find the node as their
// closest point; the collider keeps one contact (rod_collision.h, design note 7a), so the force is
// the series spring of ONE penalty spring, F = delta / (c + 1/K) with c the FEM compliance at the
// node, at K/k = 0.1, 1 and 10 (two coincident springs would give delta / (c + 1/(2K)): 9 %, 33 %
// and 48 % more). Tolerance as in the stiffness sweep (1e-9 relative: solve round-off times
// condition, PGS stopping at 1e-13).
TEST(RodContactStep, KinkNodePressedOnPlaneGivesTheSeriesSpringOfOneContact) {
  const double half = 10e-3, sag = 1e-3, delta = 0.1e-3;
  const RodModel model = KinkedRod(10, half, sag);
  const int kink = 5;
  ASSERT_NEAR(model.rest_position_m[kink].z(), -sag, 1e-15);
  const Pose handle = HandleAt(Eigen::Vector3d::Zero(), Eigen::Matrix3d::Identity());
  const double c = NodeComplianceZ(model, kink, handle);
  ASSERT_GT(c, 0.0);
  // The plane z = -sag - r + delta, the kink over a face interior (a quarter cell off the grid).
  Pose grid;
  grid.position_m =
      Eigen::Vector3d(half - 5e-3 + 0.125e-3, -5e-3 + 0.125e-3, -sag - kRadius + delta);
  for (const double ratio : {0.1, 1.0, 10.0}) {
    SCOPED_TRACE(ratio);
    ContactMaterial material;
    material.stiffness_n_per_m = ratio / c;
    Scene s;
    MakeSceneOf(model, test::FlatGrid(20, 0.5e-3), grid, material, RawDef(), &s);
    for (int tick = 0; tick < 30; ++tick) s.step.Step(handle, s.no_loads, kDt, &s.out);
    ASSERT_TRUE(s.out.solve.converged);
    ASSERT_EQ(s.out.contacts.size(), 1u);
    EXPECT_EQ(s.out.collision.merged_node_contacts, 1);
    EXPECT_LE((s.out.contacts[0].point_on_rod_m - s.out.solve.rod.node_position_m[kink]).norm(),
              1e-6);  // at the (deflected) kink node: within the predictor's step
    const double expected = delta / (c + 1.0 / material.stiffness_n_per_m);
    EXPECT_NEAR(s.out.handle_force_n.z(), expected, 1e-9 * expected);
  }
}

// The V-shaped rod (kink 1 mm below its ends) slid lengthwise over the top of a sphere (an
// icosphere of radius 5 mm, 1,280 faces) at 10 mm/s, 0.1 mm (unloaded) into it at the top: the
// contact runs along arm 1, over the kink node (where both elements' closest point is the node)
// and along arm 2. There is one local closest point along the rod at every tick, so one contact
// (design note 7 of rod_collision.h: the neighbour's end contact at the node is redundant), and the
// force is continuous: with F = k_s delta (k_s = K k/(K + k) <= K the series stiffness at the
// contact, delta the unloaded penetration, 1-Lipschitz in the handle's position) a handle step dx
// changes |F| by at most K dx + delta |dk_s| <= K dx + 3 |F| dx / s (k_s = 1/(c + 1/K), the
// cantilever compliance c ~ s^3 / 3EI at arc length s changes by dc = 3 c ds / s, with ds <= dx
// along the rod). Measured: max |dF| = 0.056 of the bound; with only coincident node contacts
// merged (design note 7a without 7b) the exits of the kink's stretch jumped by 1.4 times it
// (0.0285 N at K dx = 0.02 N), and with no merge two contacts pressed near the kink throughout.
TEST(RodContactStep, KinkedRodSlidingOverSphereGivesOneContactAndAContinuousForce) {
  const double half = 10e-3, sag = 1e-3, radius = 5e-3;
  const RodModel model = KinkedRod(10, half, sag);
  ContactMaterial material;
  material.stiffness_n_per_m = 2000.0;
  Scene s;
  MakeSceneOf(model, test::Icosphere(3, radius), Pose{}, material, RawDef(), &s);
  const double step = 1e-5;  // 10 um per tick
  // The kink 0.1 mm into the sphere's top (z = radius) when the handle is at x = -half.
  const double z = radius - 0.1e-3 + kRadius + sag;
  double last = -1.0, max_change = 0.0, max_ratio = 0.0;
  int touching = 0;
  bool on_arm1 = false, on_arm2 = false;  // the contact on element 4, on element 5
  for (int tick = 0; tick <= 300; ++tick) {  // the kink from 1.5 mm before the top to 1.5 mm past
    const double x = -half - 1.5e-3 + step * tick;
    s.step.Step(HandleAt(Eigen::Vector3d(x, 0.0, z), Eigen::Matrix3d::Identity()), s.no_loads,
                kDt, &s.out);
    ASSERT_TRUE(s.out.solve.converged) << "tick " << tick;
    int pressing = 0;
    double s_min = 2.0 * half;
    for (std::size_t i = 0; i < s.out.contacts.size(); ++i) {
      if (s.out.solve.contacts[i].normal_force_n <= 0.0) continue;
      ++pressing;
      s_min = std::min(s_min, s.out.contacts[i].arc_length_m);
      on_arm1 = on_arm1 || s.out.contacts[i].element == 4;
      on_arm2 = on_arm2 || s.out.contacts[i].element == 5;
    }
    EXPECT_LE(pressing, 1) << "tick " << tick;
    const double f = s.out.handle_force_n.norm();
    if (pressing > 0) ++touching;
    if (last >= 0.0 && pressing > 0) {
      const double bound = material.stiffness_n_per_m * step + 3.0 * f * step / s_min;
      max_change = std::max(max_change, std::abs(f - last));
      max_ratio = std::max(max_ratio, std::abs(f - last) / bound);
      EXPECT_LE(std::abs(f - last), bound) << "tick " << tick;
    }
    last = f;
  }
  EXPECT_GT(touching, 200);
  EXPECT_TRUE(on_arm1 && on_arm2);  // the contact did pass the kink node
  TablePrinter table("ticks touching  max |dF| (N)  max |dF| / bound");
  table.Row("%14d  %12.4e  %16.3f", touching, max_change, max_ratio);
}

}  // namespace
}  // namespace pliant::core
