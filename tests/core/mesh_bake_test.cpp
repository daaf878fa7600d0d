// The CGAL bake and booleans (mesh_bake.h). No CGAL here (one CGAL translation unit in core costs
// ~70 s): volumes, boundary edges, components and orientation are measured on the TriangleMesh.

#include "pliant/core/mesh_bake.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <numeric>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "pliant/core/mesh_import.h"
#include "pliant/core/triangle_bvh.h"
#include "pliant/core/triangle_mesh.h"
#include "procedural_meshes.h"

namespace pliant::core {
namespace {

constexpr double kPi = 3.14159265358979323846;

// ---------------------------------------------------------------------------------------------
// Mesh facts computed from the TriangleMesh alone.

// Signed volume by the divergence theorem: sum over triangles of a . (b x c) / 6 (m^3); positive
// for a closed outward mesh.
double SignedVolume(const TriangleMesh& m) {
  double v = 0.0;
  for (const auto& t : m.triangles) {
    v += m.vertices_m[t[0]].dot(m.vertices_m[t[1]].cross(m.vertices_m[t[2]]));
  }
  return v / 6.0;
}

// Undirected edge -> number of triangles using it.
std::map<std::pair<int, int>, int> EdgeUse(const TriangleMesh& m) {
  std::map<std::pair<int, int>, int> use;
  for (const auto& t : m.triangles) {
    for (int k = 0; k < 3; ++k) {
      const int a = t[k], b = t[(k + 1) % 3];
      ++use[{std::min(a, b), std::max(a, b)}];
    }
  }
  return use;
}

int BoundaryEdges(const TriangleMesh& m) {
  int n = 0;
  for (const auto& [e, c] : EdgeUse(m)) n += c == 1 ? 1 : 0;
  return n;
}

int NonManifoldEdges(const TriangleMesh& m) {
  int n = 0;
  for (const auto& [e, c] : EdgeUse(m)) n += c > 2 ? 1 : 0;
  return n;
}

// True when no directed edge is used twice (neighbours agree on orientation).
bool ConsistentlyOriented(const TriangleMesh& m) {
  std::map<std::pair<int, int>, int> directed;
  for (const auto& t : m.triangles) {
    for (int k = 0; k < 3; ++k) {
      if (++directed[{t[k], t[(k + 1) % 3]}] > 1) return false;
    }
  }
  return true;
}

// Component id of every triangle (triangles sharing a vertex are connected); returns the count.
int Components(const TriangleMesh& m, std::vector<int>* triangle_component = nullptr) {
  std::vector<int> parent(m.vertices_m.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const auto& t : m.triangles) {
    parent[find(t[1])] = find(t[0]);
    parent[find(t[2])] = find(t[0]);
  }
  std::map<int, int> id;
  std::vector<int> comp;
  for (const auto& t : m.triangles) {
    const int r = find(t[0]);
    auto it = id.emplace(r, static_cast<int>(id.size())).first;
    comp.push_back(it->second);
  }
  if (triangle_component) *triangle_component = comp;
  return static_cast<int>(id.size());
}

// Euler characteristic V - E + F over the used vertices (2 for a closed genus-0 surface).
int EulerCharacteristic(const TriangleMesh& m) {
  std::vector<bool> used(m.vertices_m.size(), false);
  for (const auto& t : m.triangles) used[t[0]] = used[t[1]] = used[t[2]] = true;
  const int v = static_cast<int>(std::count(used.begin(), used.end(), true));
  return v - static_cast<int>(EdgeUse(m).size()) + m.num_triangles();
}

TriangleMesh Translated(const TriangleMesh& m, const Eigen::Vector3d& d) {
  std::vector<Eigen::Vector3d> v = m.vertices_m;
  for (auto& p : v) p += d;
  TriangleMesh out;
  EXPECT_TRUE(MakeTriangleMesh(v, m.triangles, &out).ok());
  return out;
}

// Radius of the largest origin-centred ball inside a convex polyhedron around the origin: the
// smallest distance from the origin to a face plane (m).
double InscribedRadius(const TriangleMesh& m) {
  double r = 1e300;
  for (int t = 0; t < m.num_triangles(); ++t) {
    r = std::min(r, std::abs(m.face_normals[t].dot(m.vertices_m[m.triangles[t][0]])));
  }
  return r;
}

// Volume of a ball of radius rho minus its cap beyond the plane x = d (|d| < rho) (m^3).
double BallMinusCap(double rho, double d) {
  const double h = rho - d;
  return 4.0 / 3.0 * kPi * rho * rho * rho - kPi * h * h * (2.0 * rho + d) / 3.0;
}

void ExpectClosedOutward(const TriangleMesh& m) {
  EXPECT_EQ(BoundaryEdges(m), 0);
  EXPECT_EQ(NonManifoldEdges(m), 0);
  EXPECT_TRUE(ConsistentlyOriented(m));
  EXPECT_GT(SignedVolume(m), 0.0);
  EXPECT_EQ(m.face_normals.size(), m.triangles.size());
}

// ---------------------------------------------------------------------------------------------
// Booleans.

TEST(MeshBoolean, BoxMinusCornerBoxHasExactVolume) {
  // A = [-h, h]^3, B = the box of half-size h/2 centred at (h, h, h): B overlaps A in the corner
  // cube [h/2, h]^3, so |A - B| = 8 h^3 - h^3 / 8 exactly; no faces are coplanar.
  const double h = 5e-3;  // a tooth-sized box (m).
  const TriangleMesh a = test::Box(Eigen::Vector3d(h, h, h));
  const TriangleMesh b =
      Translated(test::Box(Eigen::Vector3d(h / 2, h / 2, h / 2)), Eigen::Vector3d(h, h, h));
  TriangleMesh out;
  const Status s = MeshDifference(a, b, &out);
  ASSERT_TRUE(s.ok()) << s.message();
  ExpectClosedOutward(out);
  EXPECT_EQ(Components(out), 1);
  // The result is made of planar faces of A and B; the volume is exact up to double rounding of
  // ~100 terms of size h^3: 1e-12 relative.
  const double exact = 8.0 * h * h * h - h * h * h / 8.0;
  EXPECT_NEAR(SignedVolume(out), exact, 1e-12 * exact);
}

TEST(MeshBoolean, BoxUnionCornerBoxHasExactVolume) {
  const double h = 5e-3;
  const TriangleMesh a = test::Box(Eigen::Vector3d(h, h, h));
  const TriangleMesh b =
      Translated(test::Box(Eigen::Vector3d(h / 2, h / 2, h / 2)), Eigen::Vector3d(h, h, h));
  TriangleMesh out;
  const Status s = MeshUnion(a, b, &out);
  ASSERT_TRUE(s.ok()) << s.message();
  ExpectClosedOutward(out);
  // |A u B| = 8 h^3 + h^3 - h^3 / 8.
  const double exact = 9.0 * h * h * h - h * h * h / 8.0;
  EXPECT_NEAR(SignedVolume(out), exact, 1e-12 * exact);
}

TEST(MeshBoolean, IcosphereMinusBoxLiesBetweenInscribedAndCircumscribedBalls) {
  // Sphere P (icosphere, 1280 faces, radius r) minus the half-space x > d (a large box). P holds
  // the ball of its inscribed radius r_in and lies in the ball of radius r, so
  // |B(r_in) - H| <= |P - H| <= |B(r) - H| rigorously; at 3 subdivisions r_in / r = 0.988, so the
  // band is the tessellation error (3.6% of the volume).
  const double r = 5e-3, d = 0.1 * r;
  const TriangleMesh sphere = test::Icosphere(3, r);
  const TriangleMesh box =
      Translated(test::Box(Eigen::Vector3d(r, 2 * r, 2 * r)), Eigen::Vector3d(d + r, 0, 0));
  TriangleMesh out;
  const Status s = MeshDifference(sphere, box, &out);
  ASSERT_TRUE(s.ok()) << s.message();
  ExpectClosedOutward(out);
  EXPECT_EQ(Components(out), 1);
  const double r_in = InscribedRadius(sphere);
  const double v = SignedVolume(out);
  EXPECT_GE(v, BallMinusCap(r_in, d));
  EXPECT_LE(v, BallMinusCap(r, d));
  // Every vertex kept is on the x <= d side (the cut is exact up to rounding, 1e-12 r).
  for (const auto& p : out.vertices_m) EXPECT_LE(p.x(), d + 1e-12 * r);
}

TEST(MeshBoolean, OpenOperandRejected) {
  TriangleMesh sphere = test::Icosphere(2, 1e-2);
  std::vector<Eigen::Vector3i> tris(sphere.triangles.begin() + 1, sphere.triangles.end());
  TriangleMesh open;
  ASSERT_TRUE(MakeTriangleMesh(sphere.vertices_m, tris, &open).ok());
  TriangleMesh out;
  const Status s = MeshDifference(open, test::Box(Eigen::Vector3d(1e-3, 1e-3, 1e-3)), &out);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("operand a must be closed"), std::string::npos) << s.message();
}

TEST(MeshBoolean, InsideOutOperandRejected) {
  TriangleMesh box = test::Box(Eigen::Vector3d(1e-3, 1e-3, 1e-3));
  std::vector<Eigen::Vector3i> tris = box.triangles;
  for (auto& t : tris) std::swap(t[1], t[2]);
  TriangleMesh inverted;
  ASSERT_TRUE(MakeTriangleMesh(box.vertices_m, tris, &inverted).ok());
  TriangleMesh out;
  const Status s = MeshUnion(test::Icosphere(2, 1e-2), inverted, &out);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("operand b must be oriented outward"), std::string::npos)
      << s.message();
}

