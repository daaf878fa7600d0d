// Capsule-mesh narrow phase: exact segment-triangle closest points, the contact normal rule (unit,
// signed by pseudo-normals, continuous across edges and vertices) and analytic penetration depths.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include "allocation_count.h"
#include "pliant/core/capsule_mesh_query.h"
#include "pliant/core/triangle_bvh.h"
#include "pliant/core/triangle_mesh.h"
#include "procedural_meshes.h"

namespace pliant::core {
namespace {

using test::Box;
using test::FlatGrid;
using test::Icosphere;

// Minimum over t of the point-triangle distance of p + t (q - p) by golden section (the distance is
// convex in t): an independent check of the segment-edge logic.
double GoldenSectionDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& q,
                             const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                             const Eigen::Vector3d& c) {
  auto f = [&](double t) {
    const Eigen::Vector3d x = p + t * (q - p);
    return ClosestSegmentTriangle(x, x, a, b, c).distance_m;
  };
  const double g = (std::sqrt(5.0) - 1.0) / 2.0;
  double lo = 0.0, hi = 1.0;
  for (int i = 0; i < 200; ++i) {
    const double m1 = hi - g * (hi - lo), m2 = lo + g * (hi - lo);
    if (f(m1) < f(m2)) hi = m2; else lo = m1;
  }
  return std::min({f(0.0), f(1.0), f(0.5 * (lo + hi))});
}

Eigen::Vector3d RandomPoint(std::mt19937* rng, double lo, double hi) {
  std::uniform_real_distribution<double> u(lo, hi);
  return {u(*rng), u(*rng), u(*rng)};
}

TEST(CapsuleMesh, SegmentTriangleClosestMatchesIndependentMinimum) {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 2000; ++trial) {
    const Eigen::Vector3d a = RandomPoint(&rng, -1, 1), b = RandomPoint(&rng, -1, 1),
                          c = RandomPoint(&rng, -1, 1);
    const Eigen::Vector3d p = RandomPoint(&rng, -1.5, 1.5), q = RandomPoint(&rng, -1.5, 1.5);
    const SegmentTriangleClosest r = ClosestSegmentTriangle(p, q, a, b, c);
    EXPECT_NEAR(r.distance_m, GoldenSectionDistance(p, q, a, b, c), 1e-9);
    EXPECT_NEAR((r.point_on_segment_m - r.point_on_triangle_m).norm(), r.distance_m, 1e-15);
    EXPECT_LE((r.point_on_segment_m - (p + r.segment_t * (q - p))).norm(), 1e-15);
  }
}

TEST(CapsuleMesh, SegmentCrossingTriangleGivesZeroDistanceAndIntersectionPoint) {
  const Eigen::Vector3d a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
  const Eigen::Vector3d p(0.2, 0.3, -0.4), q(0.3, 0.1, 0.6);  // crosses z = 0 at t = 0.4
  const SegmentTriangleClosest r = ClosestSegmentTriangle(p, q, a, b, c);
  EXPECT_EQ(r.distance_m, 0.0);
  EXPECT_NEAR(r.segment_t, 0.4, 1e-15);
  const Eigen::Vector3d x(0.24, 0.22, 0.0);
  EXPECT_LE((r.point_on_triangle_m - x).norm(), 1e-15);
  EXPECT_LE((r.point_on_segment_m - x).norm(), 1e-15);
  EXPECT_EQ(r.feature, TriangleFeature::kFace);
}

