// The baked distance field (distance_field.h) against closed forms: a box, where the signed
// distance near a face's middle is linear and trilinear interpolation reproduces it to float
// round-off; a sphere, where it meets the voxel^2 / (8 R) bound of the design note once the mesh's
// own faceting is taken out; the options' errors; and the collider's field path (rod_collision.h)
// against the exact path and a closed-form slot between two walls.

#include "pliant/core/distance_field.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "allocation_count.h"
#include "pliant/core/rod_collision.h"
#include "procedural_meshes.h"

namespace pliant::core {
namespace {

constexpr double kMm = 1e-3;
using test::StraightRod;

// The resolution most tests bake at: 0.1 mm voxels, a 0.3 mm band.
DistanceFieldOptions FineOptions() {
  DistanceFieldOptions o;
  o.voxel_m = 0.1 * kMm;
  o.band_m = 0.3 * kMm;
  return o;
}

CollisionBody MakeBody(TriangleMesh mesh) {
  CollisionBody body;
  EXPECT_TRUE(MakeCollisionBody(std::move(mesh), true, &body).ok());
  return body;
}

// Two boxes of half size `half`, centred at z = -(gap / 2 + half.z) and +(gap / 2 + half.z): a slot
// of width `gap` between their facing faces (z = -gap / 2 and z = gap / 2), one closed mesh.
TriangleMesh Slot(const Eigen::Vector3d& half, double gap) {
  const TriangleMesh box = test::Box(half);
  std::vector<Eigen::Vector3d> v;
  std::vector<Eigen::Vector3i> f;
  for (int side : {-1, 1}) {
    const int base = static_cast<int>(v.size());
    for (const Eigen::Vector3d& p : box.vertices_m) {
      v.push_back(p + Eigen::Vector3d(0, 0, side * (0.5 * gap + half.z())));
    }
    for (const Eigen::Vector3i& t : box.triangles) f.push_back(t + Eigen::Vector3i::Constant(base));
  }
  TriangleMesh mesh;
  EXPECT_TRUE(MakeTriangleMesh(v, f, &mesh).ok());
  return mesh;
}

TEST(DistanceField, NearABoxFaceItIsTheClosedFormToFloatRoundOff) {
  // Box 4 x 4 x 2 mm; points over the middle of the top face (|x|, |y| <= 1 mm, 1 mm from every
  // edge, farther than any distance probed) at heights -0.25..0.25 mm: the signed distance is
  // z - 1 mm and its gradient +z, both linear, so the interpolation is exact and only the float
  // storage (relative 6e-8 of 1 mm plus the grid's double round-off) remains: 1e-10 m.
  const CollisionBody body = MakeBody(test::Box(Eigen::Vector3d(2 * kMm, 2 * kMm, 1 * kMm)));
  DistanceFieldOptions o = FineOptions();
  DistanceField field;
  ASSERT_TRUE(DistanceField::Bake(body.mesh, body.bvh, o, &field).ok());
  EXPECT_GT(field.num_blocks(), 0);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> xy(-1 * kMm, 1 * kMm), z(-0.25 * kMm, 0.25 * kMm);
  double worst = 0.0, worst_normal = 0.0;
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d p(xy(rng), xy(rng), 1 * kMm + z(rng));
    DistanceSample s;
    ASSERT_TRUE(field.Sample(p, &s)) << p.transpose();
    worst = std::max(worst, std::abs(s.distance_m - (p.z() - 1 * kMm)));
    worst_normal = std::max(worst_normal, (s.normal - Eigen::Vector3d::UnitZ()).norm());
    // The top face (z = +1 mm) is triangles 2 and 3 (procedural_meshes.h).
    EXPECT_TRUE(s.triangle == 2 || s.triangle == 3) << s.triangle;
  }
  EXPECT_LT(worst, 1e-10);
  EXPECT_LT(worst_normal, 1e-6);  // float storage of a unit vector
}

TEST(DistanceField, OnASphereItMeetsTheInterpolationBound) {
  // Icosphere of radius 5 mm (5 subdivisions: facets of ~0.17 mm, the mesh within a few um of the
  // sphere, computed below), voxels of 0.1 mm: the trilinear error near a wall of radius R is about
  // h^2 / (8 R) = 0.25 um. Against the mesh's exact distance (the BVH's closest point) at 3000
  // random points within 0.3 mm (the band) of the surface the field is within 2 um (measured 1.3 um, five
  // times the smooth bound: the kinks of a faceted mesh's distance, where facet bisectors meet).
  const double radius = 5 * kMm;
  const CollisionBody body = MakeBody(test::Icosphere(5, radius));
  DistanceFieldOptions o = FineOptions();
  DistanceField field;
  ASSERT_TRUE(DistanceField::Bake(body.mesh, body.bvh, o, &field).ok());
  // The mesh lies inside the sphere by at most the largest sagitta rho^2 / (2 R), rho a triangle's
  // circumradius (its vertices are on the sphere).
  double faceting = 0.0, max_rho = 0.0;
  for (const Eigen::Vector3i& t : body.mesh.triangles) {
    const Eigen::Vector3d& a = body.mesh.vertices_m[t[0]];
    const Eigen::Vector3d& b = body.mesh.vertices_m[t[1]];
    const Eigen::Vector3d& c = body.mesh.vertices_m[t[2]];
    const double rho = (a - b).norm() * (b - c).norm() * (c - a).norm() /
                       (2.0 * (b - a).cross(c - a).norm());
    faceting = std::max(faceting, rho * rho / (2.0 * radius));
    max_rho = std::max(max_rho, rho);
  }
  std::mt19937 rng(11);
  std::normal_distribution<double> g(0.0, 1.0);
  // The whole band: its outer cells take corners up to band + h sqrt 3 away, where the bake's
  // clamp starts, so this also checks that nothing within the band reads a clamped sample.
  std::uniform_real_distribution<double> off(-0.3 * kMm, 0.3 * kMm);
  double worst = 0.0, worst_angle = 0.0;
  for (int i = 0; i < 3000; ++i) {
    const Eigen::Vector3d dir = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
    const Eigen::Vector3d p = (radius + off(rng)) * dir;
    DistanceSample s;
    ASSERT_TRUE(field.Sample(p, &s));
    int tri = -1;
    SegmentTriangleClosest c;
    ASSERT_TRUE(body.bvh.FindClosestTriangle(body.mesh, p, p, 1 * kMm, &tri, &c));
    const Eigen::Vector3d pseudo = FeaturePseudoNormal(body.mesh, tri, c.feature, c.feature_index);
    const bool inside = (p - c.point_on_triangle_m).dot(pseudo) < 0.0;
    const double exact = inside ? -c.distance_m : c.distance_m;
    worst = std::max(worst, std::abs(s.distance_m - exact));
    worst_angle = std::max(worst_angle, std::acos(std::clamp(s.normal.dot(dir), -1.0, 1.0)));
    // The sphere's closed form |p| - R, within the faceting and the field's 2 um.
    EXPECT_NEAR(s.distance_m, p.norm() - radius, faceting + 2e-6);
  }
  // Beyond the band (up to 0.9 mm, where blocks still reach) the bake stores clamped values: the
  // field either has no block there or reads beyond the band, less the interpolation error, with
  // the right sign, so no contact can start there (a rod's reach is within the band).
  std::uniform_real_distribution<double> beyond(0.3 * kMm, 0.9 * kMm);
  int clamped_reads = 0;
  for (int i = 0; i < 3000; ++i) {
    const Eigen::Vector3d dir = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
    const double d = (i % 2 == 0 ? 1.0 : -1.0) * beyond(rng);
    const Eigen::Vector3d p = (radius + d) * dir;
    DistanceSample s;
    if (!field.Sample(p, &s)) continue;
    ++clamped_reads;
    EXPECT_GT(s.distance_m * d, 0.0) << "sign at " << d;
    EXPECT_GT(std::abs(s.distance_m), o.band_m - 2e-6 - faceting) << "at " << d;
  }
  EXPECT_GT(clamped_reads, 1000);
  // Measured 1.3 um and 0.017 rad; the normal is compared with the sphere's radial direction, from
  // which a facet's own normal departs by up to rho / R (0.02 rad).
  EXPECT_LT(worst, 2e-6);
  EXPECT_LT(worst_angle, 1.5 * max_rho / radius);
  std::printf("sphere: faceting %.3g m, field - mesh distance up to %.3g m, normal %.3g rad\n",
              faceting, worst, worst_angle);
}

TEST(DistanceField, TheNormalsJacobianIsItsDerivative) {
  // On a 5 mm sphere (the wall's curvature is what a contact step re-sampling the field needs):
  // d normal / d p from Sample against central differences of
  // the normal over 1 nm steps, which stay within one cell except where a step crosses a cell
  // face (the interpolated gradient is only C0 there: those points are skipped). Agreement to 1e-6
  // of the Jacobian's norm plus 1 / m (the differences' round-off: 1e-16 / 1e-9).
  const CollisionBody body = MakeBody(test::Icosphere(5, 5 * kMm));
  DistanceField field;
  ASSERT_TRUE(DistanceField::Bake(body.mesh, body.bvh, DistanceFieldOptions(), &field).ok());
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0.0, 1.0);
  std::uniform_real_distribution<double> off(-0.25 * kMm, 0.25 * kMm);
  const double step = 1e-9, h = field.voxel_m();
  int checked = 0;
  double worst_curvature = 0.0;
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3d dir = Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
    const Eigen::Vector3d p = (5 * kMm + off(rng)) * dir;
    bool near_face = false;
    for (int k = 0; k < 3; ++k) {
      const double f = p[k] / h - std::floor(p[k] / h);
      near_face = near_face || f < 1e-3 || f > 1 - 1e-3;
    }
    DistanceSample s;
    ASSERT_TRUE(field.Sample(p, &s, true));
    if (near_face) continue;
    Eigen::Matrix3d fd;
    for (int k = 0; k < 3; ++k) {
      DistanceSample a, b;
      ASSERT_TRUE(field.Sample(p + step * Eigen::Vector3d::Unit(k), &a));
      ASSERT_TRUE(field.Sample(p - step * Eigen::Vector3d::Unit(k), &b));
      fd.col(k) = (a.normal - b.normal) / (2 * step);
    }
    EXPECT_LT((fd - s.normal_jacobian).norm(), 1e-6 * s.normal_jacobian.norm() + 1.0) << "at " << p.transpose();
    worst_curvature = std::max(worst_curvature, s.normal_jacobian.norm());
    ++checked;
  }
  EXPECT_GT(checked, 400);
  // A sphere's d n / d p is (I - n n^T) / |p|: norm sqrt 2 / 5 mm = 283 / m; the interpolated
  // field's stays of that order (facets and the trilinear blend bend it locally).
  EXPECT_GT(worst_curvature, 100.0);
  EXPECT_LT(worst_curvature, 1e4);
  // Without the flag the Jacobian is left zero.
  DistanceSample plain;
  ASSERT_TRUE(field.Sample(5 * kMm * Eigen::Vector3d::UnitX(), &plain));
  EXPECT_EQ(plain.normal_jacobian, Eigen::Matrix3d::Zero());
}

