// Triangle meshes and their BVH: validation messages, pseudo-normals, and BVH queries equal to brute
// force over all triangles on procedural meshes (icosphere, flat grid, box) for random segments.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include "pliant/core/capsule_mesh_query.h"
#include "pliant/core/triangle_bvh.h"
#include "pliant/core/triangle_mesh.h"
#include "procedural_meshes.h"

namespace pliant::core {
namespace {

using test::Box;
using test::FlatGrid;
using test::Icosphere;

Eigen::Vector3d RandomPoint(std::mt19937* rng, double lo, double hi) {
  std::uniform_real_distribution<double> u(lo, hi);
  return {u(*rng), u(*rng), u(*rng)};
}

// A random point in the mesh's bounding box grown by 20 % of its extent (at least 2 mm) per side.
Eigen::Vector3d RandomPointNear(const TriangleMesh& mesh, std::mt19937* rng) {
  Eigen::Vector3d lo = mesh.vertices_m[0], hi = lo;
  for (const auto& v : mesh.vertices_m) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  const Eigen::Vector3d grow = (0.2 * (hi - lo)).cwiseMax(Eigen::Vector3d::Constant(0.002));
  lo -= grow;
  hi += grow;
  std::uniform_real_distribution<double> u(0.0, 1.0);
  return lo + Eigen::Vector3d(u(*rng), u(*rng), u(*rng)).cwiseProduct(hi - lo);
}

std::vector<TriangleMesh> TestMeshes() {
  std::vector<TriangleMesh> meshes;
  meshes.push_back(Icosphere(4, 0.01));
  meshes.push_back(FlatGrid(24, 0.001));
  meshes.push_back(Box(Eigen::Vector3d(0.006, 0.004, 0.008)));
  return meshes;
}

TEST(TriangleMesh, ValidationNamesTheBadTriangleOrVertex) {
  std::vector<Eigen::Vector3d> v = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {2, 2, 0}};
  TriangleMesh mesh;
  Status s = MakeTriangleMesh(v, {{0, 1, 2}, {0, 1, 7}}, &mesh);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("triangle 1 index 7"), std::string::npos) << s.message();
  s = MakeTriangleMesh(v, {{0, 1, 2}, {1, 1, 2}}, &mesh);
  EXPECT_NE(s.message().find("triangle 1 is degenerate"), std::string::npos) << s.message();
  s = MakeTriangleMesh({{0, 0, 0}, {1, 0, 0}, {2, 0, 0}}, {{0, 1, 2}}, &mesh);
  EXPECT_NE(s.message().find("triangle 0 is degenerate (zero area)"), std::string::npos);
  v[3].y() = std::numeric_limits<double>::quiet_NaN();
  s = MakeTriangleMesh(v, {{0, 1, 2}}, &mesh);
  EXPECT_NE(s.message().find("vertex 3 must be finite"), std::string::npos) << s.message();
  s = MakeTriangleMesh({}, {}, &mesh);
  EXPECT_NE(s.message().find(">= 1 triangle (got 0)"), std::string::npos) << s.message();
}

TEST(TriangleMesh, ThicknessCheckRefusesFacesLyingOnEachOtherWithOppositeSides) {
  // A closed sphere and an open one-sided sheet have thickness (or need none); a "pillow" of two
  // coincident triangles of opposite sides, and an icosphere flattened onto z = 0 and welded
  // (a flattened scan), do not: their normals cancel at every vertex (issue 14, item 9).
  EXPECT_TRUE(CheckMeshThickness(Icosphere(2, 1.0)).ok());
  TriangleMesh sheet;
  ASSERT_TRUE(MakeTriangleMesh({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 1, 2}}, &sheet).ok());
  EXPECT_TRUE(CheckMeshThickness(sheet).ok());
  TriangleMesh pillow;
  ASSERT_TRUE(MakeTriangleMesh({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 1, 2}, {0, 2, 1}}, &pillow).ok());
  const Status s = CheckMeshThickness(pillow);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.message().rfind("the mesh has no thickness at 3 of its 3 vertices, the first at (0, 0, 0) m", 0), 0u)
      << s.message();
  // Flattened icosphere: weld the vertices that land on one point, drop the faces that collapse.
  const TriangleMesh ico = Icosphere(2, 1.0);
  std::vector<Eigen::Vector3d> points;
  std::vector<int> index(ico.vertices_m.size());
  for (std::size_t v = 0; v < ico.vertices_m.size(); ++v) {
    const Eigen::Vector3d p(ico.vertices_m[v].x(), ico.vertices_m[v].y(), 0.0);
    int found = -1;
    for (std::size_t q = 0; q < points.size() && found < 0; ++q) {
      if ((points[q] - p).norm() < 1e-12) found = static_cast<int>(q);
    }
    if (found < 0) {
      found = static_cast<int>(points.size());
      points.push_back(p);
    }
    index[v] = found;
  }
  std::vector<Eigen::Vector3i> faces;
  for (const Eigen::Vector3i& t : ico.triangles) {
    const Eigen::Vector3i f(index[t[0]], index[t[1]], index[t[2]]);
    const Eigen::Vector3d& a = points[f[0]];
    if ((points[f[1]] - a).cross(points[f[2]] - a).norm() > 1e-9) faces.push_back(f);
  }
  TriangleMesh flat;
  ASSERT_TRUE(MakeTriangleMesh(points, faces, &flat).ok());
  const Status f = CheckMeshThickness(flat);
  EXPECT_FALSE(f.ok());
  EXPECT_NE(f.message().find("a flattened or zero-thickness mesh"), std::string::npos) << f.message();
}

