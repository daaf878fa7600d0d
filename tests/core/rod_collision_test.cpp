// Rod-against-scene collision: contacts per element against closed forms (flat grid, V-groove),
// continuity of the normal while sliding over convex edges and vertices, thin walls (coherence and
// the swept test), one-sided open surfaces, the broad phase, object poses, capacities, zero
// allocations, determinism and a real molar crown.

#include "pliant/core/rod_collision.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "allocation_count.h"
#include "pliant/core/mesh_import.h"
#include "pliant/core/rod_model.h"
#include "procedural_meshes.h"
#include "test_tolerance.h"

namespace pliant::core {
namespace {

using test::Box;
using test::StraightRod;
using test::FlatGrid;
using test::Icosphere;

constexpr double kMm = 1e-3;
constexpr double kPi = 3.14159265358979323846;

// Tolerances. Depths and points come from closest points of millimetre coordinates: a few ulps of
// 1e-2 m is ~1e-17 m; 1e-15 m leaves two orders of margin. Unit normals: a few ulps of 1 (the
// closest-point direction divides a difference of ~1e-4 m carrying ~1e-18 m of round-off).
constexpr double kDepthTol = 1e-15;
constexpr double kNormalTol = 1e-12;

// Moves every node of `rod` by `step`.
void Translate(RodCapsules* rod, const Eigen::Vector3d& step) {
  for (auto& x : rod->node_position_m) x += step;
}

// Bodies and the objects that place them.
struct Scene {
  std::vector<std::unique_ptr<CollisionBody>> bodies;
  std::vector<CollisionObject> objects;