TEST(DistanceField, OutsideTheBlocksAndNonFinitePointsGiveNothing) {
  const CollisionBody body = MakeBody(test::Box(Eigen::Vector3d(4 * kMm, 4 * kMm, 4 * kMm)));
  DistanceField field;
  ASSERT_TRUE(DistanceField::Bake(body.mesh, body.bvh, DistanceFieldOptions(), &field).ok());
  DistanceSample s;
  EXPECT_FALSE(field.Sample(Eigen::Vector3d(0.1, 0, 0), &s));  // 10 cm away
  EXPECT_FALSE(field.Sample(Eigen::Vector3d(std::nan(""), 0, 0), &s));
  EXPECT_FALSE(field.Sample(Eigen::Vector3d(0, 0, -std::numeric_limits<double>::infinity()), &s));
  // The box's centre is 4 mm deep, beyond the band and the blocks kept around it (blocks of
  // 0.8 mm whose centre is within band + half diagonal, 1 mm, of the surface).
  EXPECT_FALSE(field.Sample(Eigen::Vector3d::Zero(), &s));
  DistanceField empty;
  EXPECT_FALSE(empty.Sample(Eigen::Vector3d::Zero(), &s));
}

TEST(DistanceField, BadOptionsAreErrorsNamingTheField) {
  const CollisionBody body = MakeBody(test::Box(Eigen::Vector3d(1 * kMm, 1 * kMm, 1 * kMm)));
  DistanceField field;
  auto message = [&](const DistanceFieldOptions& o) {
    const Status s = DistanceField::Bake(body.mesh, body.bvh, o, &field);
    EXPECT_FALSE(s.ok());
    return s.message();
  };
  DistanceFieldOptions o;
  o.voxel_m = 0.0;
  EXPECT_NE(message(o).find("\"voxel\" must be in [1e-6, 1e-2] m"), std::string::npos) << message(o);
  o.voxel_m = std::nan("");
  EXPECT_NE(message(o).find("\"voxel\""), std::string::npos);
  o = DistanceFieldOptions();
  o.band_m = 0.5 * o.voxel_m;
  EXPECT_NE(message(o).find("\"band\" must be in [voxel, 0.05] m"), std::string::npos) << message(o);
  o = DistanceFieldOptions();
  o.max_samples = 1000;  // one block holds 729
  EXPECT_NE(message(o).find("max_samples = 1000"), std::string::npos) << message(o);
  EXPECT_TRUE(field.empty());  // nothing partial
  EXPECT_FALSE(DistanceField::Bake(TriangleMesh(), TriangleBvh(), DistanceFieldOptions(), &field).ok());
}