TEST(TriangleMesh, PseudoNormalsAreUnitAndOutwardOnClosedMeshes) {
  // On a sphere the vertex pseudo-normal is the radial direction to within the facet angle; on a box
  // a corner's is the normalised (+-1, +-1, +-1) (three right angles, equal weights), an edge's the
  // normalised sum of its two faces.
  const TriangleMesh sphere = Icosphere(3, 1.0);
  for (int v = 0; v < sphere.num_vertices(); ++v) {
    EXPECT_NEAR(sphere.vertex_normals[v].norm(), 1.0, 1e-15);
    EXPECT_GT(sphere.vertex_normals[v].dot(sphere.vertices_m[v].normalized()), 1.0 - 1e-3);
  }
  for (int t = 0; t < sphere.num_triangles(); ++t) {
    const Eigen::Vector3i& tri = sphere.triangles[t];
    EXPECT_GT(sphere.face_normals[t].dot(sphere.vertices_m[tri[0]]), 0.0);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(sphere.edge_normals[3 * t + k].norm(), 1.0, 1e-15);
  }
  const TriangleMesh box = Box(Eigen::Vector3d(1, 2, 3));
  for (int v = 0; v < box.num_vertices(); ++v) {
    const Eigen::Vector3d expected = box.vertices_m[v].cwiseSign() / std::sqrt(3.0);
    EXPECT_LE((box.vertex_normals[v] - expected).norm(), 1e-15);
  }
  for (int t = 0; t < box.num_triangles(); ++t) {
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d& n = box.edge_normals[3 * t + k];
      const Eigen::Vector3d& p = box.vertices_m[box.triangles[t][k]];
      const Eigen::Vector3d& q = box.vertices_m[box.triangles[t][(k + 1) % 3]];
      // A box edge (two coordinates shared) gets two equal components; a face diagonal the face normal.
      const int shared = (p.array() == q.array()).count();
      if (shared == 2) {
        EXPECT_NEAR(n.cwiseAbs().maxCoeff(), 1.0 / std::sqrt(2.0), 1e-15);
      } else {
        EXPECT_LE((n - box.face_normals[t]).norm(), 1e-15);
      }
    }
  }
}

TEST(TriangleBvh, TreeIsBalancedWithSmallLeavesCoveringEveryTriangleOnce) {
  for (const TriangleMesh& mesh : TestMeshes()) {
    TriangleBvh bvh;
    bvh.Build(mesh);
    std::vector<int> seen(mesh.num_triangles(), 0);
    for (const TriangleBvhNode& node : bvh.nodes()) {
      if (node.count == 0) continue;
      EXPECT_LE(node.count, TriangleBvh::kMaxLeafTriangles);
      for (int i = node.first; i < node.first + node.count; ++i) {
        const int t = bvh.triangle_order()[i];
        ++seen[t];
        for (int k = 0; k < 3; ++k) {
          const Eigen::Vector3d& p = mesh.vertices_m[mesh.triangles[t][k]];
          EXPECT_TRUE((p.array() >= node.lower_m.array()).all());
          EXPECT_TRUE((p.array() <= node.upper_m.array()).all());
        }
      }
    }
    for (int c : seen) EXPECT_EQ(c, 1);
    EXPECT_LE(bvh.depth(), static_cast<int>(std::ceil(std::log2(mesh.num_triangles()))) + 1);
  }
}