  void Add(TriangleMesh mesh, bool closed, const Pose& pose = Pose()) {
    bodies.push_back(std::make_unique<CollisionBody>());
    ASSERT_TRUE(MakeCollisionBody(std::move(mesh), closed, bodies.back().get()).ok());
    CollisionObject o;
    o.body = bodies.back().get();
    o.pose = pose;
    objects.push_back(o);
  }
};

RodCollider MakeCollider(int elements, int objects, const RodCollisionOptions& options = {}) {
  RodCollider c;
  EXPECT_TRUE(c.Reset(elements, objects, options).ok());
  return c;
}

// Two planar walls through the x axis rising at +-alpha from the horizontal (a V-groove opening
// upward), n_x x n_s cells of hx x hs each, normals into the groove; the bottom line is shared.
TriangleMesh VGroove(double alpha, int nx, int ns, double hx, double hs) {
  std::vector<Eigen::Vector3d> v;
  std::vector<Eigen::Vector3i> f;
  // Vertex (i, j, side): side +1 wall A (y > 0), -1 wall B; j = 0 is the shared bottom line.
  auto id = [&](int i, int j, int side) {
    if (j == 0) return i;
    return (nx + 1) + ((side > 0 ? 0 : 1) * ns + (j - 1)) * (nx + 1) + i;
  };
  for (int i = 0; i <= nx; ++i) v.emplace_back(i * hx, 0.0, 0.0);
  for (int side : {1, -1}) {
    for (int j = 1; j <= ns; ++j) {
      for (int i = 0; i <= nx; ++i) {
        v.emplace_back(i * hx, side * j * hs * std::cos(alpha), j * hs * std::sin(alpha));
      }
    }
  }
  for (int side : {1, -1}) {
    for (int j = 0; j < ns; ++j) {
      for (int i = 0; i < nx; ++i) {
        const int p = id(i, j, side), q = id(i + 1, j, side), r = id(i + 1, j + 1, side),
                  s = id(i, j + 1, side);
        if (side > 0) {
          f.emplace_back(p, q, r);
          f.emplace_back(p, r, s);
        } else {
          f.emplace_back(p, r, q);
          f.emplace_back(p, s, r);
        }
      }
    }
  }
  TriangleMesh mesh;
  EXPECT_TRUE(MakeTriangleMesh(v, f, &mesh).ok());
  return mesh;
}

TEST(RodCollision, MakeRodCapsulesInterpolatesALinearTaperExactly) {
  RodDef d;
  d.shape.length_m = 0.02;
  d.section.radius_base_m = 0.0006;
  d.section.radius_tip_m = 0.0001;
  d.material = StainlessSteelMaterial();
  d.elements = 7;
  RodModel m;
  ASSERT_TRUE(CompileRod(d, &m).ok());
  const RodCapsules rod = MakeRodCapsules(m);
  ASSERT_EQ(rod.node_position_m.size(), 8u);
  ASSERT_EQ(rod.radius_a_m.size(), 7u);
  for (int e = 0; e < 7; ++e) {
    // Node radius of a linear taper; 1e-15 relative is a few ulps of the interpolation.
    auto exact = [&](int node) { return 0.0006 - 0.0005 * m.node_arc_length_m[node] / 0.02; };
    EXPECT_NEAR(rod.radius_a_m[e], exact(e), 1e-15 * 0.0006) << e;
    EXPECT_NEAR(rod.radius_b_m[e], exact(e + 1), 1e-15 * 0.0006) << e;
    EXPECT_EQ(rod.node_position_m[e], m.rest_position_m[e]);
  }
  EXPECT_EQ(rod.node_arc_length_m, m.node_arc_length_m);
}

TEST(RodCollision, BadInputIsRejectedWithTheFieldNamed) {
  CollisionBody body;
  const Status s = MakeCollisionBody(TriangleMesh(), true, &body);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("MakeCollisionBody"), std::string::npos) << s.message();
  RodCollider c;
  RodCollisionOptions o;
  o.max_contacts_per_element = 0;
  EXPECT_NE(c.Reset(3, 1, o).message().find("max_contacts_per_element"), std::string::npos);
  o = RodCollisionOptions();
  o.margin_m = -1e-4;
  EXPECT_NE(c.Reset(3, 1, o).message().find("margin_m"), std::string::npos);
  EXPECT_NE(c.Reset(0, 1, RodCollisionOptions()).message().find("num_elements"), std::string::npos);
  // A rod that does not match Reset, or a NaN node, gives no contacts and says so.
  Scene scene;
  scene.Add(FlatGrid(4, kMm), true);
  ASSERT_TRUE(c.Reset(3, 1, RodCollisionOptions()).ok());
  RodCapsules rod = StraightRod({kMm, kMm, 0.1 * kMm}, {3 * kMm, 2 * kMm, 0.1 * kMm}, 2, 0.3 * kMm);
  std::vector<RodContact> contacts;
  RodCollisionStats st;
  c.Collide(scene.objects, rod, &contacts, &st);
  EXPECT_TRUE(st.rejected_input);
  EXPECT_TRUE(contacts.empty());
  rod = StraightRod({kMm, kMm, 0.1 * kMm}, {3 * kMm, 2 * kMm, 0.1 * kMm}, 3, 0.3 * kMm);
  rod.node_position_m[1].x() = std::nan("");
  c.Collide(scene.objects, rod, &contacts, &st);
  EXPECT_TRUE(st.rejected_input);
  EXPECT_TRUE(contacts.empty());
}

TEST(RodCollision, CapsuleOnFlatGridGivesOneContactPerElementWithExactDepth) {
  // A 5-element rod at height z over the plane z = 0 (solid below), not aligned with the grid:
  // every element touches several triangles, yet gives one contact, depth r - z, normal +z.
  Scene scene;
  scene.Add(FlatGrid(20, kMm), true);
  const double r = 0.3 * kMm, z = 0.2 * kMm;
  RodCapsules rod = StraightRod({3.3 * kMm, 4.1 * kMm, z}, {15.2 * kMm, 9.7 * kMm, z}, 5, r);
  RodCollider c = MakeCollider(5, 1);
  std::vector<RodContact> contacts;
  RodCollisionStats st;
  c.Collide(scene.objects, rod, &contacts, &st);
  ASSERT_EQ(contacts.size(), 5u);
  for (int e = 0; e < 5; ++e) {
    const RodContact& k = contacts[e];
    EXPECT_EQ(k.element, e);
    EXPECT_NEAR(k.penetration_depth_m, r - z, kDepthTol);
    EXPECT_LE((k.normal - Eigen::Vector3d::UnitZ()).norm(), kNormalTol);
    EXPECT_NEAR(k.point_on_mesh_m.z(), 0.0, kDepthTol);
    EXPECT_NEAR(k.point_on_rod_m.z(), z, kDepthTol);
    EXPECT_FALSE(k.swept);
    EXPECT_FALSE(k.persisted);
    EXPECT_GT(k.key, 0u);
  }
  EXPECT_EQ(st.element_queries, 5);
  // Tilted: each element's contact is at its lower end, depth r - z(end).
  rod = StraightRod({3.3 * kMm, 4.1 * kMm, 0.05 * kMm}, {15.2 * kMm, 9.7 * kMm, 0.25 * kMm}, 5, r);
  c.Collide(scene.objects, rod, &contacts, &st);
  ASSERT_EQ(contacts.size(), 5u);
  for (int e = 0; e < 5; ++e) {
    EXPECT_NEAR(contacts[e].segment_t, 0.0, 1e-12);
    EXPECT_NEAR(contacts[e].penetration_depth_m, r - rod.node_position_m[e].z(), kDepthTol);
    EXPECT_LE((contacts[e].normal - Eigen::Vector3d::UnitZ()).norm(), kNormalTol);
  }
}

TEST(RodCollision, RodInVGrooveGetsTwoContactsWithClosedFormNormalsAndDepths) {
  // Walls at +-alpha through the x axis; an axis at (y0, h) has distance h cos(alpha) -+ y0
  // sin(alpha) to wall A (y > 0) / B, normals (0, -+sin(alpha), cos(alpha)).
  for (double alpha_deg : {30.0, 45.0, 60.0}) {
    const double alpha = alpha_deg * kPi / 180.0;
    Scene scene;
    scene.Add(VGroove(alpha, 10, 6, kMm, 0.5 * kMm), false);
    const double r = 0.3 * kMm, h = 0.32 * kMm, y0 = 0.04 * kMm;
    const RodCapsules rod = StraightRod({2.1 * kMm, y0, h}, {7.9 * kMm, y0, h}, 3, r);
    RodCollider c = MakeCollider(3, 1);
    std::vector<RodContact> contacts;
    c.Collide(scene.objects, rod, &contacts, nullptr);
    ASSERT_EQ(contacts.size(), 6u) << alpha_deg;
    const Eigen::Vector3d na(0, -std::sin(alpha), std::cos(alpha));
    const Eigen::Vector3d nb(0, std::sin(alpha), std::cos(alpha));
    const double da = r - (h * std::cos(alpha) - y0 * std::sin(alpha));
    const double db = r - (h * std::cos(alpha) + y0 * std::sin(alpha));
    for (int e = 0; e < 3; ++e) {
      // Nearest (deepest) first: wall A, then wall B.
      const RodContact& a = contacts[2 * e];
      const RodContact& b = contacts[2 * e + 1];
      EXPECT_EQ(a.element, e);
      EXPECT_EQ(b.element, e);
      EXPECT_LE((a.normal - na).norm(), kNormalTol) << alpha_deg;
      EXPECT_LE((b.normal - nb).norm(), kNormalTol) << alpha_deg;
      EXPECT_NEAR(a.penetration_depth_m, da, kDepthTol) << alpha_deg;
      EXPECT_NEAR(b.penetration_depth_m, db, kDepthTol) << alpha_deg;
      EXPECT_NE(a.key, b.key);
    }
  }
}

// ---- force shading (design note, 9) --------------------------------------------------------

// The contacts of `rod` against `scene` with force shading on or off.
std::vector<RodContact> CollideShaded(const Scene& scene, const RodCapsules& rod, bool shading) {
  RodCollisionOptions o;
  o.force_shading = shading;
  RodCollider c = MakeCollider(static_cast<int>(rod.radius_a_m.size()),
                               static_cast<int>(scene.objects.size()), o);
  std::vector<RodContact> contacts;
  c.Collide(scene.objects, rod, &contacts, nullptr);
  return contacts;
}

TEST(ForceShading, AShallowCreaseGivesTheInterpolatedNormalInClosedForm) {
  // A V-groove whose walls rise at alpha = 3.75 degrees (the vessel wall's crease): every vertex
  // is smooth, the bottom line's pseudo-normal is +z and the other lines' the wall normal, so on
  // the first row of cells (0 <= s <= hs from the bottom along wall A) the shaded normal is
  // normalize((1 - s/hs) z + (s/hs) n_A) in closed form, s = y0 cos(alpha) + h sin(alpha) for an
  // axis at (y0, h). The exact normal is n_A or n_B, so it jumps by 2 sin(alpha) in y where the
  // axis crosses the bisector y = 0; shaded, the jump is (s/hs) of that.
  const double alpha = 3.75 * kPi / 180.0, hs = 0.5 * kMm;
  Scene scene;
  scene.Add(VGroove(alpha, 10, 6, kMm, hs), false);
  EXPECT_EQ(std::count(scene.bodies[0]->smooth_vertex.begin(), scene.bodies[0]->smooth_vertex.end(), 1),
            static_cast<long>(scene.bodies[0]->mesh.vertices_m.size()));
  const double r = 0.35 * kMm, h = 0.32 * kMm;
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  double exact_jump = 0.0, shaded_jump = 0.0;
  for (double y0 : {-0.04 * kMm, -1e-7, 1e-7, 0.04 * kMm}) {
    SCOPED_TRACE(y0);
    const RodCapsules rod = StraightRod({2.1 * kMm, y0, h}, {7.9 * kMm, y0, h}, 1, r);
    const std::vector<RodContact> exact = CollideShaded(scene, rod, false);
    const std::vector<RodContact> shaded = CollideShaded(scene, rod, true);
    ASSERT_EQ(exact.size(), 1u);
    ASSERT_EQ(shaded.size(), 1u);
    const double side = y0 > 0.0 ? 1.0 : -1.0;  // wall A (y > 0) or B
    const Eigen::Vector3d n_wall(0, -side * std::sin(alpha), std::cos(alpha));
    const double d = h * std::cos(alpha) - std::abs(y0) * std::sin(alpha);
    EXPECT_LE((exact[0].normal - n_wall).norm(), kNormalTol);
    EXPECT_NEAR(exact[0].penetration_depth_m, r - d, kDepthTol);
    const double s = std::abs(y0) * std::cos(alpha) + h * std::sin(alpha);
    ASSERT_LT(s, hs);
    const Eigen::Vector3d n_s = ((1.0 - s / hs) * z + (s / hs) * n_wall).normalized();
    EXPECT_LE((shaded[0].normal - n_s).norm(), kNormalTol);
    // The shaded plane through the same mesh point: depth r - n_s . (x - c), x - c = d n_wall.
    EXPECT_LE((shaded[0].point_on_mesh_m - exact[0].point_on_mesh_m).norm(), kDepthTol);
    EXPECT_NEAR(shaded[0].penetration_depth_m, r - d * n_s.dot(n_wall), kDepthTol);
    EXPECT_NEAR(shaded[0].penetration_depth_m,
                r - n_s.dot(shaded[0].point_on_rod_m - shaded[0].point_on_mesh_m), kDepthTol);
    if (std::abs(y0) < 1e-6) {
      exact_jump = std::max(exact_jump, 2.0 * std::abs(exact[0].normal.y()));
      shaded_jump = std::max(shaded_jump, 2.0 * std::abs(shaded[0].normal.y()));
    }
  }
  // Across the bisector: 2 sin(alpha) = 0.131 exact, 2 (s/hs) sin(alpha) = 0.0055 shaded.
  EXPECT_NEAR(exact_jump, 2.0 * std::sin(alpha), 1e-8);
  EXPECT_LT(shaded_jump, 0.05 * exact_jump);
}

TEST(ForceShading, FlatPatchesAndSharpEdgesKeepTheExactContact) {
  const double r = 0.3 * kMm;
  // A flat grid: every vertex pseudo-normal is the face normal, so shading changes nothing but
  // round-off. A tilted element, one contact per element.
  {
    Scene scene;
    scene.Add(FlatGrid(20, 0.5 * kMm), false);
    const RodCapsules rod = StraightRod({2 * kMm, 3 * kMm, 0.2 * kMm}, {7 * kMm, 4 * kMm, 0.35 * kMm}, 3, r);
    const std::vector<RodContact> exact = CollideShaded(scene, rod, false);
    const std::vector<RodContact> shaded = CollideShaded(scene, rod, true);
    ASSERT_EQ(exact.size(), shaded.size());
    ASSERT_FALSE(exact.empty());
    for (size_t i = 0; i < exact.size(); ++i) {
      EXPECT_LE((shaded[i].normal - exact[i].normal).norm(), kNormalTol) << i;
      EXPECT_NEAR(shaded[i].penetration_depth_m, exact[i].penetration_depth_m, kDepthTol) << i;
    }
  }
  // A box: its vertices are sharp (faces at 90 degrees), so a contact over a face keeps the face
  // normal, and one in an edge's region keeps the exact direction (x - c) / d around the edge.
  Scene scene;
  scene.Add(Box(Eigen::Vector3d(5 * kMm, 5 * kMm, 5 * kMm)), true);
  EXPECT_EQ(std::count(scene.bodies[0]->smooth_vertex.begin(), scene.bodies[0]->smooth_vertex.end(), 1), 0);
  for (double x : {4.0 * kMm, 5.1 * kMm}) {
    SCOPED_TRACE(x);
    const RodCapsules rod = StraightRod({x, -1 * kMm, 5 * kMm + 0.2 * kMm}, {x, 1 * kMm, 5 * kMm + 0.2 * kMm}, 1, r);
    const std::vector<RodContact> exact = CollideShaded(scene, rod, false);
    const std::vector<RodContact> shaded = CollideShaded(scene, rod, true);
    ASSERT_EQ(exact.size(), 1u);
    ASSERT_EQ(shaded.size(), 1u);
    EXPECT_EQ(exact[0].feature, x > 5 * kMm ? TriangleFeature::kEdge : TriangleFeature::kFace);
    EXPECT_LE((shaded[0].normal - exact[0].normal).norm(), kNormalTol);
    EXPECT_NEAR(shaded[0].penetration_depth_m, exact[0].penetration_depth_m, kDepthTol);
  }
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  EXPECT_FALSE(ShadedContactNormal(*scene.bodies[0], 0, TriangleFeature::kEdge, 0, Eigen::Vector3d::Zero(), &n));
  EXPECT_FALSE(ShadedContactNormal(*scene.bodies[0], 0, TriangleFeature::kVertex, 1, Eigen::Vector3d::Zero(), &n));
  EXPECT_FALSE(ShadedContactNormal(*scene.bodies[0], -1, TriangleFeature::kFace, 0, Eigen::Vector3d::Zero(), &n));
  // Off by default (ToolStepDef::force_shading, the tick's switch, defaults to false too).
  EXPECT_FALSE(RodCollisionOptions().force_shading);
}

// Slides a one-element rod along `path` (positions of its centre) and checks, per step: exactly
// one contact; normal change <= 2 |delta| / min(d, d_prev) (capsule_mesh_query.h) + 1e-10
// (round-off of the closest point, ~1e-13 m over d ~ 1e-4 m); depth change <= |delta| + 1e-15
// (the axis distance is 1-Lipschitz); the key never changes. Returns the largest normal change.
struct SlideResult {
  double worst_normal_change = 0.0;  // rad (chord of unit normals)
  double worst_bound_ratio = 0.0;    // change / (2 |delta| / d)
  double worst_depth_change = 0.0;   // m
  double total_turn = 0.0;           // angle between first and last normal (rad)
};
SlideResult Slide(const Scene& scene, const Eigen::Vector3d& axis_half, double r,
                  const std::vector<Eigen::Vector3d>& path) {
  RodCollider c = MakeCollider(1, 1);
  std::vector<RodContact> contacts;
  SlideResult out;
  RodContact prev;
  Eigen::Vector3d prev_center = path[0], first_normal = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < path.size(); ++i) {
    const RodCapsules rod = StraightRod(path[i] - axis_half, path[i] + axis_half, 1, r);
    c.Collide(scene.objects, rod, &contacts, nullptr);
    EXPECT_EQ(contacts.size(), 1u) << "step " << i;
    if (contacts.size() != 1) return out;
    const RodContact& k = contacts[0];
    const double d = r - k.penetration_depth_m;  // axis distance (outside)
    if (i == 0) {
      first_normal = k.normal;
    } else {
      const double delta = (path[i] - prev_center).norm();
      const double dprev = r - prev.penetration_depth_m;
      const double bound = 2.0 * delta / std::min(d, dprev);
      const double change = (k.normal - prev.normal).norm();
      EXPECT_LE(change, bound + 1e-10) << "step " << i;
      EXPECT_LE(std::abs(k.penetration_depth_m - prev.penetration_depth_m), delta + 1e-15)
          << "step " << i;
      EXPECT_EQ(k.key, prev.key) << "step " << i;
      out.worst_normal_change = std::max(out.worst_normal_change, change);
      out.worst_bound_ratio = std::max(out.worst_bound_ratio, change / bound);
      out.worst_depth_change = std::max(out.worst_depth_change,
                                        std::abs(k.penetration_depth_m - prev.penetration_depth_m));
    }
    prev = k;
    prev_center = path[i];
  }
  out.total_turn = std::acos(std::clamp(first_normal.dot(prev.normal), -1.0, 1.0));
  return out;
}