TEST(DistanceField, ABakeSplitIntoWorkItemsIsTheSameInAnyOrder) {
  // The bake's z-slabs are work items for the caller's threads (core::ParallelFor). Run here in
  // reverse order and interleaved (no threads in core tests; the haptics tests run real ones):
  // the field must equal the in-order bake to the bit, sample for sample.
  const CollisionBody body = MakeBody(test::Icosphere(4, 3 * kMm));
  DistanceFieldOptions o = FineOptions();
  DistanceField serial;
  ASSERT_TRUE(DistanceField::Bake(body.mesh, body.bvh, o, &serial).ok());
  int calls = 0, items = 0;
  const ParallelFor reversed = [&](int count, const std::function<void(int)>& item) {
    ++calls;
    items = count;
    for (int i = count - 1; i >= 0; i -= 2) item(i);
    for (int i = count - 2; i >= 0; i -= 2) item(i);
  };
  DistanceField split;
  ASSERT_TRUE(DistanceField::Bake(body.mesh, body.bvh, o, &split, reversed).ok());
  EXPECT_EQ(calls, 2);   // the kept blocks, then their samples
  EXPECT_GT(items, 1);  // the 6 mm sphere spans several slabs of 0.8 mm blocks
  ASSERT_EQ(split.num_blocks(), serial.num_blocks());
  ASSERT_EQ(split.num_samples(), serial.num_samples());
  EXPECT_EQ(split.memory_bytes(), serial.memory_bytes());
  // 20 000 random points over the sphere's box, inside and outside the blocks: every read identical.
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-3.4 * kMm, 3.4 * kMm);
  int sampled = 0;
  for (int i = 0; i < 20000; ++i) {
    const Eigen::Vector3d p(u(rng), u(rng), u(rng));
    DistanceSample a, b;
    const bool in_a = serial.Sample(p, &a, true), in_b = split.Sample(p, &b, true);
    ASSERT_EQ(in_a, in_b) << i;
    if (!in_a) continue;
    ++sampled;
    ASSERT_EQ(a.distance_m, b.distance_m) << i;
    ASSERT_EQ(a.normal, b.normal) << i;
    ASSERT_EQ(a.normal_jacobian, b.normal_jacobian) << i;
    ASSERT_EQ(a.triangle, b.triangle) << i;
  }
  EXPECT_GT(sampled, 1000);
  // max_samples is checked before any sample is stored, split or not.
  o.max_samples = 1000;
  DistanceField none;
  EXPECT_FALSE(DistanceField::Bake(body.mesh, body.bvh, o, &none, reversed).ok());
  EXPECT_TRUE(none.empty());
}