TEST(TriangleBvh, SegmentBoxDistanceMatchesDenseSampling) {
  // Independent check of the exact segment-box distance: no sample of the segment is closer, and a
  // fine sampling comes within its spacing of it.
  std::mt19937 rng(7);
  const Eigen::Vector3d lo(-0.1, -0.2, -0.3), hi(0.2, 0.1, 0.05);
  for (int trial = 0; trial < 300; ++trial) {
    const Eigen::Vector3d p = RandomPoint(&rng, -1, 1), q = RandomPoint(&rng, -1, 1);
    const double d = std::sqrt(SegmentBoxDistanceSquared(p, q, lo, hi));
    double sampled = std::numeric_limits<double>::infinity();
    const int n = 20000;
    for (int i = 0; i <= n; ++i) {
      const Eigen::Vector3d x = p + (double(i) / n) * (q - p);
      sampled = std::min(sampled, (x - x.cwiseMax(lo).cwiseMin(hi)).norm());
    }
    EXPECT_LE(d, sampled + 1e-15);
    EXPECT_GE(d, sampled - (q - p).norm() / n);
  }
}

TEST(TriangleBvh, BvhQueryMatchesBruteForce) {
  // Sets of triangles whose boxes are within r of random segments, against all triangles.
  std::mt19937 rng(20240603);
  std::uniform_real_distribution<double> radius(0.0, 0.003);
  std::vector<int> out(100000);
  int nonempty = 0;
  for (const TriangleMesh& mesh : TestMeshes()) {
    TriangleBvh bvh;
    bvh.Build(mesh);
    for (int trial = 0; trial < 400; ++trial) {
      const Eigen::Vector3d a = RandomPointNear(mesh, &rng);
      const Eigen::Vector3d b = a + RandomPoint(&rng, -0.004, 0.004);
      const double r = radius(rng);
      std::set<int> brute;
      for (int t = 0; t < mesh.num_triangles(); ++t) {
        const Eigen::Vector3i& tri = mesh.triangles[t];
        const Eigen::Vector3d& p = mesh.vertices_m[tri[0]];
        const Eigen::Vector3d& q = mesh.vertices_m[tri[1]];
        const Eigen::Vector3d& s = mesh.vertices_m[tri[2]];
        if (SegmentBoxDistanceSquared(a, b, p.cwiseMin(q).cwiseMin(s), p.cwiseMax(q).cwiseMax(s)) <=
            r * r) {
          brute.insert(t);
        }
      }
      const int found = bvh.FindTrianglesNearSegment(a, b, r, static_cast<int>(out.size()),
                                                     out.data());
      ASSERT_LE(found, static_cast<int>(out.size()));
      const std::set<int> got(out.begin(), out.begin() + found);
      EXPECT_EQ(static_cast<int>(got.size()), found);  // no duplicates
      EXPECT_EQ(got, brute);
      nonempty += !brute.empty();
    }
  }
  EXPECT_GT(nonempty, 500);  // about half the random segments reach a mesh
}

TEST(TriangleBvh, QueryOverflowIsCountedAndNeverWritesPastCapacity) {
  const TriangleMesh mesh = FlatGrid(10, 0.001);
  TriangleBvh bvh;
  bvh.Build(mesh);
  int out[8];
  for (int& o : out) o = -7;
  const int found = bvh.FindTrianglesNearSegment(Eigen::Vector3d(0, 0, 0.0001),
                                                 Eigen::Vector3d(0.01, 0.01, 0.0001), 0.0002, 5, out);
  EXPECT_GT(found, 5);
  for (int i = 0; i < 5; ++i) EXPECT_GE(out[i], 0);
  for (int i = 5; i < 8; ++i) EXPECT_EQ(out[i], -7);
}