void PrintSlide(const char* name, const SlideResult& s, double step) {
  if (!test::PrintTables()) return;
  std::printf(
      "[slide] %s: step %.3g m, max normal change/step %.4g rad (%.3g of the bound "
      "2|delta|/d), max depth change/step %.3g m, total turn %.2f deg\n",
      name, step, s.worst_normal_change, s.worst_bound_ratio, s.worst_depth_change,
      s.total_turn * 180.0 / kPi);
}

TEST(RodCollision, SlidingOverConvexBoxEdgeGivesOneContactWithContinuousNormal) {
  // Box edge at x = z = 5 mm along y. A capsule parallel to the edge (the case where both faces'
  // closest points coincide on the edge and the pairs are not unique).
  Scene scene;
  scene.Add(Box(Eigen::Vector3d(5 * kMm, 5 * kMm, 5 * kMm)), true);
  const double r = 0.3 * kMm, h = 0.2 * kMm, step = 1e-6;
  const Eigen::Vector3d half(0, 1 * kMm, 0);
  // (a) Straight at height h over the top face, across the edge until the contact ends at
  //     dx = sqrt(r^2 - h^2) = 0.2236 mm.
  std::vector<Eigen::Vector3d> path;
  for (double x = 4.6 * kMm; x <= 5.22 * kMm; x += step)
    path.emplace_back(x, 0.1 * kMm, 5 * kMm + h);
  const SlideResult straight = Slide(scene, half, r, path);
  PrintSlide("box edge, straight", straight, step);
  EXPECT_GT(straight.total_turn, 0.8);  // atan(0.22 / 0.2) = 48 deg: it did go over the edge
  // (b) Around the edge at distance h, phi from -20 to 110 deg: normal (sin phi, 0, cos phi)
  //     exactly in the edge region, +z / +x on the faces; depth r - h throughout.
  path.clear();
  const double dphi = step / h;
  for (double phi = -20.0 * kPi / 180.0; phi <= 110.0 * kPi / 180.0; phi += dphi) {
    path.emplace_back(5 * kMm + h * std::sin(phi), 0.1 * kMm, 5 * kMm + h * std::cos(phi));
  }
  const SlideResult around = Slide(scene, half, r, path);
  PrintSlide("box edge, around", around, step);
  EXPECT_GT(around.total_turn, kPi / 2 - 1e-6);
  // Closed-form normal at a few angles.
  RodCollider c = MakeCollider(1, 1);
  std::vector<RodContact> contacts;
  for (double phi_deg : {10.0, 45.0, 80.0}) {
    const double phi = phi_deg * kPi / 180.0;
    const Eigen::Vector3d center(5 * kMm + h * std::sin(phi), 0.1 * kMm,
                                 5 * kMm + h * std::cos(phi));
    c.Collide(scene.objects, StraightRod(center - half, center + half, 1, r), &contacts, nullptr);
    ASSERT_EQ(contacts.size(), 1u);
    EXPECT_LE((contacts[0].normal - Eigen::Vector3d(std::sin(phi), 0, std::cos(phi))).norm(), 1e-9);
    EXPECT_NEAR(contacts[0].penetration_depth_m, r - h, 1e-12 * kMm);
  }
}