TEST(CapsuleMesh, CapsuleIntersectingPlaneHasAnalyticPenetrationDepth) {
  // Flat grid z = 0 (normal +z, the solid below). Equal radii: depth = r - z of the lowest axis
  // point, also when the axis is below the plane (signed distance < 0); a tapered capsule whose
  // lower end is the closest point: depth = r_a - z_a.
  const TriangleMesh grid = FlatGrid(20, 0.001);
  TriangleBvh bvh;
  bvh.Build(grid);
  struct Case {
    Eigen::Vector3d a, b;
    double ra, rb, depth;
  };
  const Case cases[] = {
      {{0.0052, 0.0071, 0.0003}, {0.0121, 0.0093, 0.0003}, 0.0005, 0.0005, 0.0002},
      {{0.0052, 0.0071, -0.0001}, {0.0121, 0.0093, -0.0001}, 0.0005, 0.0005, 0.0006},
      {{0.0052, 0.0071, 0.0001}, {0.0091, 0.0113, 0.0021}, 0.0004, 0.0004, 0.0003},
      {{0.0052, 0.0071, 0.0002}, {0.0091, 0.0113, 0.0012}, 0.0005, 0.0003, 0.0003},
  };
  for (const Case& k : cases) {
    const Capsule cap{k.a, k.b, k.ra, k.rb};
    ContactPoint cp;
    int count = -1;
    EXPECT_EQ(QueryCapsuleMesh(grid, bvh, cap, 1, &cp, &count), 1);
    ASSERT_EQ(count, 1);
    EXPECT_NEAR(cp.penetration_depth_m, k.depth, 1e-15);
    EXPECT_LE((cp.normal - Eigen::Vector3d::UnitZ()).norm(), 1e-12);
    EXPECT_NEAR(cp.point_on_mesh_m.z(), 0.0, 1e-18);
  }
}

TEST(CapsuleMesh, NormalIsUnitAndLeadsOutOfTheBoxFromInside) {
  // Axis inside the box near the +x face: signed distance < 0, normal +x, depth r + distance.
  const TriangleMesh box = Box(Eigen::Vector3d(0.005, 0.005, 0.005));
  TriangleBvh bvh;
  bvh.Build(box);
  const Capsule cap{{0.0045, -0.001, 0.0005}, {0.0045, 0.002, -0.001}, 0.001, 0.001};
  ContactPoint cp;
  int count = 0;
  ASSERT_EQ(QueryCapsuleMesh(box, bvh, cap, 1, &cp, &count), 1);
  EXPECT_NEAR(cp.signed_distance_m, -0.0005, 1e-15);
  EXPECT_NEAR(cp.penetration_depth_m, 0.0015, 1e-15);
  EXPECT_LE((cp.normal - Eigen::Vector3d::UnitX()).norm(), 1e-12);
  // Random capsules near a sphere: every normal is unit.
  const TriangleMesh sphere = Icosphere(3, 0.01);
  TriangleBvh sbvh;
  sbvh.Build(sphere);
  std::mt19937 rng(3);
  int hits = 0;
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3d a = RandomPoint(&rng, -0.012, 0.012);
    const Capsule c{a, a + RandomPoint(&rng, -0.003, 0.003), 0.002, 0.001};
    if (QueryCapsuleMesh(sphere, sbvh, c, 1, &cp, &count) == 0) continue;
    ++hits;
    EXPECT_NEAR(cp.normal.norm(), 1.0, 1e-14);
    EXPECT_GT(cp.penetration_depth_m, 0.0);
  }
  EXPECT_GT(hits, 50);
}

// Slides `cap` by `step` n times; checks |delta normal| <= bound(distance) each step and returns
// the largest change seen.
double SlideAndCheck(const TriangleMesh& mesh, const TriangleBvh& bvh, Capsule cap,
                     const Eigen::Vector3d& step, int n, int* features_seen) {
  ContactPoint prev, cp;
  int count = 0;
  EXPECT_EQ(QueryCapsuleMesh(mesh, bvh, cap, 1, &prev, &count), 1);
  double worst = 0.0;
  int changes = 0;
  for (int i = 0; i < n; ++i) {
    cap.a_m += step;
    cap.b_m += step;
    EXPECT_EQ(QueryCapsuleMesh(mesh, bvh, cap, 1, &cp, &count), 1);
    if (count != 1) return worst;
    const double change = (cp.normal - prev.normal).norm();
    // The closest-point direction is 2 |step| / d Lipschitz (file comment of capsule_mesh_query.h),
    // plus round-off: the closest point carries ~1e-13 of the 1 mm edge, over d ~ 0.1 mm.
    const double bound = 2.0 * step.norm() / std::min(cp.distance_m, prev.distance_m) + 1e-10;
    EXPECT_LE(change, bound) << "step " << i;
    worst = std::max(worst, change);
    changes += (cp.feature != prev.feature);
    prev = cp;
  }
  *features_seen = changes;
  return worst;
}