TEST(TriangleBvh, ClosestTriangleMatchesBruteForce) {
  // The closest distance equals the minimum over all triangles (to 1e-12 relative), the closest
  // points lie on that triangle and on the segment, and nothing is found beyond max_distance.
  std::mt19937 rng(99);
  int found_count = 0;
  for (const TriangleMesh& mesh : TestMeshes()) {
    TriangleBvh bvh;
    bvh.Build(mesh);
    for (int trial = 0; trial < 400; ++trial) {
      const Eigen::Vector3d a = RandomPointNear(mesh, &rng);
      const Eigen::Vector3d b = a + RandomPoint(&rng, -0.004, 0.004);
      const double max_d = trial % 2 == 0 ? 1.0 : 0.002;
      double brute = std::numeric_limits<double>::infinity();
      for (int t = 0; t < mesh.num_triangles(); ++t) {
        brute = std::min(brute, ClosestSegmentMeshTriangle(mesh, t, a, b).distance_m);
      }
      int tri = -1;
      SegmentTriangleClosest c;
      const bool found = bvh.FindClosestTriangle(mesh, a, b, max_d, &tri, &c);
      EXPECT_EQ(found, brute <= max_d);
      if (!found) continue;
      ++found_count;
      EXPECT_NEAR(c.distance_m, brute, 1e-12 * std::max(brute, 1e-3));
      // On the segment.
      EXPECT_GE(c.segment_t, 0.0);
      EXPECT_LE(c.segment_t, 1.0);
      EXPECT_LE((c.point_on_segment_m - (a + c.segment_t * (b - a))).norm(), 1e-17);
      // On the triangle: in its plane, with non-negative barycentric coordinates.
      const Eigen::Vector3i& ti = mesh.triangles[tri];
      const Eigen::Vector3d& p0 = mesh.vertices_m[ti[0]];
      const Eigen::Vector3d& p1 = mesh.vertices_m[ti[1]];
      const Eigen::Vector3d& p2 = mesh.vertices_m[ti[2]];
      const Eigen::Vector3d x = c.point_on_triangle_m;
      const Eigen::Vector3d n = mesh.face_normals[tri];
      EXPECT_LE(std::abs(n.dot(x - p0)), 1e-17);
      const double area = (p1 - p0).cross(p2 - p0).dot(n);
      EXPECT_GE((p2 - p1).cross(x - p1).dot(n) / area, -1e-12);
      EXPECT_GE((p0 - p2).cross(x - p2).dot(n) / area, -1e-12);
      EXPECT_GE((p1 - p0).cross(x - p0).dot(n) / area, -1e-12);
      EXPECT_NEAR((c.point_on_segment_m - x).norm(), c.distance_m, 1e-17);
    }
  }
  EXPECT_GT(found_count, 700);
}

}  // namespace
TEST(TriangleBvh, LowestIndexTieRuleGivesTheSmallestDistanceThenTheSmallestIndex) {
  // FindClosestTriangleIf<true>: the kept triangle with the smallest (squared distance, index),
  // to the bit, whatever the tree order; the capsule query's heap relies on it (capsule_mesh_query.h).
  // A flat grid with its triangles shuffled (so index order is not tree order), queried by points
  // and segments above grid vertices and along grid lines: up to six triangles at exactly one
  // distance.
  const int n = 12;
  const double h = 0.0005;
  TriangleMesh mesh;
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) mesh.vertices_m.emplace_back(h * i, h * j, 0.0);
  }
  std::vector<Eigen::Vector3i> triangles;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const int v = j * (n + 1) + i;
      triangles.emplace_back(v, v + 1, v + n + 2);
      triangles.emplace_back(v, v + n + 2, v + n + 1);
    }
  }
  std::mt19937 rng(5);
  std::shuffle(triangles.begin(), triangles.end(), rng);
  mesh.triangles = triangles;
  ComputeMeshNormals(&mesh);
  TriangleBvh bvh;
  bvh.Build(mesh, 4);
  std::uniform_int_distribution<int> grid(1, n - 1), step(-1, 1), height(1, 4), keep_mod(1, 4);
  int ties = 0;
  for (int trial = 0; trial < 600; ++trial) {
    const Eigen::Vector3d a(h * grid(rng), h * grid(rng), 0.25 * h * height(rng));
    const Eigen::Vector3d b = trial % 3 == 0 ? a : a + Eigen::Vector3d(h * step(rng), h * step(rng), 0.0);
    // Every triangle, or those whose index is not a multiple of m.
    const int m = trial % 2 == 0 ? 0 : keep_mod(rng) + 1;
    auto keep = [m](int t) { return m == 0 || t % m != 0; };
    double best2 = std::numeric_limits<double>::infinity();
    int expected = -1, at_best = 0;
    for (int t = 0; t < mesh.num_triangles(); ++t) {
      if (!keep(t)) continue;
      const double d = ClosestSegmentMeshTriangle(mesh, t, a, b).distance_m;
      const double d2 = d * d;
      if (d2 < best2) {
        best2 = d2;
        expected = t;
        at_best = 1;
      } else if (d2 == best2) {
        ++at_best;
      }
    }
    ties += at_best > 1;
    int tri = -1;
    SegmentTriangleClosest c;
    ASSERT_TRUE(bvh.FindClosestTriangleIf<true>(mesh, a, b, 0.01, keep, &tri, &c)) << trial;
    EXPECT_EQ(tri, expected) << "trial " << trial << " (" << at_best << " triangles at the best distance)";
    EXPECT_EQ(c.distance_m * c.distance_m, best2) << trial;
  }
  // Coverage: most queries sit over a shared vertex or edge (seed 5).
  EXPECT_GT(ties, 400);
}

}  // namespace pliant::core