TEST(RodCollision, SlidingOverIcosphereVertexAndBoxCornerGivesOneContactWithContinuousNormal) {
  const double r = 0.3 * kMm, h = 0.1 * kMm, step = 1e-6;
  {
    // A short capsule tangent to the sphere at height h above vertex 0, sliding across it.
    Scene scene;
    scene.Add(Icosphere(3, 10 * kMm), true);
    const Eigen::Vector3d vertex = scene.bodies[0]->mesh.vertices_m[0];
    const Eigen::Vector3d n = vertex.normalized();
    const Eigen::Vector3d u = n.unitOrthogonal(), w = n.cross(u);
    std::vector<Eigen::Vector3d> path;
    for (double s = -0.8 * kMm; s <= 0.8 * kMm; s += step) path.push_back(vertex + h * n + s * u);
    const SlideResult res = Slide(scene, 0.2 * kMm * w, r, path);
    PrintSlide("icosphere vertex", res, step);
    EXPECT_GT(res.worst_normal_change, 0.0);
  }
  {
    // Box corner (5, 5, 5) mm: a capsule at height h over the top face moving diagonally across
    // the corner, axis horizontal and perpendicular to the motion.
    Scene scene;
    scene.Add(Box(Eigen::Vector3d(5 * kMm, 5 * kMm, 5 * kMm)), true);
    const Eigen::Vector3d corner(5 * kMm, 5 * kMm, 5 * kMm);
    const Eigen::Vector3d dir = Eigen::Vector3d(1, 1, 0).normalized();
    const Eigen::Vector3d across = Eigen::Vector3d(1, -1, 0).normalized();
    std::vector<Eigen::Vector3d> path;
    // The contact lasts while the distance to the corner sqrt(s^2 + h^2) <= r: s <= 0.2828 mm.
    for (double s = -0.6 * kMm; s <= 0.28 * kMm; s += step) {
      path.push_back(corner + s * dir + Eigen::Vector3d(0, 0, h));
    }
    // The axis stays short (0.1 mm) so the closest feature passes face -> corner vertex.
    const SlideResult res = Slide(scene, 0.05 * kMm * across, r, path);
    PrintSlide("box corner", res, step);
    EXPECT_GT(res.total_turn, 1.0);  // atan(0.28 / 0.1) = 70 deg
  }
}

// Moves a rod through a 1 mm wall (box x in [-0.5, 0.5] mm) along +x by `step` per tick until
// its leading point is 3 mm past the far face, and returns per tick the deepest contact's depth
// and the largest normal . x over the contacts (0 contacts: depth -1).
struct WallTick {
  int contacts = 0;
  double depth = -1.0;
  double max_normal_x = -2.0;
  bool swept = false, persisted = false;
  double lead_x = 0.0;
};
std::vector<WallTick> ThroughWall(bool broadside, double step, const RodCollisionOptions& options,
                                  int elements = 1) {
  Scene scene;
  scene.Add(Box(Eigen::Vector3d(0.5 * kMm, 5 * kMm, 5 * kMm)), true);
  const double r = 0.25 * kMm;
  RodCapsules rod = broadside ? StraightRod({-2.1 * kMm, -1 * kMm, 0.3 * kMm},
                                            {-2.1 * kMm, 1 * kMm, 0.3 * kMm}, elements, r)
                              : StraightRod({-4.1 * kMm, 0.2 * kMm, 0.3 * kMm},
                                            {-2.1 * kMm, 0.2 * kMm, 0.3 * kMm}, elements, r);
  if (step > 1 * kMm) Translate(&rod, Eigen::Vector3d(-0.8 * kMm, 0, 0));
  RodCollider c = MakeCollider(elements, 1, options);
  std::vector<RodContact> contacts;
  std::vector<WallTick> ticks;
  for (int i = 0; i < 100 && rod.node_position_m.back().x() <= 3.5 * kMm; ++i) {
    c.Collide(scene.objects, rod, &contacts, nullptr);
    WallTick t;
    t.contacts = static_cast<int>(contacts.size());
    t.lead_x = rod.node_position_m.back().x();
    for (const RodContact& k : contacts) {
      t.depth = std::max(t.depth, k.penetration_depth_m);
      t.max_normal_x = std::max(t.max_normal_x, k.normal.x());
      t.swept = t.swept || k.swept;
      t.persisted = t.persisted || k.persisted;
    }
    ticks.push_back(t);
    if (test::PrintTables()) {
      std::printf(
          "[wall] %s step %.1f mm coherence %d swept %d: lead x %.2f mm, %d contacts, "
          "depth %.3f mm, max normal.x %+.3f%s%s\n",
          broadside ? "broadside" : "tip-first", step / kMm, options.coherence, options.swept_test,
          t.lead_x / kMm, t.contacts, t.depth / kMm, t.max_normal_x, t.swept ? " swept" : "",
          t.persisted ? " persisted" : "");
    }
    Translate(&rod, Eigen::Vector3d(step, 0, 0));
  }
  return ticks;
}

TEST(RodCollision, ThinWallKeepsTheEntrySideNormalAndAGrowingDepth) {
  const double r = 0.25 * kMm;
  // Broadside: the whole element enters; depth = r + (x + 0.5 mm) exactly from first contact on,
  // through the mid-plane and 3 mm past the far face.
  std::vector<WallTick> ticks = ThroughWall(true, 0.5 * kMm, RodCollisionOptions());
  bool started = false;
  int persisted = 0;
  for (std::size_t i = 0; i < ticks.size(); ++i) {
    const WallTick& t = ticks[i];
    if (!started && t.contacts == 0) continue;
    started = true;
    ASSERT_GE(t.contacts, 1) << "tick " << i << " x " << t.lead_x;
    EXPECT_LT(t.max_normal_x, 0.0) << "tick " << i;  // every normal points back to the entry side
    EXPECT_NEAR(t.depth, r + t.lead_x + 0.5 * kMm, kDepthTol) << "tick " << i;
    if (i > 0 && ticks[i - 1].contacts > 0) {
      EXPECT_GT(t.depth, ticks[i - 1].depth);
    }
    persisted += t.persisted;
  }
  EXPECT_TRUE(started);
  EXPECT_GT(persisted, 5);
  {
    // In to the mid-plane and back out: the persisted contact shrinks with the rod and ends when
    // the capsule leaves the near face; no tick has a flipped normal.
    Scene scene;
    scene.Add(Box(Eigen::Vector3d(0.5 * kMm, 5 * kMm, 5 * kMm)), true);
    RodCapsules rod =
        StraightRod({-1.1 * kMm, -1 * kMm, 0.3 * kMm}, {-1.1 * kMm, 1 * kMm, 0.3 * kMm}, 1, r);
    RodCollider c = MakeCollider(1, 1);
    std::vector<RodContact> contacts;
    const double xs[] = {-1.1, -0.6, -0.1, 0.1, -0.1, -0.6, -1.1};
    const int expected[] = {0, 1, 1, 1, 1, 1, 0};
    for (int i = 0; i < 7; ++i) {
      const double x = xs[i] * kMm;
      Translate(&rod, Eigen::Vector3d(x - rod.node_position_m[0].x(), 0, 0));
      c.Collide(scene.objects, rod, &contacts, nullptr);
      ASSERT_EQ(static_cast<int>(contacts.size()), expected[i]) << "x " << xs[i];
      if (contacts.empty()) continue;
      EXPECT_LT(contacts[0].normal.x(), 0.0);
      EXPECT_NEAR(contacts[0].penetration_depth_m, r + x + 0.5 * kMm, kDepthTol) << "x " << xs[i];
    }
  }
  // Tip first, 4 elements: depth never decreases (it stays at r while the axis pierces the
  // face: the closest-point depth of a crossing axis), normals never flip.
  ticks = ThroughWall(false, 0.5 * kMm, RodCollisionOptions(), 4);
  started = false;
  for (std::size_t i = 0; i < ticks.size(); ++i) {
    const WallTick& t = ticks[i];
    if (!started && t.contacts == 0) continue;
    started = true;
    ASSERT_GE(t.contacts, 1) << "tick " << i;
    EXPECT_LT(t.max_normal_x, 0.0) << "tick " << i;
    if (i > 0) {
      EXPECT_GE(t.depth, ticks[i - 1].depth) << "tick " << i;
    }
  }
  EXPECT_TRUE(started);
  EXPECT_GT(ticks.back().depth, 3 * kMm);
  // Without coherence the nearest face wins and the normal flips (the seed's failure): the test
  // above can fail.
  RodCollisionOptions off;
  off.coherence = false;
  ticks = ThroughWall(true, 0.5 * kMm, off);
  bool flipped = false;
  for (const WallTick& t : ticks) flipped = flipped || (t.contacts > 0 && t.max_normal_x > 0.0);
  EXPECT_TRUE(flipped);
}