TEST(CapsuleMesh, NormalVariesContinuouslyAcrossGridEdge) {
  // Over a flat grid every feature's normal is +z; sliding across the diagonal and the grid lines
  // (above, then with the axis crossing the plane) must keep it there.
  const TriangleMesh grid = FlatGrid(10, 0.001);
  TriangleBvh bvh;
  bvh.Build(grid);
  int changes = 0;
  const Capsule above{{0.0031, 0.0042, 0.0002}, {0.0036, 0.0047, 0.0003}, 0.0004, 0.0004};
  EXPECT_LE(SlideAndCheck(grid, bvh, above, Eigen::Vector3d(1e-6, 0.3e-6, 0), 2000, &changes),
            1e-10);
  EXPECT_GT(changes, 0);
  // Axis crossing the plane: distance 0, the pseudo-normals rule; all equal +z.
  Capsule crossing{{0.0031, 0.0042, -0.0002}, {0.0036, 0.0047, 0.0003}, 0.0004, 0.0004};
  ContactPoint cp;
  int count = 0;
  for (int i = 0; i < 2000; ++i) {
    crossing.a_m.x() += 1e-6;
    crossing.b_m.x() += 1e-6;
    ASSERT_EQ(QueryCapsuleMesh(grid, bvh, crossing, 1, &cp, &count), 1);
    EXPECT_EQ(cp.distance_m, 0.0);
    EXPECT_LE((cp.normal - Eigen::Vector3d::UnitZ()).norm(), 1e-12);
  }
}

TEST(CapsuleMesh, NormalVariesContinuouslyAcrossIcosphereVertexAndEdge) {
  // A short segment tangent to the sphere at height h above a vertex slides across it in steps of
  // 1e-7 m; the normal turns by at most 2 |step| / d per step (d ~ h), and the closest feature does
  // pass through vertex and edge regions.
  const double radius = 0.01;
  const TriangleMesh sphere = Icosphere(3, radius);
  TriangleBvh bvh;
  bvh.Build(sphere);
  const Eigen::Vector3d vertex = sphere.vertices_m[0];
  const Eigen::Vector3d n = vertex.normalized();
  const Eigen::Vector3d u = n.unitOrthogonal(), w = n.cross(u);
  const double h = 0.0001;
  const Eigen::Vector3d center = vertex + h * n - 0.001 * u;
  const Capsule cap{center - 0.0002 * w, center + 0.0002 * w, 0.0003, 0.0003};
  int changes = 0;
  const double worst = SlideAndCheck(sphere, bvh, cap, 1e-7 * u, 20000, &changes);
  EXPECT_GT(changes, 1);
  EXPECT_GT(worst, 0.0);
}

TEST(CapsuleMesh, QueryReportsNothingOutOfReachAndCountsPastCapacity) {
  const TriangleMesh grid = FlatGrid(4, 0.001);
  TriangleBvh bvh;
  bvh.Build(grid);
  ContactPoint cp;
  int count = -1;
  const Capsule far{{0.001, 0.001, 0.0011}, {0.002, 0.002, 0.0012}, 0.001, 0.001};
  EXPECT_EQ(QueryCapsuleMesh(grid, bvh, far, 1, &cp, &count), 0);
  EXPECT_EQ(count, 0);
  const Capsule near{{0.001, 0.001, 0.0005}, {0.002, 0.002, 0.0005}, 0.001, 0.001};
  EXPECT_EQ(QueryCapsuleMesh(grid, bvh, near, 0, &cp, &count), 1);
  EXPECT_EQ(count, 0);
}