// A closed body with its baked field (default options) and the object placing it at the origin.
struct FieldBody {
  CollisionBody body;
  DistanceField field;
  std::vector<CollisionObject> objects;
  explicit FieldBody(TriangleMesh mesh) : body(MakeBody(std::move(mesh))) {
    EXPECT_TRUE(DistanceField::Bake(body.mesh, body.bvh, DistanceFieldOptions(), &field).ok());
    CollisionObject o;
    o.body = &body;
    o.field = &field;
    objects.push_back(o);
  }
};

// The field path's options: a 0.1 mm margin.
RodCollisionOptions FieldOptions() {
  RodCollisionOptions o;
  o.margin_m = 0.1 * kMm;
  o.method = CollisionMethod::kDistanceField;
  return o;
}

TEST(DistanceFieldCollision, ARodInASlotSeesBothWallsWithClosedFormDepths) {
  // A slot 0.42 mm wide (walls at z = +-0.21 mm); a rod of radius 0.2 mm along x at z = -0.06 mm:
  // it presses the lower wall 0.05 mm deep (normal +z) and is 0.07 mm from the upper one, inside
  // the margin of 0.1 mm (a near contact of depth -0.07 mm, normal -z). Every sample of the field
  // path reports both, with those depths to 1e-9 m (the grid's cells there lie on one side of the
  // slot's mid-plane, where the distance is linear and its interpolation exact; the float storage
  // of millimetres is 1e-10 m), keys kept from one tick to the next, and the exact path's deepest
  // contact agrees.
  const FieldBody slot(Slot(Eigen::Vector3d(3 * kMm, 3 * kMm, 1 * kMm), 0.42 * kMm));
  const std::vector<CollisionObject>& objects = slot.objects;
  const RodCapsules rod = StraightRod(Eigen::Vector3d(-1 * kMm, 0.1 * kMm, -0.06 * kMm),
                                      Eigen::Vector3d(1 * kMm, 0.1 * kMm, -0.06 * kMm), 2, 0.2 * kMm);
  RodCollisionOptions o = FieldOptions();
  RodCollider collider;
  ASSERT_TRUE(collider.Reset(2, 1, o).ok());
  std::vector<RodContact> contacts, again;
  RodCollisionStats stats;
  collider.Collide(objects, rod, &contacts, &stats);
  // n = ceil(1 mm / 0.2 mm) = 5 samples per element, element 0 also at t = 0: 11 points, 2 each.
  ASSERT_EQ(contacts.size(), 22u);
  int lower = 0, upper = 0;
  for (const RodContact& c : contacts) {
    if (c.normal.z() > 0.0) {
      ++lower;
      EXPECT_NEAR(c.penetration_depth_m, 0.05 * kMm, 1e-9);
      EXPECT_NEAR(c.point_on_mesh_m.z(), -0.21 * kMm, 1e-9);
    } else {
      ++upper;
      EXPECT_NEAR(c.penetration_depth_m, -0.07 * kMm, 1e-9);
      EXPECT_NEAR(c.point_on_mesh_m.z(), 0.21 * kMm, 1e-9);
    }
    EXPECT_LT((c.normal.cwiseAbs() - Eigen::Vector3d::UnitZ()).norm(), 1e-6);
  }
  EXPECT_EQ(lower, 11);
  EXPECT_EQ(upper, 11);
  collider.Collide(objects, rod, &again, &stats);
  ASSERT_EQ(again.size(), contacts.size());
  for (std::size_t i = 0; i < again.size(); ++i) EXPECT_EQ(again[i].key, contacts[i].key);

  RodCollisionOptions exact = o;
  exact.method = CollisionMethod::kExact;
  RodCollider exact_collider;
  ASSERT_TRUE(exact_collider.Reset(2, 1, exact).ok());
  std::vector<RodContact> exact_contacts;
  exact_collider.Collide(objects, rod, &exact_contacts, &stats);
  ASSERT_FALSE(exact_contacts.empty());
  double deepest = -1.0;
  for (const RodContact& c : exact_contacts) deepest = std::max(deepest, c.penetration_depth_m);
  EXPECT_NEAR(deepest, 0.05 * kMm, 1e-15);
}