TEST(RodCollision, LargeStepThroughThinWallIsCaughtBySweptTest) {
  // 2 mm per tick through a 1 mm wall: no tick has the capsule touching the near face; the swept
  // test gives the contact on the entry side, depth r + distance past the near face.
  const double r = 0.25 * kMm;
  for (bool broadside : {true, false}) {
    const std::vector<WallTick> ticks = ThroughWall(broadside, 2 * kMm, RodCollisionOptions());
    bool started = false, swept = false;
    for (std::size_t i = 0; i < ticks.size(); ++i) {
      const WallTick& t = ticks[i];
      if (!started && t.contacts == 0) continue;
      if (!started) swept = t.swept;
      started = true;
      ASSERT_GE(t.contacts, 1) << "tick " << i;
      EXPECT_LT(t.max_normal_x, 0.0) << "tick " << i;
      if (broadside) {
        EXPECT_NEAR(t.depth, r + t.lead_x + 0.5 * kMm, kDepthTol) << "tick " << i;
      }
      if (i > 0 && ticks[i - 1].contacts > 0) {
        EXPECT_GT(t.depth, ticks[i - 1].depth);
      }
    }
    EXPECT_TRUE(started);
    EXPECT_TRUE(swept) << "broadside " << broadside;
    // Without the swept test the rod tunnels: no contact at all on the way.
    RodCollisionOptions off;
    off.swept_test = false;
    int any = 0;
    for (const WallTick& t : ThroughWall(broadside, 2 * kMm, off)) any += t.contacts;
    if (broadside) {
      EXPECT_EQ(any, 0);
    }
  }
}

TEST(RodCollision, OpenSurfaceIsOneSided) {
  // Open grid z = 0, front +z. A capsule behind it is not in contact, also while moving up
  // through it; once in front its contact is r - z with normal +z.
  Scene scene;
  scene.Add(FlatGrid(10, kMm), false);
  const double r = 0.3 * kMm;
  RodCollider c = MakeCollider(2, 1);
  std::vector<RodContact> contacts;
  for (int k = 0; k < 20; ++k) {
    const double z = (-0.475 + 0.05 * k) * kMm;
    const RodCapsules rod = StraightRod({2.3 * kMm, 3.1 * kMm, z}, {6.2 * kMm, 5.4 * kMm, z}, 2, r);
    c.Collide(scene.objects, rod, &contacts, nullptr);
    if (z < 0.0) {
      EXPECT_TRUE(contacts.empty()) << "z " << z;
    } else if (z < r) {
      ASSERT_EQ(contacts.size(), 2u) << "z " << z;
      for (const RodContact& k2 : contacts) {
        EXPECT_NEAR(k2.penetration_depth_m, r - z, kDepthTol);
        EXPECT_LE((k2.normal - Eigen::Vector3d::UnitZ()).norm(), kNormalTol);
      }
    } else {
      EXPECT_TRUE(contacts.empty()) << "z " << z;
    }
  }
  // Pushed through slowly from the front: the contact stays on the front (coherence) with depth
  // r - z while the axis goes behind.
  RodCollider slow = MakeCollider(2, 1);
  for (int k = 0; k < 30; ++k) {
    const double z = (0.2 - 0.05 * k) * kMm;
    const RodCapsules rod = StraightRod({2.3 * kMm, 3.1 * kMm, z}, {6.2 * kMm, 5.4 * kMm, z}, 2, r);
    slow.Collide(scene.objects, rod, &contacts, nullptr);
    ASSERT_EQ(contacts.size(), 2u) << "z " << z;
    for (const RodContact& k2 : contacts) {
      EXPECT_NEAR(k2.penetration_depth_m, r - z, kDepthTol) << "z " << z;
      EXPECT_LE((k2.normal - Eigen::Vector3d::UnitZ()).norm(), kNormalTol);
    }
  }
  // Through it from the front within one tick: the swept test keeps the front side.
  RodCollider d = MakeCollider(2, 1);
  d.Collide(scene.objects,
            StraightRod({2.3 * kMm, 3.1 * kMm, kMm}, {6.2 * kMm, 5.4 * kMm, kMm}, 2, r), &contacts,
            nullptr);
  EXPECT_TRUE(contacts.empty());
  d.Collide(scene.objects,
            StraightRod({2.3 * kMm, 3.1 * kMm, -kMm}, {6.2 * kMm, 5.4 * kMm, -kMm}, 2, r),
            &contacts, nullptr);
  ASSERT_EQ(contacts.size(), 2u);
  for (const RodContact& k : contacts) {
    EXPECT_TRUE(k.swept);
    EXPECT_LE((k.normal - Eigen::Vector3d::UnitZ()).norm(), kNormalTol);
    EXPECT_NEAR(k.penetration_depth_m, r + kMm, kDepthTol);
  }
}

TEST(RodCollision, ObjectsAndElementsOutOfReachAreNotQueried) {
  Scene scene;
  scene.Add(FlatGrid(10, kMm), true);
  Pose far;
  far.position_m = Eigen::Vector3d(1.0, 0.0, 0.0);  // 1 m away
  scene.Add(Icosphere(2, 5 * kMm), true, far);
  // A 10-element rod rising from the grid: only the lowest elements reach the grid's sphere.
  const RodCapsules rod =
      StraightRod({5 * kMm, 5 * kMm, 0.1 * kMm}, {5 * kMm, 5 * kMm, 60 * kMm}, 10, 0.3 * kMm);
  RodCollider c = MakeCollider(10, 2);
  std::vector<RodContact> contacts;
  RodCollisionStats st;
  c.Collide(scene.objects, rod, &contacts, &st);
  EXPECT_EQ(st.objects, 2);
  EXPECT_EQ(st.objects_queried, 1);
  // The grid's Ritter sphere has radius ~7.1 mm around (5, 5, 0) mm; elements 6 mm long above
  // z = 12 mm cannot reach it.
  EXPECT_LE(st.element_queries, 2);
  EXPECT_GE(st.element_queries, 1);
  ASSERT_EQ(contacts.size(), 1u);
  EXPECT_EQ(contacts[0].object, 0);
  EXPECT_NEAR(contacts[0].penetration_depth_m, 0.2 * kMm, kDepthTol);
}