// QueryCapsuleMeshFeatures with a scratch of `capacity` triangles through a point and `candidates`
// within reach; returns the features.
std::vector<ContactPoint> Features(const TriangleMesh& mesh, const TriangleBvh& bvh,
                                   const Capsule& cap, const CapsuleQueryOptions& options = {},
                                   int capacity = 256, int* overflow = nullptr,
                                   int candidates = kDefaultCandidateTriangles) {
  CapsuleQueryScratch scratch;
  scratch.Reserve(capacity, candidates);
  std::vector<ContactPoint> out(64);
  int count = 0;
  const int found = QueryCapsuleMeshFeatures(mesh, bvh, cap, options, &scratch,
                                             static_cast<int>(out.size()), out.data(), &count,
                                             overflow);
  EXPECT_EQ(found, count);
  out.resize(count);
  return out;
}

TEST(CapsuleMesh, FeaturesOfConvexMeshSeenFromOutsideAreTheSingleClosestOne) {
  // Outside a convex mesh the distance to the surface is the distance to a convex set: its local
  // minima are global, so every reported feature must be QueryCapsuleMesh's, exactly once.
  const TriangleMesh sphere = Icosphere(3, 0.01);
  TriangleBvh bvh;
  bvh.Build(sphere);
  std::mt19937 rng(7);
  int tested = 0;
  for (int i = 0; i < 3000; ++i) {
    const Eigen::Vector3d a = RandomPoint(&rng, -0.012, 0.012);
    const Capsule cap{a, a + RandomPoint(&rng, -0.004, 0.004), 0.001, 0.0015};
    ContactPoint single;
    int count = 0;
    if (QueryCapsuleMesh(sphere, bvh, cap, 1, &single, &count) == 0) continue;
    if (single.signed_distance_m <= 0.0) continue;  // axis inside or touching: not this property
    ++tested;
    const std::vector<ContactPoint> f = Features(sphere, bvh, cap);
    ASSERT_EQ(f.size(), 1u) << "capsule " << i;
    // Same distance (the two may hold the closest point through different triangles of one
    // vertex or edge): a few ulps of 1e-2 m.
    EXPECT_NEAR(f[0].distance_m, single.distance_m, 1e-17);
    EXPECT_LE((f[0].normal - single.normal).norm(), 1e-12);
  }
  EXPECT_GT(tested, 200);
}

TEST(CapsuleMesh, FeaturesGiveOneContactOverAConvexEdgeAndOnePerFaceInsideACorner) {
  // A box seen from outside: over its top face near the edge x = z = 5 mm, over the edge, and over
  // the face diagonal (both top triangles equidistant): one feature each. Axis parallel to the
  // edge (non-unique closest pairs) and oblique.
  const TriangleMesh box = Box(Eigen::Vector3d(0.005, 0.005, 0.005));
  TriangleBvh bvh;
  bvh.Build(box);
  for (const Eigen::Vector3d& axis :
       {Eigen::Vector3d(0, 0.001, 0), Eigen::Vector3d(0.0003, 0.001, 0.0001)}) {
    for (double x : {0.0049, 0.004999999, 0.005, 0.0051, 0.0}) {
      const Eigen::Vector3d c(x, 0.0003, 0.0052);
      const std::vector<ContactPoint> f = Features(box, bvh, {c - axis, c + axis, 0.0003, 0.0003});
      EXPECT_EQ(f.size(), 1u) << "x " << x;
    }
  }
  // Inside the box near a corner the axis is near three faces: three ways out, one per face.
  const std::vector<ContactPoint> corner =
      Features(box, bvh, {{0.0048, 0.0047, 0.0046}, {0.00481, 0.00471, 0.00461}, 0.001, 0.001});
  ASSERT_EQ(corner.size(), 3u);
  EXPECT_NEAR(corner[0].penetration_depth_m, 0.001 + 0.0002 - 0.00001, 1e-15);  // +x face
  for (const ContactPoint& k : corner) EXPECT_LT(k.signed_distance_m, 0.0);
}