TEST(DistanceFieldCollision, ARodPushedPastAThinPlatesMidPlaneKeepsItsEntrySide) {
  // A plate 0.4 mm thick (z in [-0.2, 0.2] mm); a rod of radius 0.2 mm along x comes down onto it
  // 10 um a tick from 0.05 mm above it to its axis 0.1 mm below the mid-plane (z = -0.1 mm).
  // Past z = 0 the nearest surface of the axis is the bottom face, whose normal points down; the
  // contacts keep the top face (coherence): normal +z, depth r + 0.2 mm - z to 1e-9 m, every tick.
  const FieldBody plate(test::Box(Eigen::Vector3d(3 * kMm, 3 * kMm, 0.2 * kMm)));
  const RodCollisionOptions o = FieldOptions();
  RodCollider collider;
  ASSERT_TRUE(collider.Reset(2, 1, o).ok());
  std::vector<RodContact> contacts;
  const double r = 0.2 * kMm;
  int pressing = 0, persisted = 0;
  for (double z = 0.45 * kMm; z >= -0.1 * kMm - 1e-12; z -= 0.01 * kMm) {
    const RodCapsules rod = StraightRod(Eigen::Vector3d(-1 * kMm, 0.1 * kMm, z),
                                        Eigen::Vector3d(1 * kMm, 0.1 * kMm, z), 2, r);
    RodCollisionStats stats;
    collider.Collide(plate.objects, rod, &contacts, &stats);
    const double expected = r + 0.2 * kMm - z;
    for (const RodContact& c : contacts) {
      // Every contact is the plate's top (no far-side probe: nothing above the rod in reach).
      EXPECT_GT(c.normal.z(), 1.0 - 1e-6) << "z = " << z;
      EXPECT_NEAR(c.penetration_depth_m, expected, 1e-9) << "z = " << z;
      pressing += c.penetration_depth_m > 0.0;
    }
    persisted += stats.persisted_contacts;
  }
  EXPECT_GT(pressing, 100);
  EXPECT_GT(persisted, 50) << "the axis spent 20 ticks below the top face, 10 past the mid-plane";
}