TEST(RodCollision, PosedObjectGivesTheContactsOfThePreTransformedMesh) {
  // Icosphere posed by a rotation and a translation against the same mesh with its vertices
  // transformed and the identity pose; a rod given in the object frame and mapped to the world.
  const TriangleMesh sphere = Icosphere(3, 5 * kMm);
  Pose pose;
  pose.rotation = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  pose.position_m = Eigen::Vector3d(0.01, -0.02, 0.03);
  std::vector<Eigen::Vector3d> moved;
  for (const auto& v : sphere.vertices_m) moved.push_back(pose.rotation * v + pose.position_m);
  TriangleMesh world_mesh;
  ASSERT_TRUE(MakeTriangleMesh(moved, sphere.triangles, &world_mesh).ok());
  Scene posed, pre;
  posed.Add(sphere, true, pose);
  pre.Add(world_mesh, true);
  // A tilted 3-element rod grazing the sphere (object frame), penetrating up to ~0.15 mm: one
  // local closest point along the rod, so the end contacts of its neighbours at the nodes are
  // redundant (design note, 7b) and must be found so in both frames.
  const double r = 0.4 * kMm;
  Eigen::Vector3d a(-3 * kMm, 1 * kMm, 5.1 * kMm), b(3 * kMm, -0.5 * kMm, 5.3 * kMm);
  const RodCapsules rod =
      StraightRod(pose.rotation * a + pose.position_m, pose.rotation * b + pose.position_m, 3, r);
  RodCollider c1 = MakeCollider(3, 1), c2 = MakeCollider(3, 1);
  std::vector<RodContact> k1, k2;
  RodCollisionStats st1, st2;
  c1.Collide(posed.objects, rod, &k1, &st1);
  c2.Collide(pre.objects, rod, &k2, &st2);
  ASSERT_GE(k1.size(), 1u);
  ASSERT_EQ(k1.size(), k2.size());
  EXPECT_GE(k1.size() + st1.redundant_node_contacts + st1.merged_node_contacts, 2u);
  EXPECT_EQ(st1.redundant_node_contacts, st2.redundant_node_contacts);
  EXPECT_EQ(st1.merged_node_contacts, st2.merged_node_contacts);
  const double scale = pose.position_m.norm();  // coordinate magnitude: relative to it
  for (std::size_t i = 0; i < k1.size(); ++i) {
    EXPECT_EQ(k1[i].element, k2[i].element);
    EXPECT_EQ(k1[i].feature, k2[i].feature);
    // A closest point on an edge or vertex is held by several triangles; the one reported is the
    // first in (distance, index) order, and the distances differ by round-off between the frames.
    if (k1[i].feature == TriangleFeature::kFace) {
      EXPECT_EQ(k1[i].triangle, k2[i].triangle);
    }
    EXPECT_LE((k1[i].point_on_mesh_m - k2[i].point_on_mesh_m).norm(), 1e-12 * scale);
    EXPECT_LE((k1[i].point_on_rod_m - k2[i].point_on_rod_m).norm(), 1e-12 * scale);
    EXPECT_LE((k1[i].normal - k2[i].normal).norm(), 1e-12);
    EXPECT_LE(std::abs(k1[i].penetration_depth_m - k2[i].penetration_depth_m), 1e-12 * r);
    EXPECT_GT(k1[i].penetration_depth_m, 0.0);
  }
}

TEST(RodCollision, CapacityOverflowsAreCounted) {
  Scene scene;
  scene.Add(FlatGrid(20, kMm), true);
  const double r = 0.3 * kMm;
  const RodCapsules rod =
      StraightRod({3.3 * kMm, 4.1 * kMm, 0.2 * kMm}, {15.2 * kMm, 9.7 * kMm, 0.2 * kMm}, 5, r);
  RodCollisionOptions o;
  o.max_contacts = 2;
  RodCollider c = MakeCollider(5, 1, o);
  std::vector<RodContact> contacts;
  RodCollisionStats st;
  c.Collide(scene.objects, rod, &contacts, &st);
  EXPECT_EQ(contacts.size(), 2u);
  EXPECT_EQ(st.contacts, 2);
  EXPECT_EQ(st.dropped_contacts, 3);
  // One contact per element in a groove: the deeper wall is kept, the other counted.
  Scene groove;
  const double alpha = 45.0 * kPi / 180.0;
  groove.Add(VGroove(alpha, 10, 6, kMm, 0.5 * kMm), false);
  o = RodCollisionOptions();
  o.max_contacts_per_element = 1;
  RodCollider g = MakeCollider(3, 1, o);
  const double h = 0.32 * kMm, y0 = 0.04 * kMm;
  g.Collide(groove.objects, StraightRod({2.1 * kMm, y0, h}, {7.9 * kMm, y0, h}, 3, r), &contacts,
            &st);
  ASSERT_EQ(contacts.size(), 3u);
  EXPECT_EQ(st.dropped_element_contacts, 3);
  for (const RodContact& k : contacts) {
    EXPECT_NEAR(k.penetration_depth_m, r - (h * std::cos(alpha) - y0 * std::sin(alpha)), kDepthTol);
  }
  // A scratch buffer of 8 triangles over a fine grid (hundreds of triangles in reach): the capsule
  // query needs no candidate buffer (pruned closest-triangle searches), so nothing overflows and the
  // deepest contact is exact.
  Scene fine;
  fine.Add(FlatGrid(100, 0.1 * kMm), true);
  o = RodCollisionOptions();
  o.max_candidate_triangles = 8;
  RodCollider f = MakeCollider(1, 1, o);
  f.Collide(
      fine.objects,
      StraightRod({2.3 * kMm, 3.1 * kMm, 0.1 * kMm}, {4.2 * kMm, 4.4 * kMm, 0.15 * kMm}, 1, r),
      &contacts, &st);
  EXPECT_EQ(st.candidate_overflow, 0);
  ASSERT_GE(contacts.size(), 1u);
  EXPECT_NEAR(contacts[0].penetration_depth_m, 0.2 * kMm, kDepthTol);
}

TEST(RodCollision, KeysPersistAndNewContactsStartAtZeroDepth) {
  Scene scene;
  scene.Add(FlatGrid(20, kMm), true);
  const double r = 0.3 * kMm, step = 1e-6;
  RodCapsules rod = StraightRod({3.3 * kMm, 4.1 * kMm, r + 0.5 * step},
                                {5.2 * kMm, 4.7 * kMm, r + 0.5 * step}, 1, r);
  RodCollider c = MakeCollider(1, 1);
  std::vector<RodContact> contacts;
  // Descending in steps of 1 um: the first contact has depth in (0, step].
  int tick = 0;
  for (; tick < 10; ++tick) {
    c.Collide(scene.objects, rod, &contacts, nullptr);
    if (!contacts.empty()) break;
    Translate(&rod, Eigen::Vector3d(0, 0, -step));
  }
  ASSERT_EQ(contacts.size(), 1u);
  EXPECT_GT(contacts[0].penetration_depth_m, 0.0);
  EXPECT_LE(contacts[0].penetration_depth_m, step + kDepthTol);
  const std::uint64_t key = contacts[0].key;
  // Sliding 5 mm over many triangles keeps the key.
  Translate(&rod, Eigen::Vector3d(0, 0, -0.1 * kMm));
  for (int i = 0; i < 500; ++i) {
    Translate(&rod, Eigen::Vector3d(10e-6, 7e-6, 0));
    c.Collide(scene.objects, rod, &contacts, nullptr);
    ASSERT_EQ(contacts.size(), 1u);
    EXPECT_EQ(contacts[0].key, key);
  }
  // Lift off, land again: a new key.
  Translate(&rod, Eigen::Vector3d(0, 0, 1 * kMm));
  c.Collide(scene.objects, rod, &contacts, nullptr);
  EXPECT_TRUE(contacts.empty());
  Translate(&rod, Eigen::Vector3d(0, 0, -1 * kMm));
  c.Collide(scene.objects, rod, &contacts, nullptr);
  ASSERT_EQ(contacts.size(), 1u);
  EXPECT_NE(contacts[0].key, key);
  EXPECT_GT(contacts[0].key, 0u);
}

// A scripted run over a groove, a box wall and a sphere; returns every contact of every tick.
std::vector<RodContact> ScriptedRun(RodCollider* c, const Scene& scene, int ticks,
                                    std::vector<RodContact>* contacts) {
  std::vector<RodContact> all;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  RodCapsules rod = StraightRod({2 * kMm, 0.05 * kMm, 0.4 * kMm},
                                {8 * kMm, -0.05 * kMm, 0.35 * kMm}, 6, 0.3 * kMm);
  for (int i = 0; i < ticks; ++i) {
    for (auto& x : rod.node_position_m) {
      x += Eigen::Vector3d(0.02 * kMm, 0.02 * kMm * u(rng), 0.01 * kMm * u(rng));
    }
    c->Collide(scene.objects, rod, contacts, nullptr);
    all.insert(all.end(), contacts->begin(), contacts->end());
  }
  return all;
}

Scene MixedScene() {
  Scene scene;
  scene.Add(VGroove(40.0 * kPi / 180.0, 20, 6, kMm, 0.5 * kMm), false);
  Pose wall;
  wall.position_m = Eigen::Vector3d(9.5 * kMm, 0, 0.5 * kMm);
  scene.Add(Box(Eigen::Vector3d(0.5 * kMm, 3 * kMm, 3 * kMm)), true, wall);
  Pose ball;
  ball.position_m = Eigen::Vector3d(6 * kMm, 0, 3.2 * kMm);
  scene.Add(Icosphere(3, 3 * kMm), true, ball);
  return scene;
}