TEST(CapsuleMesh, FeaturesHonourMarginOneSidednessAndCountOverflow) {
  const TriangleMesh grid = FlatGrid(20, 0.0005);
  TriangleBvh bvh;
  bvh.Build(grid);
  // Axis 0.35 mm above, radius 0.3 mm: no contact, but a near contact with a 0.1 mm margin.
  const Capsule above{{0.002, 0.003, 0.00035}, {0.004, 0.0041, 0.00035}, 0.0003, 0.0003};
  EXPECT_TRUE(Features(grid, bvh, above).empty());
  CapsuleQueryOptions margin;
  margin.margin_m = 0.0001;
  const std::vector<ContactPoint> near = Features(grid, bvh, above, margin);
  ASSERT_EQ(near.size(), 1u);
  EXPECT_NEAR(near[0].penetration_depth_m, -0.00005, 1e-16);
  // Behind (z < 0): a contact of a closed mesh (inside), none of a one-sided surface.
  const Capsule below{{0.002, 0.003, -0.0001}, {0.004, 0.0041, -0.0001}, 0.0003, 0.0003};
  ASSERT_EQ(Features(grid, bvh, below).size(), 1u);
  CapsuleQueryOptions one_sided;
  one_sided.one_sided = true;
  EXPECT_TRUE(Features(grid, bvh, below, one_sided).empty());
  // A scratch of 4 triangles (through a point and within reach, so the query falls back to the
  // separate searches, which use the point query): the overflow is counted and the deepest
  // contact still exact. With room for the triangles in reach nothing is left unexamined.
  int overflow = 0;
  const Capsule tilted{{0.002, 0.003, 0.0001}, {0.004, 0.0041, 0.0002}, 0.0003, 0.0003};
  const std::vector<ContactPoint> few = Features(grid, bvh, tilted, {}, 4, &overflow, 4);
  EXPECT_GT(overflow, 0);
  Features(grid, bvh, tilted, {}, 4, &overflow);
  EXPECT_EQ(overflow, 0);
  ASSERT_GE(few.size(), 1u);
  EXPECT_NEAR(few[0].penetration_depth_m, 0.0002, 1e-16);
}


// A curved open tube (a canal): `rings` circles of `around` vertices of radius r about an arc of
// radius R and angle `angle` in the x-z plane, faces wound so that their normals point to the axis.
TriangleMesh CurvedTube(int rings, int around, double r, double R, double angle) {
  std::vector<Eigen::Vector3d> v;
  std::vector<Eigen::Vector3i> f;
  for (int j = 0; j < rings; ++j) {
    const double th = angle * j / (rings - 1);
    const Eigen::Vector3d c(R * (1.0 - std::cos(th)), 0.0, R * std::sin(th));
    const Eigen::Vector3d n(std::cos(th), 0.0, -std::sin(th));  // towards the arc's centre
    for (int i = 0; i < around; ++i) {
      const double ph = 2.0 * 3.141592653589793 * i / around;
      v.push_back(c + r * (std::cos(ph) * n + std::sin(ph) * Eigen::Vector3d::UnitY()));
    }
  }
  auto id = [around](int i, int j) { return j * around + (i % around); };
  for (int j = 0; j + 1 < rings; ++j)
    for (int i = 0; i < around; ++i) {
      f.emplace_back(id(i, j), id(i + 1, j + 1), id(i + 1, j));
      f.emplace_back(id(i, j), id(i, j + 1), id(i + 1, j + 1));
    }
  TriangleMesh mesh;
  EXPECT_TRUE(MakeTriangleMesh(v, f, &mesh).ok());
  return mesh;
}