TEST(MeshBoolean, SelfIntersectingOperandRejected) {
  // Two overlapping boxes in one mesh: closed and outward, but their faces cross.
  const double h = 1e-3;
  TriangleMesh a = test::Box(Eigen::Vector3d(h, h, h));
  TriangleMesh b = Translated(a, Eigen::Vector3d(h, 0.3 * h, 0.2 * h));
  std::vector<Eigen::Vector3d> v = a.vertices_m;
  std::vector<Eigen::Vector3i> t = a.triangles;
  for (const auto& p : b.vertices_m) v.push_back(p);
  for (const auto& f : b.triangles) t.push_back(f + Eigen::Vector3i::Constant(8));
  TriangleMesh both;
  ASSERT_TRUE(MakeTriangleMesh(v, t, &both).ok());
  TriangleMesh out;
  const Status s = MeshDifference(both, test::Icosphere(1, 0.5 * h), &out);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("operand a must not self-intersect"), std::string::npos)
      << s.message();
}

// ---------------------------------------------------------------------------------------------
// Bake: helpers.

namespace fs = std::filesystem;

#define PLIANT_REQUIRE_SHARED_MESHES()                                                    \
  do {                                                                                    \
    if (!fs::is_directory(PLIANT_SHARED_MESH_DIR)) {                                      \
      GTEST_SKIP() << "shared mesh directory " << PLIANT_SHARED_MESH_DIR << " not found"; \
    }                                                                                     \
  } while (0)