TEST(RodCollision, CollideAllocatesNothing) {
  const Scene scene = MixedScene();
  RodCollider c = MakeCollider(6, 3);
  std::vector<RodContact> contacts;
  RodCollisionStats st;
  ScriptedRun(&c, scene, 1, &contacts);  // first call reserves `contacts`
  RodCapsules rod = StraightRod({2 * kMm, 0.05 * kMm, 0.4 * kMm},
                                {8 * kMm, -0.05 * kMm, 0.35 * kMm}, 6, 0.3 * kMm);
  int total = 0, swept = 0, persisted = 0;
  const long allocations = pliant::test::CountAllocations([&] {
    for (int i = 0; i < 300; ++i) {
      Translate(&rod, Eigen::Vector3d(0.03 * kMm, 0, 0));
      c.Collide(scene.objects, rod, &contacts, &st);
      total += st.contacts;
      swept += st.swept_contacts;
      persisted += st.persisted_contacts;
    }
  });
  EXPECT_EQ(allocations, 0);
  EXPECT_GT(total, 300);  // the run did make contacts (groove, then the wall)
  EXPECT_GT(persisted, 0);
  // The swept path: a broadside capsule jumping 2 mm per tick through the wall of the scene.
  // (Below the groove, which is one-sided, and away from the ball; the wall spans x 9..10 mm.)
  RodCapsules jumper = StraightRod({6.4 * kMm, -1 * kMm, -1.5 * kMm},
                                   {6.4 * kMm, 1 * kMm, -1.5 * kMm}, 6, 0.25 * kMm);
  RodCollider j = MakeCollider(6, 3);
  j.Collide(scene.objects, jumper, &contacts, &st);
  const long jump_allocations = pliant::test::CountAllocations([&] {
    for (int i = 0; i < 3; ++i) {
      Translate(&jumper, Eigen::Vector3d(2 * kMm, 0, 0));
      j.Collide(scene.objects, jumper, &contacts, &st);
      swept += st.swept_contacts;
    }
  });
  EXPECT_EQ(jump_allocations, 0);
  EXPECT_GT(swept, 0);
}

TEST(RodCollision, RepeatedRunIsBitIdentical) {
  const Scene scene = MixedScene();
  RodCollider c1 = MakeCollider(6, 3), c2 = MakeCollider(6, 3);
  std::vector<RodContact> s1, s2;
  const std::vector<RodContact> a = ScriptedRun(&c1, scene, 400, &s1);
  const std::vector<RodContact> b = ScriptedRun(&c2, scene, 400, &s2);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_GT(a.size(), 100u);
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].object, b[i].object);
    EXPECT_EQ(a[i].element, b[i].element);
    EXPECT_EQ(a[i].key, b[i].key);
    EXPECT_EQ(a[i].triangle, b[i].triangle);
    EXPECT_EQ(a[i].segment_t, b[i].segment_t);
    EXPECT_EQ(a[i].penetration_depth_m, b[i].penetration_depth_m);
    EXPECT_EQ(a[i].normal, b[i].normal);
    EXPECT_EQ(a[i].point_on_mesh_m, b[i].point_on_mesh_m);
    EXPECT_EQ(a[i].point_on_rod_m, b[i].point_on_rod_m);
    EXPECT_EQ(a[i].swept, b[i].swept);
    EXPECT_EQ(a[i].persisted, b[i].persisted);
  }
}

TEST(RodCollision, RodTouchingMolarCuspGetsNormalsAgreeingWithTheSurface) {
  namespace fs = std::filesystem;
  const fs::path file = fs::path(PLIANT_SHARED_MESH_DIR) / "molar_crown_fdi36.obj";
  if (!fs::exists(file)) GTEST_SKIP() << file << " not found";
  MeshImportOptions io;
  io.unit_scale_m = kMm;
  std::vector<TriangleMesh> meshes;
  ASSERT_TRUE(ImportMesh(file.string(), io, &meshes, nullptr).ok());
  ASSERT_EQ(meshes.size(), 1u);
  Scene scene;
  scene.Add(std::move(meshes[0]), true);
  const TriangleMesh& mesh = scene.bodies[0]->mesh;
  // Extreme vertices along +-x, +-y, +-z lie on the convex hull (cusps and bulges): a capsule
  // along the surface there, its axis r - 0.05 mm off the vertex along the vertex normal.
  const double r = 0.25 * kMm, press = 0.05 * kMm;
  int checked = 0;
  for (int axis = 0; axis < 3; ++axis) {
    for (double sign : {1.0, -1.0}) {
      int best = 0;
      for (int v = 0; v < mesh.num_vertices(); ++v) {
        if (sign * mesh.vertices_m[v][axis] > sign * mesh.vertices_m[best][axis]) best = v;
      }
      const Eigen::Vector3d n = mesh.vertex_normals[best];
      const Eigen::Vector3d w = n.unitOrthogonal();
      const Eigen::Vector3d center = mesh.vertices_m[best] + (r - press) * n;
      RodCollider c = MakeCollider(2, 1);
      std::vector<RodContact> contacts;
      c.Collide(scene.objects, StraightRod(center - 0.5 * kMm * w, center + 0.5 * kMm * w, 2, r),
                &contacts, nullptr);
      ASSERT_GE(contacts.size(), 1u) << "axis " << axis << " sign " << sign;
      double deepest = 0.0;
      for (const RodContact& k : contacts) {
        // Contact normal against the face normal of the triangle holding the mesh point.
        EXPECT_GT(k.normal.dot(mesh.face_normals[k.triangle]), 0.9)
            << "axis " << axis << " sign " << sign;
        deepest = std::max(deepest, k.penetration_depth_m);
        ++checked;
      }
      // The axis passes within r - press of the vertex: depth >= press.
      EXPECT_GE(deepest, press - 1e-12);
      if (test::PrintTables())
        std::printf("[molar] axis %d sign %+.0f: %zu contacts, deepest %.4f mm\n", axis, sign,
                    contacts.size(), deepest / kMm);
    }
  }
  EXPECT_GE(checked, 6);
}

// A V-shaped rod (4 elements, node 2 lowest, at height z over the plane z = 0) lies on a flat
// grid: elements 1 and 2 both find node 2 (t = 1 and t = 0, same mesh point and normal), which
// the solver would take for two springs. The collider keeps one (design note, 7): one contact,
// depth r - z (exact up to kDepthTol), one merge counted, and the same key and element while the
// rod slides 10 um per tick along x and y for 20 ticks (the node stays the lowest point).
TEST(RodCollision, NodeOfKinkedRodOnFlatGridGivesOneContactWithAStableKey) {
  Scene scene;
  scene.Add(FlatGrid(20, kMm), true);
  const double r = 0.3 * kMm, z = 0.2 * kMm;
  RodCapsules rod = StraightRod({4.1 * kMm, 5.3 * kMm, 0.0}, {12.1 * kMm, 5.3 * kMm, 0.0}, 4, r);
  // Nodes 1 and 3 at z + 0.5 mm (out of reach r), node 2 at z, the ends higher still.
  const double heights[5] = {z + 1.0 * kMm, z + 0.5 * kMm, z, z + 0.5 * kMm, z + 1.0 * kMm};
  for (int i = 0; i < 5; ++i) rod.node_position_m[i].z() = heights[i];
  RodCollider c = MakeCollider(4, 1);
  std::vector<RodContact> contacts;
  RodCollisionStats st;
  std::uint64_t key = 0;
  int element = -1;
  for (int tick = 0; tick < 20; ++tick) {
    SCOPED_TRACE(tick);
    c.Collide(scene.objects, rod, &contacts, &st);
    ASSERT_EQ(contacts.size(), 1u);
    EXPECT_EQ(st.merged_node_contacts, 1);
    const RodContact& k = contacts[0];
    EXPECT_TRUE(k.element == 1 || k.element == 2);
    EXPECT_NEAR(k.segment_t, k.element == 1 ? 1.0 : 0.0, 1e-12);
    EXPECT_NEAR(k.penetration_depth_m, r - z, kDepthTol);
    EXPECT_LE((k.normal - Eigen::Vector3d::UnitZ()).norm(), kNormalTol);
    EXPECT_LE((k.point_on_rod_m - rod.node_position_m[2]).norm(), kDepthTol);
    if (tick == 0) {
      key = k.key;
      element = k.element;
    }
    EXPECT_EQ(k.key, key);
    EXPECT_EQ(k.element, element);
    Translate(&rod, {0.01 * kMm, 0.007 * kMm, 0.0});
  }
  // Without the kink (the rod straight and tilted), each node belongs to one element's contact
  // only: nothing merges, and no end contact is redundant (each element's is at its lower end,
  // the neighbour's at the node below: an end contact at its other node, design note 7b).
  rod = StraightRod({3.3 * kMm, 4.1 * kMm, 0.05 * kMm}, {15.2 * kMm, 9.7 * kMm, 0.25 * kMm}, 4, r);
  c.Collide(scene.objects, rod, &contacts, &st);
  EXPECT_EQ(st.merged_node_contacts, 0);
  EXPECT_EQ(st.redundant_node_contacts, 0);
  EXPECT_EQ(contacts.size(), 4u);
}