// True when two contacts are the same to the bit (every field).
bool SameBits(const ContactPoint& x, const ContactPoint& y) {
  return x.point_on_mesh_m == y.point_on_mesh_m && x.point_on_segment_m == y.point_on_segment_m &&
         x.segment_t == y.segment_t && x.distance_m == y.distance_m &&
         x.signed_distance_m == y.signed_distance_m &&
         x.penetration_depth_m == y.penetration_depth_m && x.normal == y.normal &&
         x.triangle == y.triangle && x.feature == y.feature && x.feature_index == y.feature_index;
}

// The query (one gather, the searches sharing a heap) against the reference (separate BVH
// searches) on `capsules`: the same return, count and contacts to the bit, and no allocation.
// Returns the number of capsules that had at least one contact.
int ExpectQueryMatchesReference(const TriangleMesh& mesh, const std::vector<Capsule>& capsules,
                                const std::vector<CapsuleQueryOptions>& options, int* multi) {
  TriangleBvh bvh;
  bvh.Build(mesh);
  CapsuleQueryScratch scratch, reference_scratch;
  scratch.Reserve(512);
  reference_scratch.Reserve(512);
  ContactPoint out[kMaxFeatureQueries], ref[kMaxFeatureQueries];
  int with_contact = 0;
  for (std::size_t i = 0; i < capsules.size(); ++i) {
    const CapsuleQueryOptions& o = options[i % options.size()];
    for (int max_contacts : {kMaxFeatureQueries, 1}) {
      int count = -1, ref_count = -2, overflow = -1, ref_overflow = -2, found = -1;
      const long allocations = pliant::test::CountAllocations([&] {
        found = QueryCapsuleMeshFeatures(mesh, bvh, capsules[i], o, &scratch, max_contacts, out,
                                         &count, &overflow);
      });
      const int ref_found = internal::QueryCapsuleMeshFeaturesReference(
          mesh, bvh, capsules[i], o, &reference_scratch, max_contacts, ref, &ref_count,
          &ref_overflow);
      EXPECT_EQ(allocations, 0) << "capsule " << i;
      if (found != ref_found || count != ref_count) {
        ADD_FAILURE() << "capsule " << i << ": found " << found << " (reference " << ref_found
                      << "), count " << count << " (reference " << ref_count << ")";
        continue;
      }
      EXPECT_EQ(overflow, 0) << "capsule " << i;
      EXPECT_EQ(ref_overflow, 0) << "capsule " << i;
      for (int k = 0; k < count; ++k) {
        EXPECT_TRUE(SameBits(out[k], ref[k])) << "capsule " << i << " contact " << k;
      }
      if (max_contacts > 1) {
        with_contact += count > 0;
        *multi += count > 1;
      }
    }
  }
  return with_contact;
}