constexpr double kMm = 1e-3;

// Imports a shared mesh merged into one TriangleMesh (unit_scale_m: 1e-3 for mm files, 1 for glb).
TriangleMesh ImportShared(const std::string& name, double unit_scale_m) {
  MeshImportOptions o;
  o.unit_scale_m = unit_scale_m;
  std::vector<TriangleMesh> meshes;
  const Status s = ImportMesh((fs::path(PLIANT_SHARED_MESH_DIR) / name).string(), o, &meshes,
                              nullptr);
  EXPECT_TRUE(s.ok()) << s.message();
  return meshes.empty() ? TriangleMesh{} : meshes[0];
}

int CountRepair(const BakeReport& r, const std::string& kind) {
  for (const auto& rep : r.repairs) {
    if (rep.kind == kind) return rep.count;
  }
  return 0;
}

std::string Describe(const BakeReport& r) {
  std::string s = "in " + std::to_string(r.input_triangles) + " tris, out " +
                  std::to_string(r.triangles) + " tris, " + std::to_string(r.components) +
                  " components, boundary edges " + std::to_string(r.boundary_edges) + ", holes " +
                  std::to_string(r.holes_filled) + "/" + std::to_string(r.holes_found) +
                  ", self-intersections " + std::to_string(r.self_intersections) +
                  ", hausdorff " + std::to_string(r.hausdorff_error_m) + " m; repairs:";
  for (const auto& rep : r.repairs) {
    s += " [" + rep.kind + " " + std::to_string(rep.count) + ": " + rep.detail + "]";
  }
  return s;
}

// Bakes and checks what every result must satisfy: ok, valid, normals, the report matches the mesh.
TriangleMesh Bake(const TriangleMesh& in, const BakeOptions& o, BakeReport* r) {
  TriangleMesh out;
  // Wall time per stage (printed for the record, not asserted).
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  auto last = t0;
  std::string last_stage = "start", stages;
  BakeOptions timed = o;
  timed.progress = [&](double f, const char* stage) {
    if (o.progress) o.progress(f, stage);
    if (last_stage != stage) {
      const auto now = Clock::now();
      const double dt = std::chrono::duration<double>(now - last).count();
      if (dt > 0.05) stages += " " + last_stage + " " + std::to_string(dt).substr(0, 5) + " s;";
      last = now;
      last_stage = stage;
    }
  };
  const Status s = BakeMesh(in, timed, &out, r);
  const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  EXPECT_TRUE(s.ok()) << s.message();
  if (!s.ok()) return out;
  std::printf("  bake %.2f s (%s): %s\n", seconds, stages.c_str(), Describe(*r).c_str());
  EXPECT_TRUE(ValidateTriangleMesh(out).ok());
  EXPECT_EQ(out.face_normals.size(), out.triangles.size());
  EXPECT_EQ(r->triangles, out.num_triangles());
  EXPECT_EQ(r->vertices, out.num_vertices());
  EXPECT_EQ(r->boundary_edges, BoundaryEdges(out));
  EXPECT_EQ(r->closed, BoundaryEdges(out) == 0);
  EXPECT_EQ(r->components, Components(out));
  EXPECT_EQ(NonManifoldEdges(out), 0);
  EXPECT_TRUE(ConsistentlyOriented(out));
  return out;
}

// Largest distance from sample points of `from` (its vertices, and per triangle the centroid and
// `per_triangle` uniform random points, fixed seed) to the surface of `to` (m): a lower bound of
// the one-sided Hausdorff distance from `from` to `to`.
double SampledDistance(const TriangleMesh& from, const TriangleMesh& to, int per_triangle) {
  TriangleBvh bvh;
  bvh.Build(to);
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double inf = std::numeric_limits<double>::infinity();
  double worst = 0.0;
  auto visit = [&](const Eigen::Vector3d& p) {
    int tri = -1;
    SegmentTriangleClosest c;
    if (bvh.FindClosestTriangle(to, p, p, inf, &tri, &c)) worst = std::max(worst, c.distance_m);
  };
  for (const auto& p : from.vertices_m) visit(p);
  for (const auto& t : from.triangles) {
    const Eigen::Vector3d& a = from.vertices_m[t[0]];
    const Eigen::Vector3d& b = from.vertices_m[t[1]];
    const Eigen::Vector3d& c = from.vertices_m[t[2]];
    visit((a + b + c) / 3.0);
    for (int k = 0; k < per_triangle; ++k) {
      double x = u(rng), y = u(rng);
      if (x + y > 1.0) {
        x = 1.0 - x;
        y = 1.0 - y;
      }
      visit(a + x * (b - a) + y * (c - a));
    }
  }
  return worst;
}