TEST(DistanceFieldCollision, ATickAllocatesNothingAndRepeatsBitForBit) {
  // The slot of the first collision test, the rod sliding along x 5 um a tick while it sinks
  // 1 um a tick into the lower wall: after the first call has reserved the contact list, no tick
  // allocates, and a second collider on the same input gives the same contacts, bit for bit.
  const FieldBody slot(Slot(Eigen::Vector3d(3 * kMm, 3 * kMm, 1 * kMm), 0.42 * kMm));
  const std::vector<CollisionObject>& objects = slot.objects;
  const RodCollisionOptions o = FieldOptions();
  RodCollider a, b;
  ASSERT_TRUE(a.Reset(4, 1, o).ok());
  ASSERT_TRUE(b.Reset(4, 1, o).ok());
  auto rod_at = [](int i) {
    const Eigen::Vector3d shift(5e-6 * i, 0.0, -1e-6 * i);
    return StraightRod(Eigen::Vector3d(-1 * kMm, 0, -0.02 * kMm) + shift,
                       Eigen::Vector3d(1 * kMm, 0, -0.02 * kMm) + shift, 4, 0.2 * kMm);
  };
  std::vector<RodContact> ca, cb;
  RodCollisionStats st;
  a.Collide(objects, rod_at(0), &ca, &st);  // reserves
  b.Collide(objects, rod_at(0), &cb, &st);
  std::vector<RodCapsules> rods;
  for (int i = 1; i <= 100; ++i) rods.push_back(rod_at(i));
  long total = 0;
  const long allocations = pliant::test::CountAllocations([&] {
    for (const RodCapsules& rod : rods) {
      a.Collide(objects, rod, &ca, &st);
      total += st.contacts;
    }
  });
  EXPECT_EQ(allocations, 0);
  EXPECT_GT(total, 1000);  // both walls at every sample
  for (const RodCapsules& rod : rods) b.Collide(objects, rod, &cb, &st);
  ASSERT_EQ(ca.size(), cb.size());
  for (std::size_t i = 0; i < ca.size(); ++i) {
    EXPECT_EQ(ca[i].penetration_depth_m, cb[i].penetration_depth_m);
    EXPECT_EQ(ca[i].normal, cb[i].normal);
    EXPECT_EQ(ca[i].key, cb[i].key);
  }
}

TEST(DistanceFieldCollision, WithoutAFieldTheObjectKeepsTheExactQuery) {
  const CollisionBody body = MakeBody(test::Box(Eigen::Vector3d(2 * kMm, 2 * kMm, 1 * kMm)));
  CollisionObject object;
  object.body = &body;  // no field
  const RodCapsules rod = StraightRod(Eigen::Vector3d(-1 * kMm, 0, 1.15 * kMm),
                                      Eigen::Vector3d(1 * kMm, 0, 1.15 * kMm), 2, 0.2 * kMm);
  RodCollisionOptions o;
  o.method = CollisionMethod::kDistanceField;
  RodCollider field_collider, exact_collider;
  ASSERT_TRUE(field_collider.Reset(2, 1, o).ok());
  o.method = CollisionMethod::kExact;
  ASSERT_TRUE(exact_collider.Reset(2, 1, o).ok());
  std::vector<RodContact> a, b;
  field_collider.Collide({object}, rod, &a, nullptr);
  exact_collider.Collide({object}, rod, &b, nullptr);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_FALSE(a.empty());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].penetration_depth_m, b[i].penetration_depth_m);
    EXPECT_EQ(a[i].normal, b[i].normal);
  }
}

}  // namespace
}  // namespace pliant::core