TEST(CapsuleMesh, FeaturesMatchSeparateSearchesBitForBitInATubeASphereAndOnAGrid) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<CapsuleQueryOptions> options(4);
  options[1].margin_m = 5e-5;
  options[2].one_sided = true;
  options[3].margin_m = 2e-5;
  options[3].one_sided = true;

  // A canal: 0.3 mm radius, 6 mm arc radius, 0.6 rad, 200 x 40 vertices (15,600 triangles, edges
  // of 18 and 47 um, so a 1 mm element has hundreds within reach). Elements near the axis, across
  // it and through the wall.
  const double R = 0.006, angle = 0.6, r = 0.0003;
  const TriangleMesh tube = CurvedTube(200, 40, r, R, angle);
  std::vector<Capsule> in_tube;
  for (int i = 0; i < 1500; ++i) {
    const double th = angle * (0.05 + 0.9 * u(rng));
    const Eigen::Vector3d c(R * (1.0 - std::cos(th)), 0.0, R * std::sin(th));
    const Eigen::Vector3d t(std::sin(th), 0.0, std::cos(th));
    const Eigen::Vector3d off = RandomPoint(&rng, -1.2 * r, 1.2 * r);
    const Eigen::Vector3d dir = (t + 0.3 * RandomPoint(&rng, -1, 1)).normalized();
    const double half = 0.0002 + 0.0006 * u(rng);
    const double ra = r * (0.3 + 0.8 * u(rng)), rb = i % 3 == 0 ? ra : r * (0.3 + 0.8 * u(rng));
    in_tube.push_back({c + off - half * dir, c + off + half * dir, ra, rb});
  }
  int multi = 0;
  // Coverage, not accuracy (974 of 1500 touch, 142 with several contacts, at seed 11): the walls
  // give several contacts, so the greedy selection beyond the first search is exercised.
  EXPECT_GT(ExpectQueryMatchesReference(tube, in_tube, options, &multi), 800);
  EXPECT_GT(multi, 100);

  // A sphere from inside and outside (distinct minima only inside).
  const TriangleMesh sphere = Icosphere(3, 0.002);
  std::vector<Capsule> at_sphere;
  for (int i = 0; i < 1500; ++i) {
    const Eigen::Vector3d a = RandomPoint(&rng, -0.0024, 0.0024);
    at_sphere.push_back({a, a + RandomPoint(&rng, -0.001, 0.001), 0.0002 + 0.0008 * u(rng),
                         0.0002 + 0.0008 * u(rng)});
  }
  multi = 0;
  EXPECT_GT(ExpectQueryMatchesReference(sphere, at_sphere, options, &multi), 300);

  // A grid with capsule ends on grid points and axes along grid lines and diagonals: many
  // triangles at exactly the same distance, so the tie-breaking of the searches is exercised.
  const double h = 0.0005;
  const TriangleMesh grid = FlatGrid(20, h);
  std::vector<Capsule> on_grid;
  std::uniform_int_distribution<int> cell(2, 18), step(-2, 2), height(-2, 3);
  for (int i = 0; i < 1500; ++i) {
    const Eigen::Vector3d a(h * cell(rng), h * cell(rng), 0.25 * h * height(rng));
    const Eigen::Vector3d b = a + Eigen::Vector3d(h * step(rng), h * step(rng),
                                                  i % 2 == 0 ? 0.0 : 0.25 * h * height(rng));
    const double radius = 0.25 * h * (1 + i % 4);
    on_grid.push_back({a, b, radius, i % 5 == 0 ? 0.5 * radius : radius});
  }
  multi = 0;
  EXPECT_GT(ExpectQueryMatchesReference(grid, on_grid, options, &multi), 500);
}

TEST(CapsuleMesh, FeaturesFallBackToSeparateSearchesWhenTheTrianglesInReachOverflow) {
  // Room for 8 candidate triangles: an element among hundreds takes the separate searches, with
  // the same contacts as a scratch with room for all.
  const TriangleMesh tube = CurvedTube(200, 40, 0.0003, 0.006, 0.6);
  TriangleBvh bvh;
  bvh.Build(tube);
  const Capsule cap{{0.0004, 0.0001, 0.0025}, {0.0008, -0.0001, 0.0031}, 0.00025, 0.00025};
  const std::vector<ContactPoint> small = Features(tube, bvh, cap, {}, 256, nullptr, 8);
  const std::vector<ContactPoint> large = Features(tube, bvh, cap, {}, 256, nullptr);
  ASSERT_GE(large.size(), 2u);
  ASSERT_EQ(small.size(), large.size());
  for (std::size_t k = 0; k < large.size(); ++k) EXPECT_TRUE(SameBits(small[k], large[k]));
}

}  // namespace
}  // namespace pliant::core