double Diagonal(const TriangleMesh& m) {
  Eigen::Vector3d lo = m.vertices_m[0], hi = m.vertices_m[0];
  for (const auto& p : m.vertices_m) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return (hi - lo).norm();
}

TriangleMesh WithTriangles(const TriangleMesh& m, std::vector<Eigen::Vector3i> tris) {
  TriangleMesh out;
  EXPECT_TRUE(MakeTriangleMesh(m.vertices_m, std::move(tris), &out).ok());
  return out;
}

// Concatenation of two meshes (no welding).
TriangleMesh Concatenated(const TriangleMesh& a, const TriangleMesh& b) {
  std::vector<Eigen::Vector3d> v = a.vertices_m;
  std::vector<Eigen::Vector3i> t = a.triangles;
  const int n = a.num_vertices();
  v.insert(v.end(), b.vertices_m.begin(), b.vertices_m.end());
  for (const auto& f : b.triangles) t.push_back(f + Eigen::Vector3i::Constant(n));
  TriangleMesh out;
  EXPECT_TRUE(MakeTriangleMesh(v, t, &out).ok());
  return out;
}

// ---------------------------------------------------------------------------------------------
// Bake: procedural meshes.

// Icosphere (3 subdivisions, 1280 faces) without faces 0, 500, 1000, which share no vertex: three
// triangular holes, 9 boundary edges.
TriangleMesh IcosphereWithThreeHoles(double r) {
  const TriangleMesh sphere = test::Icosphere(3, r);
  std::vector<Eigen::Vector3i> tris;
  for (int t = 0; t < sphere.num_triangles(); ++t) {
    if (t != 0 && t != 500 && t != 1000) tris.push_back(sphere.triangles[t]);
  }
  return WithTriangles(sphere, tris);
}

TEST(MeshBake, ClosedIcosphereNeedsNoRepair) {
  const TriangleMesh sphere = test::Icosphere(3, 5e-3);
  BakeReport r;
  const TriangleMesh out = Bake(sphere, BakeOptions{}, &r);
  EXPECT_TRUE(r.closed);
  EXPECT_EQ(r.components, 1);
  EXPECT_EQ(r.triangles, 1280);
  EXPECT_EQ(r.holes_found, 0);
  EXPECT_EQ(r.self_intersections, 0);
  EXPECT_TRUE(r.repairs.empty()) << Describe(r);
  // Same surface: volume unchanged to rounding (1e-12 relative).
  EXPECT_NEAR(SignedVolume(out), SignedVolume(sphere), 1e-12 * SignedVolume(sphere));
}

TEST(MeshBake, IcosphereHolesAreFilledToAClosedSurface) {
  const double r = 5e-3;
  const TriangleMesh holed = IcosphereWithThreeHoles(r);
  ASSERT_EQ(BoundaryEdges(holed), 9);
  BakeReport rep;
  const TriangleMesh out = Bake(holed, BakeOptions{}, &rep);
  EXPECT_EQ(rep.holes_found, 3);
  EXPECT_EQ(rep.holes_filled, 3);
  EXPECT_EQ(CountRepair(rep, "fill_holes"), 3);
  EXPECT_TRUE(rep.closed);
  EXPECT_EQ(rep.boundary_edges, 0);
  EXPECT_EQ(EulerCharacteristic(out), 2);
  // Each hole is a triangle: filled by that one triangle (refinement adds nothing to a hole whose
  // edges are as long as the neighbours'), so the volume is the full icosphere's to rounding.
  const double full = SignedVolume(test::Icosphere(3, r));
  EXPECT_NEAR(SignedVolume(out), full, 1e-12 * full);
  EXPECT_EQ(rep.triangles, 1280);
}

TEST(MeshBake, IcosphereHolesStayOpenWhenMarkedOpen) {
  BakeOptions o;
  o.holes = HoleMode::kMarkOpen;
  BakeReport rep;
  Bake(IcosphereWithThreeHoles(5e-3), o, &rep);
  EXPECT_EQ(rep.holes_found, 3);
  EXPECT_EQ(rep.holes_filled, 0);
  EXPECT_FALSE(rep.closed);
  EXPECT_EQ(rep.boundary_edges, 9);
  EXPECT_EQ(rep.triangles, 1277);
}