// A straight 3-element rod (2 mm elements, r = 0.25 mm) slid along its axis over the top of an
// icosphere (radius 5 mm), 0.1 mm deep at the top, 20 um per tick for 250 ticks: the closest
// point runs through nodes 1 and 2. Along a straight rod the distance to a convex surface has one
// local minimum, so there is one contact at every tick (design note, 7b: the end contact of the
// element on the far side of a node is redundant, 7a at the node), it keeps one key throughout
// (the interior contact takes the dropped end contact's key). The flat-grid test above keeps one
// contact per element of a rod lying parallel to the grid (equal depths: not redundant).
TEST(RodCollision, StraightRodSlidingOverSphereKeepsOneContactAndOneKeyThroughItsNodes) {
  Scene scene;
  const double radius = 5 * kMm, r = 0.25 * kMm;
  scene.Add(Icosphere(3, radius), true);
  const double z = radius + r - 0.1 * kMm;
  RodCapsules rod = StraightRod({-1.0 * kMm, 0.3 * kMm, z}, {5.0 * kMm, 0.3 * kMm, z}, 3, r);
  RodCollider c = MakeCollider(3, 1);
  std::vector<RodContact> contacts;
  RodCollisionStats st;
  std::uint64_t key = 0;
  int elements_seen = 0, redundant = 0;
  for (int tick = 0; tick < 250; ++tick) {
    SCOPED_TRACE(tick);
    c.Collide(scene.objects, rod, &contacts, &st);
    ASSERT_EQ(contacts.size(), 1u);
    const RodContact& k = contacts[0];
    if (tick == 0) key = k.key;
    EXPECT_EQ(k.key, key);
    elements_seen |= 1 << k.element;
    redundant += st.redundant_node_contacts;
    EXPECT_GT(k.penetration_depth_m, 0.0);
    Translate(&rod, {-0.02 * kMm, 0.0, 0.0});
  }
  EXPECT_EQ(elements_seen, 7);  // the contact crossed both nodes
  EXPECT_GT(redundant, 0);
}

// ---- Contact length weights (the line-contact correction) -------------------------------------

RodContact WeightContact(double arc_m, double depth_m, int object = 0,
                         Eigen::Vector3d normal = Eigen::Vector3d::UnitZ()) {
  RodContact c;
  c.object = object;
  c.arc_length_m = arc_m;
  c.penetration_depth_m = depth_m;
  c.normal = normal;
  return c;
}

// An isolated contact keeps the whole stiffness; a line of contacts h apart along one wall shares
// it, K h / P each inside the line (so the stiffness per metre is K / P for any element count);
// another object or the other side of the rod does not share; patch 0 is the seed's law.
TEST(ContactLengthWeights, IsolatedContactKeepsKAndALineSharesItPerMetre) {
  const double p = 1e-3;
  std::vector<double> w;
  ContactLengthWeights({WeightContact(0.010, 1e-4)}, p, 1e-4, &w);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_DOUBLE_EQ(w[0], 1.0);
  for (const int n : {10, 20, 40}) {
    // A 4 mm line contact discretised into n contacts.
    const double h = 4e-3 / n;
    std::vector<RodContact> line;
    for (int i = 0; i < n; ++i) line.push_back(WeightContact(0.01 + i * h, 2e-4));
    ContactLengthWeights(line, p, 1e-4, &w);
    double sum = 0.0;
    for (double x : w) sum += x;
    EXPECT_NEAR(w[n / 2], h / p, 1e-12) << n;
    // Interior n - 2 contacts of h / P, two ends of (h + P) / (2 P).
    EXPECT_NEAR(sum, (n - 2) * h / p + (h + p) / p, 1e-12) << n;
  }
  // Other object / opposite normal: not a neighbour.
  ContactLengthWeights({WeightContact(0.010, 1e-4, 0), WeightContact(0.0101, 1e-4, 1)}, p, 1e-4, &w);
  EXPECT_DOUBLE_EQ(w[0], 1.0);
  EXPECT_DOUBLE_EQ(w[1], 1.0);
  ContactLengthWeights({WeightContact(0.010, 1e-4), WeightContact(0.0101, 1e-4, 0, -Eigen::Vector3d::UnitZ())},
                       p, 1e-4, &w);
  EXPECT_DOUBLE_EQ(w[0], 1.0);
  ContactLengthWeights({WeightContact(0.010, 1e-4), WeightContact(0.0101, 1e-4)}, 0.0, 1e-4, &w);
  EXPECT_DOUBLE_EQ(w[0], 1.0);
  EXPECT_DOUBLE_EQ(w[1], 1.0);
}

// The arc-length window (with the order scratch) is the full scan to the bit: random contacts of
// two objects on both sides of the rod, some at equal arc lengths (an element end's two features),
// one at a NaN arc length, in shuffled order; and the scratch's capacity is enough to allocate
// nothing.
TEST(ContactLengthWeights, TheArcLengthWindowIsTheFullScanToTheBit) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> arc(0.0, 0.02), depth(-1e-4, 3e-4);
  std::uniform_int_distribution<int> coin(0, 1);
  for (int trial = 0; trial < 50; ++trial) {
    std::vector<RodContact> c;
    for (int i = 0; i < 90; ++i) {
      const double a = i % 7 == 3 && !c.empty() ? c.back().arc_length_m : arc(rng);
      c.push_back(WeightContact(a, depth(rng), coin(rng),
                                coin(rng) ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d(0.6, 0, 0.8)));
    }
    c[17].arc_length_m = std::numeric_limits<double>::quiet_NaN();
    std::shuffle(c.begin(), c.end(), rng);
    std::vector<double> full, windowed;
    windowed.reserve(c.size());
    std::vector<int> order;
    order.reserve(c.size());
    ContactLengthWeights(c, 1e-3, 1e-4, &full);
    const long before = pliant::test::AllocationCount();
    ContactLengthWeights(c, 1e-3, 1e-4, &windowed, &order);
    EXPECT_EQ(pliant::test::AllocationCount(), before);
    ASSERT_EQ(full.size(), windowed.size());
    for (std::size_t i = 0; i < full.size(); ++i) EXPECT_EQ(full[i], windowed[i]) << trial << " " << i;
  }
}

// A neighbour phases in with its own depth: the weight of a contact is continuous (Lipschitz with
// constant 1 / (2 blend) in the neighbour's depth) as the neighbour goes from the margin to pressing.
TEST(ContactLengthWeights, ANeighbourPhasesInContinuouslyWithItsDepth) {
  const double p = 1e-3, blend = 1e-4;
  std::vector<double> w;
  double last = -1.0;
  for (int k = 0; k <= 400; ++k) {
    const double depth = -1e-4 + k * 1e-6;  // from the margin to 0.3 mm deep
    ContactLengthWeights({WeightContact(0.010, 2e-4), WeightContact(0.0105, depth)}, p, blend, &w);
    if (last >= 0.0) {
      EXPECT_LE(std::abs(w[0] - last), 1e-6 / (2.0 * blend) * 1.0000001) << depth;
    }
    last = w[0];
    if (depth <= 0.0) {
      EXPECT_DOUBLE_EQ(w[0], 1.0);
    }
  }
  EXPECT_NEAR(last, (0.5e-3 + p) / (2.0 * p), 1e-12);
}

}  // namespace
}  // namespace pliant::core