TEST(MeshBake, HolesLargerThanTheLimitStayOpen) {
  BakeOptions o;
  o.max_hole_edges = 3;  // the holes have 3 edges: filled; with the limit below, none.
  BakeReport rep;
  Bake(IcosphereWithThreeHoles(5e-3), o, &rep);
  EXPECT_EQ(rep.holes_filled, 3);
  // A 6-edge hole: delete two adjacent faces (0 and a neighbour sharing an edge).
  const TriangleMesh sphere = test::Icosphere(3, 5e-3);
  int neighbour = -1;
  for (int t = 1; t < sphere.num_triangles() && neighbour < 0; ++t) {
    int shared = 0;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) shared += sphere.triangles[0][i] == sphere.triangles[t][j];
    if (shared == 2) neighbour = t;
  }
  ASSERT_GT(neighbour, 0);
  std::vector<Eigen::Vector3i> tris;
  for (int t = 0; t < sphere.num_triangles(); ++t) {
    if (t != 0 && t != neighbour) tris.push_back(sphere.triangles[t]);
  }
  const TriangleMesh holed = WithTriangles(sphere, tris);
  ASSERT_EQ(BoundaryEdges(holed), 4);
  o.max_hole_edges = 3;
  Bake(holed, o, &rep);
  EXPECT_EQ(rep.holes_found, 1);
  EXPECT_EQ(rep.holes_filled, 0);
  EXPECT_EQ(CountRepair(rep, "holes_left_too_large"), 1);
  EXPECT_EQ(rep.boundary_edges, 4);
}

TEST(MeshBake, InsideOutSphereComesOutWithPositiveVolume) {
  const TriangleMesh sphere = test::Icosphere(3, 5e-3);
  std::vector<Eigen::Vector3i> tris = sphere.triangles;
  for (auto& t : tris) std::swap(t[1], t[2]);
  const TriangleMesh inverted = WithTriangles(sphere, tris);
  ASSERT_LT(SignedVolume(inverted), 0.0);
  BakeReport rep;
  const TriangleMesh out = Bake(inverted, BakeOptions{}, &rep);
  EXPECT_EQ(CountRepair(rep, "orient_outward"), 1);
  EXPECT_NEAR(SignedVolume(out), SignedVolume(sphere), 1e-12 * SignedVolume(sphere));
}

TEST(MeshBake, DuplicateFacesAreRemovedAndCounted) {
  const TriangleMesh sphere = test::Icosphere(3, 5e-3);
  std::vector<Eigen::Vector3i> tris = sphere.triangles;
  // Five exact copies and three reversed copies (same vertices, other orientation).
  for (int t = 0; t < 5; ++t) tris.push_back(sphere.triangles[100 * t]);
  for (int t = 0; t < 3; ++t) {
    Eigen::Vector3i f = sphere.triangles[100 * t + 50];
    std::swap(f[1], f[2]);
    tris.push_back(f);
  }
  BakeReport rep;
  const TriangleMesh out = Bake(WithTriangles(sphere, tris), BakeOptions{}, &rep);
  EXPECT_EQ(CountRepair(rep, "remove_duplicate_faces"), 8);
  EXPECT_EQ(rep.triangles, 1280);
  EXPECT_TRUE(rep.closed);
  EXPECT_NEAR(SignedVolume(out), SignedVolume(sphere), 1e-12 * SignedVolume(sphere));
}

TEST(MeshBake, NearbyVerticesMergeWithinTolerance) {
  // The icosphere's faces as a soup (3 vertices per face, each copy moved by up to 1e-9 m): merged
  // within 1e-8 m it is the closed icosphere again.
  const TriangleMesh sphere = test::Icosphere(2, 5e-3);
  std::vector<Eigen::Vector3d> v;
  std::vector<Eigen::Vector3i> t;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1e-9 / std::sqrt(3.0), 1e-9 / std::sqrt(3.0));
  for (const auto& f : sphere.triangles) {
    const int n = static_cast<int>(v.size());
    for (int k = 0; k < 3; ++k) {
      v.push_back(sphere.vertices_m[f[k]] + Eigen::Vector3d(u(rng), u(rng), u(rng)));
    }
    t.emplace_back(n, n + 1, n + 2);
  }
  TriangleMesh soup;
  ASSERT_TRUE(MakeTriangleMesh(v, t, &soup).ok());
  BakeOptions o;
  o.merge_tolerance_m = 1e-8;  // > 2e-9, the largest distance between two copies.
  BakeReport rep;
  Bake(soup, o, &rep);
  // 3 x 320 corners become the icosphere's 162 vertices.
  EXPECT_EQ(CountRepair(rep, "merge_vertices"), 3 * 320 - 162);
  EXPECT_TRUE(rep.closed);
  EXPECT_EQ(rep.components, 1);
  EXPECT_EQ(rep.vertices, 162);
}

TEST(MeshBake, FarDebrisIsRemoved) {
  const double r = 5e-3;
  const TriangleMesh debris = Translated(test::Icosphere(1, r / 20), Eigen::Vector3d(10 * r, 0, 0));
  BakeReport rep;
  const TriangleMesh out = Bake(Concatenated(test::Icosphere(3, r), debris), BakeOptions{}, &rep);
  EXPECT_EQ(CountRepair(rep, "remove_debris"), 1);
  EXPECT_EQ(rep.debris_triangles_removed, 80);
  EXPECT_EQ(rep.components, 1);
  EXPECT_EQ(rep.triangles, 1280);
  for (const auto& p : out.vertices_m) EXPECT_LT(p.norm(), 1.01 * r);
}

TEST(MeshBake, NonManifoldEdgeIsCutApartAndReported) {
  // A box with a fin: a third triangle on the box edge from corner 0 to corner 1.
  const double h = 2e-3;
  TriangleMesh box = test::Box(Eigen::Vector3d(h, h, h));
  std::vector<Eigen::Vector3d> v = box.vertices_m;
  std::vector<Eigen::Vector3i> t = box.triangles;
  v.emplace_back(0.0, -3 * h, -3 * h);
  t.emplace_back(0, 1, 8);
  TriangleMesh finned;
  ASSERT_TRUE(MakeTriangleMesh(v, t, &finned).ok());
  ASSERT_EQ(NonManifoldEdges(finned), 1);
  BakeReport rep;
  const TriangleMesh out = Bake(finned, BakeOptions{}, &rep);
  EXPECT_GE(CountRepair(rep, "split_non_manifold_edges"), 1) << Describe(rep);
  // The box stays a closed body; the fin is an open sheet (3 boundary edges, not filled: a
  // single triangle bounds no volume).
  EXPECT_EQ(rep.components, 2);
  EXPECT_EQ(rep.boundary_edges, 3);
  EXPECT_EQ(CountRepair(rep, "holes_left_on_sheet"), 1);
  EXPECT_NEAR(SignedVolume(out), 8 * h * h * h, 1e-12 * 8 * h * h * h);
}

TEST(MeshBake, SingleTinyFarTriangleStaysAnOpenSheet) {
  // Documented result: one triangle (1 um, 1 km from the origin) is kept as it is: an open sheet
  // with 3 boundary edges, its hole not filled (it bounds no volume).
  TriangleMesh tri;
  ASSERT_TRUE(MakeTriangleMesh({{1e3, 0, 0}, {1e3 + 1e-6, 0, 0}, {1e3, 1e-6, 0}}, {{0, 1, 2}}, &tri)
                  .ok());
  BakeReport rep;
  const TriangleMesh out = Bake(tri, BakeOptions{}, &rep);
  EXPECT_EQ(rep.triangles, 1);
  EXPECT_EQ(rep.boundary_edges, 3);
  EXPECT_EQ(rep.holes_found, 1);
  EXPECT_EQ(rep.holes_filled, 0);
  EXPECT_FALSE(rep.closed);
  EXPECT_EQ(out.vertices_m[0], tri.vertices_m[0]);
}

TEST(MeshBake, BadOptionsAreRejectedNamingTheField) {
  const TriangleMesh sphere = test::Icosphere(1, 1e-2);
  TriangleMesh out;
  BakeReport rep;
  auto expect_error = [&](const BakeOptions& o, const std::string& text) {
    const Status s = BakeMesh(sphere, o, &out, &rep);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find(text), std::string::npos) << s.message();
  };
  BakeOptions o;
  o.max_triangles = -3;
  expect_error(o, "bake: \"max_triangles\" must be >= 4 or 0 (got -3)");
  o = BakeOptions{};
  o.max_triangles = 3;
  expect_error(o, "\"max_triangles\" must be >= 4 or 0 (got 3)");
  o = BakeOptions{};
  o.merge_tolerance_m = -1e-9;
  expect_error(o, "\"merge_tolerance_m\" must be finite and >= 0");
  o.merge_tolerance_m = std::numeric_limits<double>::quiet_NaN();
  expect_error(o, "\"merge_tolerance_m\" must be finite and >= 0");
  o = BakeOptions{};
  o.debris_area_fraction = 1.0;
  expect_error(o, "\"debris_area_fraction\" must be in [0, 1) (got 1)");
  o.debris_area_fraction = -0.5;
  expect_error(o, "\"debris_area_fraction\" must be in [0, 1)");
  o.debris_area_fraction = std::numeric_limits<double>::infinity();
  expect_error(o, "\"debris_area_fraction\" must be in [0, 1)");
  o = BakeOptions{};
  o.hausdorff_tolerance_fraction = 0.0;
  expect_error(o, "\"hausdorff_tolerance_fraction\" must be in (0, 1] (got 0)");
  o.hausdorff_tolerance_fraction = 2.0;
  expect_error(o, "\"hausdorff_tolerance_fraction\" must be in (0, 1] (got 2)");
  o = BakeOptions{};
  o.max_hole_edges = 2;
  expect_error(o, "\"max_hole_edges\" must be >= 3 (got 2)");
  o = BakeOptions{};
  o.holes = static_cast<HoleMode>(7);
  expect_error(o, "\"holes\" must be kFill or kMarkOpen (got 7)");
  // Bad input mesh and null outputs.
  const Status s = BakeMesh(TriangleMesh{}, BakeOptions{}, &out, &rep);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("bake: input:"), std::string::npos) << s.message();
  EXPECT_FALSE(BakeMesh(sphere, BakeOptions{}, nullptr, &rep).ok());
  EXPECT_FALSE(BakeMesh(sphere, BakeOptions{}, &out, nullptr).ok());
}

TEST(MeshBake, ProgressIsMonotoneFromZeroToOne) {
  std::vector<double> seen;
  BakeOptions o;
  o.max_triangles = 200;
  o.progress = [&](double f, const char* stage) {
    EXPECT_NE(stage, nullptr);
    seen.push_back(f);
  };
  BakeReport rep;
  Bake(IcosphereWithThreeHoles(5e-3), o, &rep);
  ASSERT_GE(seen.size(), 5u);
  EXPECT_EQ(seen.front(), 0.0);
  EXPECT_EQ(seen.back(), 1.0);
  for (std::size_t i = 1; i < seen.size(); ++i) EXPECT_GE(seen[i], seen[i - 1]);
  EXPECT_LE(rep.triangles, 200);
}

// ---------------------------------------------------------------------------------------------
// Bake: the shared real meshes (facts from ../shared/meshes/README.md).

TEST(MeshBakeShared, MolarCrownFdi36IsClosedWithTheReadmeVolume) {
  PLIANT_REQUIRE_SHARED_MESHES();
  const TriangleMesh in = ImportShared("molar_crown_fdi36.obj", kMm);
  BakeReport rep;
  const TriangleMesh out = Bake(in, BakeOptions{}, &rep);
  EXPECT_TRUE(rep.closed);
  EXPECT_EQ(rep.components, 1);
  EXPECT_EQ(rep.holes_found, 0);
  EXPECT_EQ(EulerCharacteristic(out), 2);
  EXPECT_TRUE(rep.repairs.empty()) << Describe(rep);
  EXPECT_EQ(rep.triangles, 5588);
  // README: 417.8 mm^3, given to 4 digits: +-0.05 mm^3.
  EXPECT_NEAR(SignedVolume(out) / (kMm * kMm * kMm), 417.8, 0.05);
}

TEST(MeshBakeShared, MolarCrownFdi47LosesItsDebrisShell) {
  PLIANT_REQUIRE_SHARED_MESHES();
  const TriangleMesh in = ImportShared("molar_crown_fdi47_with_debris.obj", kMm);
  BakeReport rep;
  Bake(in, BakeOptions{}, &rep);
  EXPECT_EQ(CountRepair(rep, "remove_debris"), 1);
  EXPECT_EQ(rep.debris_triangles_removed, 6);
  EXPECT_EQ(rep.triangles, 5604 - 6);
  EXPECT_EQ(rep.components, 1);
  EXPECT_TRUE(rep.closed);
}

TEST(MeshBakeShared, LowerArchKeepsFourteenClosedCrowns) {
  PLIANT_REQUIRE_SHARED_MESHES();
  const TriangleMesh in = ImportShared("lower_arch_14_crowns.obj", kMm);
  BakeReport rep;
  const TriangleMesh out = Bake(in, BakeOptions{}, &rep);
  EXPECT_EQ(rep.components, 14);
  EXPECT_TRUE(rep.closed);
  EXPECT_EQ(rep.triangles, 83262);
  EXPECT_EQ(CountRepair(rep, "remove_debris"), 0);
  // Every crown bounds a positive volume.
  std::vector<int> comp;
  Components(out, &comp);
  std::vector<double> volume(14, 0.0);
  for (int t = 0; t < out.num_triangles(); ++t) {
    const auto& f = out.triangles[t];
    const auto& v = out.vertices_m;
    volume[comp[t]] += v[f[0]].dot(v[f[1]].cross(v[f[2]])) / 6;
  }
  for (double v : volume) EXPECT_GT(v, 0.0);
}

TEST(MeshBakeShared, AortaStaysOpenWhenMarkedOpen) {
  PLIANT_REQUIRE_SHARED_MESHES();
  const TriangleMesh in = ImportShared("descending_aorta_open_mm.stl", kMm);
  BakeOptions o;
  o.holes = HoleMode::kMarkOpen;
  BakeReport rep;
  Bake(in, o, &rep);
  EXPECT_EQ(rep.holes_found, 8);
  EXPECT_EQ(rep.holes_filled, 0);
  EXPECT_EQ(rep.boundary_edges, 184);
  EXPECT_FALSE(rep.closed);
  EXPECT_EQ(rep.triangles, 7930);
}

TEST(MeshBakeShared, AortaHolesAreFilled) {
  PLIANT_REQUIRE_SHARED_MESHES();
  const TriangleMesh in = ImportShared("descending_aorta_open_mm.stl", kMm);
  BakeReport rep;
  const TriangleMesh out = Bake(in, BakeOptions{}, &rep);  // max_hole_edges 2000 > every hole.
  EXPECT_EQ(rep.holes_found, 8);
  EXPECT_EQ(rep.holes_filled, 8);
  EXPECT_TRUE(rep.closed);
  EXPECT_GT(SignedVolume(out), 0.0);
}

TEST(MeshBakeShared, AortaSimplifiedKeepsItsOpenEnds) {
  PLIANT_REQUIRE_SHARED_MESHES();
  const TriangleMesh in = ImportShared("descending_aorta_open_mm.stl", kMm);
  BakeOptions o;
  o.holes = HoleMode::kMarkOpen;
  o.max_triangles = 3000;
  o.hausdorff_tolerance_fraction = 1e-2;  // the distance is not what this test checks: fast.
  BakeReport rep;
  Bake(in, o, &rep);
  EXPECT_LE(rep.triangles, 3000);
  // Border edges are constrained: the 8 open ends keep their 184 edges.
  EXPECT_EQ(rep.boundary_edges, 184);
  EXPECT_EQ(rep.holes_found, 8);
}

TEST(MeshBakeShared, VasculatureNonManifoldVerticesAreSplitAndTubesStayOpen) {
  PLIANT_REQUIRE_SHARED_MESHES();
  // 218,216 triangles: baked without simplification.
  const TriangleMesh in = ImportShared("vasculature_female.glb", 1.0);
  BakeOptions o;
  o.holes = HoleMode::kMarkOpen;
  o.debris_area_fraction = 0.0;  // small vessels are < 1% of the largest one's area: keep all.
  BakeReport rep;
  Bake(in, o, &rep);
  EXPECT_EQ(CountRepair(rep, "split_non_manifold_vertices"), 2) << Describe(rep);
  EXPECT_FALSE(rep.closed);
  EXPECT_GT(rep.boundary_edges, 0);
  EXPECT_EQ(rep.triangles, 218216);
  // README: 73 boundary loops. Duplicating a non-manifold vertex where a loop touches itself splits
  // that loop in two, so each of the 2 duplicated vertices may add one (measured: 74).
  EXPECT_GE(rep.holes_found, 73);
  EXPECT_LE(rep.holes_found, 75);
}

TEST(MeshBakeShared, FemurIsClosedGenusZero) {
  PLIANT_REQUIRE_SHARED_MESHES();
  const TriangleMesh in = ImportShared("femur.stl", kMm);
  BakeReport rep;
  const TriangleMesh out = Bake(in, BakeOptions{}, &rep);
  EXPECT_TRUE(rep.closed);
  EXPECT_EQ(rep.components, 1);
  EXPECT_EQ(EulerCharacteristic(out), 2);
  EXPECT_EQ(rep.triangles, 20308);
  EXPECT_GT(SignedVolume(out), 0.0);
}

// Simplifies `in` to each budget (descending): triangles within budget, closedness kept, Hausdorff
// error rising as the budget falls and below `max_ratio` of the bbox diagonal, and checked
// against sampled distances in both directions.
void ExpectSimplificationLadder(const TriangleMesh& in, const std::vector<int>& budgets,
                                double tolerance_fraction, double max_ratio, bool closed) {
  const double diagonal = Diagonal(in);
  double previous = 0.0;
  for (const int budget : budgets) {
    BakeOptions o;
    o.max_triangles = budget;
    o.hausdorff_tolerance_fraction = tolerance_fraction;
    BakeReport rep;
    const TriangleMesh out = Bake(in, o, &rep);
    EXPECT_LE(rep.triangles, budget);
    EXPECT_EQ(rep.closed, closed);
    EXPECT_GT(rep.hausdorff_error_m, previous) << "budget " << budget;
    EXPECT_LT(rep.hausdorff_error_m, max_ratio * diagonal) << "budget " << budget;
    previous = rep.hausdorff_error_m;
    // Sampled distances (vertices, centroids, 4 random points per triangle) are lower bounds of
    // the true Hausdorff distance, which CGAL's estimate is within hausdorff_tolerance_m of.
    const double sampled =
        std::max(SampledDistance(out, in, 4), SampledDistance(in, out, 4));
    std::printf(
        "  budget %d: %d triangles, hausdorff %.4g m (%.3g of diagonal) +- %.2g, sampled %.4g m\n",
                budget, rep.triangles, rep.hausdorff_error_m, rep.hausdorff_error_m / diagonal,
                rep.hausdorff_tolerance_m, sampled);
    EXPECT_LE(sampled, rep.hausdorff_error_m + rep.hausdorff_tolerance_m + 1e-12 * diagonal);
    // And the estimate is not far above what sampling finds (it is the max over the surface;
    // samples at 6 points per triangle reach at least half of it).
    EXPECT_GE(sampled, 0.5 * rep.hausdorff_error_m);
  }
}

TEST(MeshBakeShared, FemurSimplificationErrorGrowsAsTheBudgetFalls) {
  PLIANT_REQUIRE_SHARED_MESHES();
  // 20,308 triangles; 10k costs ~15 s of Hausdorff at the default tolerance (the ACCURACY table
  // row), so the test runs 5k, 2k, 1k. Bound: 1% of the 434 mm diagonal (measured 0.16% at 2k).
  ExpectSimplificationLadder(ImportShared("femur.stl", kMm), {5000, 2000, 1000}, 1e-4, 0.01, true);
}

TEST(MeshBakeShared, LowerArchSimplificationErrorGrowsAsTheBudgetFalls) {
  PLIANT_REQUIRE_SHARED_MESHES();
  // 83,262 triangles, 14 crowns; tolerance 3e-4 of the 77.6 mm diagonal (23 um) keeps the
  // Hausdorff stage to a few seconds. Bound: 1% of the diagonal.
  ExpectSimplificationLadder(ImportShared("lower_arch_14_crowns.obj", kMm), {10000, 5000, 2000},
                             3e-4, 0.01, true);
}

}  // namespace
}  // namespace pliant::core
