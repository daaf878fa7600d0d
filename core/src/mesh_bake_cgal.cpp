// The CGAL bake and booleans (mesh_bake.h): the only CGAL translation unit of core.
//
// Kernel: Exact_predicates_inexact_constructions_kernel (exact orientation and intersection
// predicates, double constructions), mesh: CGAL::Surface_mesh. CGAL checks preconditions only in
// debug builds (CGAL_NDEBUG follows NDEBUG) and throws CGAL::Failure_exception when it does, so
// every entry point checks the preconditions it relies on itself and catches every exception.

// Fairing (hole filling) and the Garland-Heckbert quadrics need Eigen; CMake's CGAL::Eigen3_support
// target would define this, the plain CGAL::CGAL target does not.
#ifndef CGAL_EIGEN3_ENABLED
#define CGAL_EIGEN3_ENABLED 1
#endif

// GCC 12 warns "may be used uninitialized" inside Eigen when CGAL's Garland-Heckbert storage
// default-constructs its 4x4 quadric property map (a false positive in a system header reached
// through inlining, which the system-header rule does not silence).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/bbox.h>
#include <CGAL/Polygon_mesh_processing/border.h>
#include <CGAL/Polygon_mesh_processing/connected_components.h>
#include <CGAL/Polygon_mesh_processing/corefinement.h>
#include <CGAL/Polygon_mesh_processing/distance.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/repair_degeneracies.h>
#include <CGAL/Polygon_mesh_processing/repair_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Polygon_mesh_processing/stitch_borders.h>
#include <CGAL/Polygon_mesh_processing/triangulate_hole.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_simplification/Edge_collapse_visitor_base.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Constrained_placement.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/GarlandHeckbert_plane_policies.h>
#include <CGAL/Surface_mesh_simplification/edge_collapse.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <functional>
#include <iterator>
#include <string>
#include <tuple>
#include <unordered_map>
#include <utility>
#include <vector>

#include "pliant/core/mesh_bake.h"

namespace pliant::core {
namespace {

namespace PMP = CGAL::Polygon_mesh_processing;
namespace SMS = CGAL::Surface_mesh_simplification;
using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point3 = Kernel::Point_3;
using SurfaceMesh = CGAL::Surface_mesh<Point3>;
using VertexIndex = SurfaceMesh::Vertex_index;
using FaceIndex = SurfaceMesh::Face_index;

// `mesh` as a Surface_mesh, one vertex per TriangleMesh vertex. Fails when a face cannot be added
// (a non-manifold edge or vertex, or inconsistent orientation between neighbours).
Status ToSurfaceMesh(const TriangleMesh& mesh, const char* what, SurfaceMesh* out) {
  out->clear();
  out->reserve(static_cast<SurfaceMesh::size_type>(mesh.num_vertices()),
               static_cast<SurfaceMesh::size_type>(3 * mesh.num_triangles() / 2),
               static_cast<SurfaceMesh::size_type>(mesh.num_triangles()));
  std::vector<VertexIndex> vertex(mesh.vertices_m.size());
  for (std::size_t i = 0; i < mesh.vertices_m.size(); ++i) {
    const Eigen::Vector3d& p = mesh.vertices_m[i];
    vertex[i] = out->add_vertex(Point3(p.x(), p.y(), p.z()));
  }
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    const Eigen::Vector3i& tri = mesh.triangles[t];
    const FaceIndex f = out->add_face(vertex[tri[0]], vertex[tri[1]], vertex[tri[2]]);
    if (f == SurfaceMesh::null_face()) {
      return Status::Error(std::string(what) + ": triangle " + std::to_string(t) +
                           " makes a non-manifold edge or vertex, or flips orientation against a "
                           "neighbour (bake the mesh first)");
    }
  }
  return Status::Ok();
}

// The triangles of `mesh` (a triangle mesh; removed elements skipped) as a TriangleMesh through
// MakeTriangleMesh (validated, normals computed).
Status FromSurfaceMesh(const SurfaceMesh& mesh, const char* what, TriangleMesh* out) {
  std::vector<int> index(mesh.num_vertices(), -1);
  std::vector<Eigen::Vector3d> vertices;
  vertices.reserve(mesh.number_of_vertices());
  for (const VertexIndex v : mesh.vertices()) {
    if (mesh.is_isolated(v)) continue;
    index[v.idx()] = static_cast<int>(vertices.size());
    const Point3& p = mesh.point(v);
    vertices.emplace_back(p.x(), p.y(), p.z());
  }
  std::vector<Eigen::Vector3i> triangles;
  triangles.reserve(mesh.number_of_faces());
  for (const FaceIndex f : mesh.faces()) {
    Eigen::Vector3i tri;
    int k = 0;
    for (const VertexIndex v : CGAL::vertices_around_face(mesh.halfedge(f), mesh)) {
      if (k == 3) {
        return Status::Error(std::string(what) + ": result has a face with more than 3 vertices");
      }
      tri[k++] = index[v.idx()];
    }
    if (k != 3) {
      return Status::Error(std::string(what) + ": result has a face with fewer than 3 vertices");
    }
    triangles.push_back(tri);
  }
  const Status s = MakeTriangleMesh(std::move(vertices), std::move(triangles), out);
  if (!s.ok()) return Status::Error(std::string(what) + ": result is invalid: " + s.message());
  return Status::Ok();
}

// Checks what the corefinement booleans need of an operand: a valid closed triangle mesh without
// self-intersections, bounding its volume from outside.
Status CheckBooleanOperand(const SurfaceMesh& mesh, const std::string& what) {
  if (!CGAL::is_valid_polygon_mesh(mesh) || !CGAL::is_triangle_mesh(mesh)) {
    return Status::Error(what + " is not a valid triangle mesh");
  }
  if (!CGAL::is_closed(mesh)) {
    return Status::Error(what + " must be closed (it has boundary edges)");
  }
  if (PMP::does_self_intersect(mesh)) {
    return Status::Error(what + " must not self-intersect");
  }
  if (!PMP::is_outward_oriented(mesh)) {
    return Status::Error(what + " must be oriented outward (its faces point inward)");
  }
  return Status::Ok();
}

enum class BooleanOp { kDifference, kUnion };

Status MeshBoolean(const TriangleMesh& a, const TriangleMesh& b, BooleanOp op, TriangleMesh* out) {
  const char* name = op == BooleanOp::kDifference ? "mesh difference" : "mesh union";
  if (out == nullptr) return Status::Error(std::string(name) + ": \"out\" must not be null");
  try {
    for (const TriangleMesh* m : {&a, &b}) {
      const Status s = ValidateTriangleMesh(*m);
      if (!s.ok()) {
        return Status::Error(std::string(name) + ": operand " + (m == &a ? "a" : "b") + ": " +
                             s.message());
      }
    }
    SurfaceMesh sa, sb, result;
    Status s = ToSurfaceMesh(a, name, &sa);
    if (s.ok()) s = ToSurfaceMesh(b, name, &sb);
    if (s.ok()) s = CheckBooleanOperand(sa, std::string(name) + ": operand a");
    if (s.ok()) s = CheckBooleanOperand(sb, std::string(name) + ": operand b");
    if (!s.ok()) return s;
    // Corefinement (Loriot, Sebastien, Tournois 2019, CGAL PMP "Corefinement and Boolean
    // Operations"): both operands are refined along their intersection curve, then the faces
    // bounding the result are kept. It modifies its operands, which are copies here.
    const bool done = op == BooleanOp::kDifference
                          ? PMP::corefine_and_compute_difference(sa, sb, result)
                          : PMP::corefine_and_compute_union(sa, sb, result);
    if (!done) {
      return Status::Error(std::string(name) +
                           ": CGAL could not build the result (it would not be manifold)");
    }
    if (result.number_of_faces() == 0) {
      return Status::Error(std::string(name) + ": the result is empty");
    }
    return FromSurfaceMesh(result, name, out);
  } catch (const std::exception& e) {
    return Status::Error(std::string(name) + ": CGAL failed: " + e.what());
  } catch (...) {
    return Status::Error(std::string(name) + ": CGAL failed (unknown exception)");
  }
}

}  // namespace

Status MeshDifference(const TriangleMesh& a, const TriangleMesh& b, TriangleMesh* out) {
  return MeshBoolean(a, b, BooleanOp::kDifference, out);
}

Status MeshUnion(const TriangleMesh& a, const TriangleMesh& b, TriangleMesh* out) {
  return MeshBoolean(a, b, BooleanOp::kUnion, out);
}

Status CountSelfIntersections(const TriangleMesh& mesh, int* pairs) {
  if (pairs == nullptr) return Status::Error("self-intersections: \"pairs\" must not be null");
  *pairs = 0;
  if (Status s = ValidateTriangleMesh(mesh); !s.ok()) {
    return Status::Error("self-intersections: " + s.message());
  }
  try {
    SurfaceMesh sm;
    if (Status s = ToSurfaceMesh(mesh, "self-intersections", &sm); !s.ok()) return s;
    // The same call as stage 8 of the bake.
    std::vector<std::pair<FaceIndex, FaceIndex>> found;
    PMP::self_intersections(sm.faces(), sm, std::back_inserter(found));
    *pairs = static_cast<int>(found.size());
    return Status::Ok();
  } catch (const std::exception& e) {
    return Status::Error(std::string("self-intersections: CGAL failed: ") + e.what());
  } catch (...) {
    return Status::Error("self-intersections: CGAL failed (unknown exception)");
  }
}

namespace {

// ---------------------------------------------------------------------------------------------
// Bake internals.

using HalfedgeIndex = SurfaceMesh::Halfedge_index;
using EdgeIndex = SurfaceMesh::Edge_index;
using Soup = std::vector<std::vector<std::size_t>>;

// Bake constants (dimensionless, relative to the bounding-box diagonal or the component's area).
// Sheet rule: a component whose holes, closed by fans from their centroids, would bound a volume
// |V| < kSheetVolumeRatio A^(3/2) (A its area) is a sheet: filling would make a zero-thickness
// double surface, so it stays open, and it has no outside to orient. A ball has
// V / A^(3/2) = 0.094, a tube of radius a and length L 0.2 sqrt(a / L): 1e-4 keeps tubes up to
// L / a = 4e6.
constexpr double kSheetVolumeRatio = 1e-4;
// Holes with more edges than this are filled by the Delaunay search spaces only (the cubic
// fallback of Liepa's algorithm would cost O(n^3)).
constexpr int kCubicHoleEdges = 200;

// Progress: monotone in [0, 1] whatever the stages report.
class Progress {
 public:
  explicit Progress(const std::function<void(double, const char*)>& callback)
      : callback_(callback) {}
  void operator()(double fraction, const char* stage) {
    if (!callback_) return;
    fraction = std::min(1.0, std::max(last_, fraction));
    last_ = fraction;
    callback_(fraction, stage);
  }

 private:
  const std::function<void(double, const char*)>& callback_;
  double last_ = 0.0;
};

void AddRepair(BakeReport* report, const char* kind, int count, std::string detail) {
  if (count == 0) return;
  report->repairs.push_back(BakeRepair{kind, count, std::move(detail)});
}

std::string Num(double x) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6g", x);
  return buf;
}

Status ValidateBakeOptions(const BakeOptions& o) {
  if (!std::isfinite(o.merge_tolerance_m) || o.merge_tolerance_m < 0.0) {
    return Status::Error("bake: \"merge_tolerance_m\" must be finite and >= 0 (got " +
                         Num(o.merge_tolerance_m) + ")");
  }
  if (!std::isfinite(o.debris_area_fraction) || o.debris_area_fraction < 0.0 ||
      o.debris_area_fraction >= 1.0) {
    return Status::Error("bake: \"debris_area_fraction\" must be in [0, 1) (got " +
                         Num(o.debris_area_fraction) + ")");
  }
  if (o.holes != HoleMode::kFill && o.holes != HoleMode::kMarkOpen) {
    return Status::Error("bake: \"holes\" must be kFill or kMarkOpen (got " +
                         std::to_string(static_cast<int>(o.holes)) + ")");
  }
  if (o.max_hole_edges < 3) {
    return Status::Error("bake: \"max_hole_edges\" must be >= 3 (got " +
                         std::to_string(o.max_hole_edges) + ")");
  }
  if (!std::isfinite(o.hausdorff_tolerance_fraction) || !(o.hausdorff_tolerance_fraction > 0.0) ||
      o.hausdorff_tolerance_fraction > 1.0) {
    return Status::Error("bake: \"hausdorff_tolerance_fraction\" must be in (0, 1] (got " +
                         Num(o.hausdorff_tolerance_fraction) + ")");
  }
  if (o.max_triangles != 0 && o.max_triangles < 4) {
    return Status::Error("bake: \"max_triangles\" must be >= 4 or 0 (got " +
                         std::to_string(o.max_triangles) + ")");
  }
  return Status::Ok();
}

// Union-find over point indices (path halving).
struct UnionFind {
  explicit UnionFind(std::size_t n) : parent(n) {
    for (std::size_t i = 0; i < n; ++i) parent[i] = i;
  }
  std::size_t Find(std::size_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void Join(std::size_t a, std::size_t b) {
    a = Find(a);
    b = Find(b);
    if (a == b) return;
    if (b < a) std::swap(a, b);
    parent[b] = a;  // the lowest index represents the cluster.
  }
  std::vector<std::size_t> parent;
};

// Merges points closer than `tolerance` (> 0, m; clusters are transitive) by pointing every
// polygon corner to the lowest index of its cluster: a uniform grid with cells of at least the
// tolerance, each point compared with the points of its 27 neighbouring cells. Returns the number
// of points merged into another one.
int MergePointsWithinTolerance(const std::vector<Point3>& points, double tolerance,
                               Soup* polygons) {
  if (points.empty()) return 0;
  CGAL::Bbox_3 box = points[0].bbox();
  for (const Point3& p : points) box += p.bbox();
  const double diagonal = std::sqrt(CGAL::square(box.xmax() - box.xmin()) +
                                    CGAL::square(box.ymax() - box.ymin()) +
                                    CGAL::square(box.zmax() - box.zmin()));
  // Cells no finer than 2^-40 of the diagonal, so cell coordinates fit an int64 comfortably.
  const double cell = std::max(tolerance, diagonal * std::ldexp(1.0, -40));
  if (!(cell > 0.0)) return 0;  // all points coincide: CGAL's exact merge handles it.
  struct Key {
    std::int64_t x, y, z;
    bool operator==(const Key& o) const { return x == o.x && y == o.y && z == o.z; }
  };
  struct KeyHash {
    std::size_t operator()(const Key& k) const {
      return static_cast<std::size_t>(k.x * 73856093LL ^ k.y * 19349663LL ^ k.z * 83492791LL);
    }
  };
  auto key_of = [&](const Point3& p) {
    return Key{static_cast<std::int64_t>(std::floor((p.x() - box.xmin()) / cell)),
               static_cast<std::int64_t>(std::floor((p.y() - box.ymin()) / cell)),
               static_cast<std::int64_t>(std::floor((p.z() - box.zmin()) / cell))};
  };
  std::unordered_map<Key, std::vector<std::size_t>, KeyHash> grid;
  grid.reserve(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) grid[key_of(points[i])].push_back(i);
  UnionFind uf(points.size());
  const double tol2 = tolerance * tolerance;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Key k = key_of(points[i]);
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          auto it = grid.find(Key{k.x + dx, k.y + dy, k.z + dz});
          if (it == grid.end()) continue;
          for (const std::size_t j : it->second) {
            if (j > i && CGAL::squared_distance(points[i], points[j]) <= tol2) uf.Join(i, j);
          }
        }
  }
  int merged = 0;
  for (std::size_t i = 0; i < points.size(); ++i) merged += uf.Find(i) != i ? 1 : 0;
  if (merged > 0) {
    for (auto& polygon : *polygons)
      for (auto& v : polygon) v = uf.Find(v);
  }
  return merged;
}

// Counts what orient_polygon_soup reports (CGAL's PMPPolygonSoupOrientationVisitor).
struct OrientationVisitor : public PMP::Default_orientation_visitor {
  int* non_manifold_edges;
  int* non_manifold_vertices;
  int* duplicated_vertices;
  int* reversed_polygons;
  void non_manifold_edge(std::size_t, std::size_t, std::size_t) { ++*non_manifold_edges; }
  void non_manifold_vertex(std::size_t, std::size_t) { ++*non_manifold_vertices; }
  void duplicated_vertex(std::size_t, std::size_t) { ++*duplicated_vertices; }
  void polygon_orientation_reversed(std::size_t) { ++*reversed_polygons; }
};

// Connected components (faces joined through edges): writes each face's component id to `ids`
// (a face property map of `mesh`) and returns the number of components.
std::size_t ComponentIds(const SurfaceMesh& mesh,
                         SurfaceMesh::Property_map<FaceIndex, std::size_t> ids) {
  return PMP::connected_components(mesh, ids);
}

// Border halfedges of one boundary cycle, starting at `h` (a border halfedge).
std::vector<HalfedgeIndex> BoundaryCycle(const SurfaceMesh& mesh, HalfedgeIndex h) {
  std::vector<HalfedgeIndex> cycle;
  HalfedgeIndex g = h;
  do {
    cycle.push_back(g);
    g = mesh.next(g);
  } while (g != h && cycle.size() <= mesh.number_of_halfedges());
  return cycle;
}

// Per component: signed volume of the component closed by a fan from the centroid of each
// boundary cycle (the volume it bounds once filled; for a closed component its own volume) and its
// area (divergence theorem, Sum a . (b x c) / 6).
void ClosedVolumes(const SurfaceMesh& mesh, SurfaceMesh::Property_map<FaceIndex, std::size_t> ids,
                   std::size_t num_components, std::vector<double>* volume,
                   std::vector<double>* area) {
  volume->assign(num_components, 0.0);
  area->assign(num_components, 0.0);
  // Shift to the bbox centre so the triple products do not lose digits far from the origin.
  const CGAL::Bbox_3 box = PMP::bbox(mesh);
  const Kernel::Vector_3 c((box.xmin() + box.xmax()) / 2, (box.ymin() + box.ymax()) / 2,
                           (box.zmin() + box.zmax()) / 2);
  auto triple = [&](const Point3& a, const Point3& b, const Point3& d) {
    const Kernel::Vector_3 va = a - CGAL::ORIGIN - c, vb = b - CGAL::ORIGIN - c,
                           vd = d - CGAL::ORIGIN - c;
    return CGAL::scalar_product(va, CGAL::cross_product(vb, vd)) / 6.0;
  };
  for (const FaceIndex f : mesh.faces()) {
    const HalfedgeIndex h = mesh.halfedge(f);
    const Point3& a = mesh.point(mesh.source(h));
    const Point3& b = mesh.point(mesh.target(h));
    const Point3& d = mesh.point(mesh.target(mesh.next(h)));
    (*volume)[ids[f]] += triple(a, b, d);
    (*area)[ids[f]] += std::sqrt(CGAL::squared_area(a, b, d));
  }
  std::vector<HalfedgeIndex> cycles;
  PMP::extract_boundary_cycles(mesh, std::back_inserter(cycles));
  for (const HalfedgeIndex h : cycles) {
    const std::vector<HalfedgeIndex> cycle = BoundaryCycle(mesh, h);
    double x = 0, y = 0, z = 0;
    for (const HalfedgeIndex g : cycle) {
      const Point3& p = mesh.point(mesh.source(g));
      x += p.x();
      y += p.y();
      z += p.z();
    }
    const double n = static_cast<double>(cycle.size());
    const Point3 centroid(x / n, y / n, z / n);
    const std::size_t id = ids[mesh.face(mesh.opposite(h))];
    for (const HalfedgeIndex g : cycle) {
      (*volume)[id] += triple(centroid, mesh.point(mesh.source(g)), mesh.point(mesh.target(g)));
    }
  }
}

double BboxDiagonal(const SurfaceMesh& mesh) {
  const CGAL::Bbox_3 b = PMP::bbox(mesh);
  return std::sqrt(CGAL::square(b.xmax() - b.xmin()) + CGAL::square(b.ymax() - b.ymin()) +
                   CGAL::square(b.zmax() - b.zmin()));
}

int BorderEdges(const SurfaceMesh& mesh) {
  int n = 0;
  for (const EdgeIndex e : mesh.edges()) n += mesh.is_border(e) ? 1 : 0;
  return n;
}

// Edge collapse stops when the mesh has at most `target` faces.
struct FaceCountStop {
  const SurfaceMesh* mesh;
  std::size_t target;
  template <typename F, typename Profile>
  bool operator()(const F&, const Profile&, std::size_t, std::size_t) const {
    return mesh->number_of_faces() <= target;
  }
};

// Reports simplification progress every 256 collapses.
struct SimplifyVisitor : public SMS::Edge_collapse_visitor_base<SurfaceMesh> {
  const SurfaceMesh* mesh = nullptr;
  Progress* progress = nullptr;
  double begin = 0, end = 1;
  std::size_t initial = 0, target = 0;
  std::size_t collapses = 0;
  template <typename Profile, typename V>
  void OnCollapsed(const Profile&, const V&) {
    if ((++collapses & 255u) != 0) return;
    const std::size_t now = std::min<std::size_t>(initial, mesh->number_of_faces());
    const double done = static_cast<double>(initial - now) /
                        static_cast<double>(std::max<std::size_t>(1, initial - target));
    (*progress)(begin + (end - begin) * std::min(1.0, done), "simplify");
  }
};

Status BakeImpl(const TriangleMesh& input, const BakeOptions& options, TriangleMesh* out,
                BakeReport* report) {
  Progress progress(options.progress);
  progress(0.0, "start");
  report->input_triangles = input.num_triangles();
  report->input_vertices = input.num_vertices();

  // 1. Polygon soup, merge vertices within merge_tolerance_m, then the steps of
  //    PMP::repair_polygon_soup one by one so each is counted: exact duplicate points, faces with a
  //    repeated vertex (collapsed by the merge), duplicate faces (same vertices, either
  //    orientation), unused points.
  std::vector<Point3> points;
  points.reserve(input.vertices_m.size());
  for (const Eigen::Vector3d& p : input.vertices_m) points.emplace_back(p.x(), p.y(), p.z());
  Soup polygons;
  polygons.reserve(input.triangles.size());
  for (const Eigen::Vector3i& t : input.triangles) {
    polygons.push_back({static_cast<std::size_t>(t[0]), static_cast<std::size_t>(t[1]),
                        static_cast<std::size_t>(t[2])});
  }
  int merged = 0;
  if (options.merge_tolerance_m > 0.0) {
    merged += MergePointsWithinTolerance(points, options.merge_tolerance_m, &polygons);
  }
  merged += static_cast<int>(PMP::merge_duplicate_points_in_polygon_soup(points, polygons));
  AddRepair(report, "merge_vertices", merged,
            std::to_string(merged) + " vertices merged into a vertex within " +
                Num(options.merge_tolerance_m) + " m");
  const std::size_t before_collapsed = polygons.size();
  polygons.erase(std::remove_if(polygons.begin(), polygons.end(),
                                [](const std::vector<std::size_t>& p) {
                                  return p[0] == p[1] || p[1] == p[2] || p[2] == p[0];
                                }),
                 polygons.end());
  const int collapsed = static_cast<int>(before_collapsed - polygons.size());
  AddRepair(report, "remove_collapsed_faces", collapsed,
            std::to_string(collapsed) + " faces collapsed to an edge by the vertex merge removed");
  const int duplicates =
      static_cast<int>(PMP::merge_duplicate_polygons_in_polygon_soup(points, polygons));
  AddRepair(report, "remove_duplicate_faces", duplicates,
            std::to_string(duplicates) +
                " duplicate faces (same vertices, either orientation) removed");
  const int isolated =
      static_cast<int>(PMP::remove_isolated_points_in_polygon_soup(points, polygons));
  AddRepair(report, "remove_unused_vertices", isolated,
            std::to_string(isolated) + " vertices used by no face removed");
  if (polygons.empty()) return Status::Error("bake: no face left after merging vertices");
  progress(0.05, "repair soup");

  // 2. Orient the soup consistently (PMP::orient_polygon_soup); vertices at non-manifold edges and
  //    vertices are duplicated so the soup becomes a manifold polygon mesh.
  int nm_edges = 0, nm_vertices = 0, duplicated = 0, reversed = 0;
  OrientationVisitor visitor;
  visitor.non_manifold_edges = &nm_edges;
  visitor.non_manifold_vertices = &nm_vertices;
  visitor.duplicated_vertices = &duplicated;
  visitor.reversed_polygons = &reversed;
  PMP::orient_polygon_soup(points, polygons, CGAL::parameters::visitor(visitor));
  AddRepair(report, "split_non_manifold_edges", nm_edges,
            std::to_string(nm_edges) + " edges shared by more than two faces cut apart");
  AddRepair(report, "split_non_manifold_vertices", nm_vertices,
            std::to_string(nm_vertices) + " non-manifold vertices found, " +
                std::to_string(duplicated) + " vertex copies made");
  AddRepair(report, "make_orientation_consistent", reversed,
            std::to_string(reversed) + " faces reversed to agree with their neighbours");
  if (!PMP::is_polygon_soup_a_polygon_mesh(polygons)) {
    return Status::Error("bake: CGAL could not orient the faces into a manifold surface");
  }
  progress(0.1, "orient soup");

  // 3. Surface mesh, then stitch borders that coincide (PMP::stitch_borders).
  SurfaceMesh mesh;
  PMP::polygon_soup_to_polygon_mesh(points, polygons, mesh);
  points.clear();
  polygons.clear();
  const int stitched = static_cast<int>(PMP::stitch_borders(mesh));
  AddRepair(report, "stitch_borders", stitched,
            std::to_string(stitched) + " pairs of coincident boundary edges stitched");
  if (!CGAL::is_valid_polygon_mesh(mesh) || !CGAL::is_triangle_mesh(mesh)) {
    return Status::Error("bake: the stitched mesh is not a valid triangle mesh");
  }
  progress(0.15, "stitch");

  // 4. Degenerate faces (three collinear points, exact predicate): PMP::remove_degenerate_faces
  //    collapses or flips their edges.
  {
    const std::size_t before = mesh.number_of_faces();
    if (!PMP::remove_degenerate_faces(mesh)) {
      AddRepair(report, "degenerate_faces_left", 1, "some degenerate faces could not be removed");
    }
    mesh.collect_garbage();
    const int removed = static_cast<int>(before - mesh.number_of_faces());
    AddRepair(report, "remove_degenerate_faces", removed,
              std::to_string(removed) + " faces removed with degenerate (collinear) faces");
    if (mesh.number_of_faces() == 0) return Status::Error("bake: every face was degenerate");
  }
  progress(0.2, "degenerate faces");

  // 5. Debris: components with area below debris_area_fraction of the largest one's.
  {
    auto ids = mesh.add_property_map<FaceIndex, std::size_t>("f:pliant_cc", 0).first;
    const std::size_t n = ComponentIds(mesh, ids);
    std::vector<double> area(n, 0.0);
    std::vector<int> faces(n, 0);
    for (const FaceIndex f : mesh.faces()) {
      area[ids[f]] += PMP::face_area(f, mesh);
      ++faces[ids[f]];
    }
    const double largest = *std::max_element(area.begin(), area.end());
    if (!(largest > 0.0)) return Status::Error("bake: the mesh has zero area");
    std::vector<std::size_t> debris;
    int debris_faces = 0;
    for (std::size_t c = 0; c < n; ++c) {
      if (area[c] < options.debris_area_fraction * largest) {
        debris.push_back(c);
        debris_faces += faces[c];
      }
    }
    if (debris.size() == n) {
      return Status::Error("bake: every component is debris (below \"debris_area_fraction\")");
    }
    PMP::remove_connected_components(mesh, debris, ids);
    mesh.remove_property_map(ids);
    mesh.collect_garbage();
    AddRepair(report, "remove_debris", static_cast<int>(debris.size()),
              std::to_string(debris.size()) + " components below " +
                  Num(options.debris_area_fraction) + " of the largest area removed (" +
                  std::to_string(debris_faces) + " triangles)");
    report->debris_triangles_removed = debris_faces;
  }
  progress(0.3, "debris");

  // 6. Holes: boundary cycles (PMP::extract_boundary_cycles); with kFill, fill those of at most
  //    max_hole_edges edges on components that are not sheets with PMP::
  //    triangulate_refine_and_fair_hole (Liepa 2003, "Filling holes in meshes", SGP): minimum-area
  //    triangulation, refinement to the boundary's density, fairing (when fairing fails, the
  //    refined triangulation stays).
  std::vector<bool> sheet;
  {
    auto ids = mesh.add_property_map<FaceIndex, std::size_t>("f:pliant_cc", 0).first;
    const std::size_t n = ComponentIds(mesh, ids);
    std::vector<double> volume, area;
    ClosedVolumes(mesh, ids, n, &volume, &area);
    sheet.assign(n, false);
    for (std::size_t c = 0; c < n; ++c) {
      sheet[c] = std::abs(volume[c]) < kSheetVolumeRatio * std::pow(area[c], 1.5);
    }
    std::vector<HalfedgeIndex> cycles;
    PMP::extract_boundary_cycles(mesh, std::back_inserter(cycles));
    report->holes_found = static_cast<int>(cycles.size());
    std::vector<std::size_t> cycle_component(cycles.size()), cycle_edges(cycles.size());
    for (std::size_t i = 0; i < cycles.size(); ++i) {
      cycle_component[i] = ids[mesh.face(mesh.opposite(cycles[i]))];
      cycle_edges[i] = BoundaryCycle(mesh, cycles[i]).size();
    }
    mesh.remove_property_map(ids);
    int filled = 0, unfaired = 0, too_big = 0, on_sheet = 0, failed = 0;
    for (std::size_t i = 0; i < cycles.size() && options.holes == HoleMode::kFill; ++i) {
      if (cycle_edges[i] > static_cast<std::size_t>(options.max_hole_edges)) {
        ++too_big;
        continue;
      }
      if (sheet[cycle_component[i]]) {
        ++on_sheet;
        continue;
      }
      std::vector<FaceIndex> new_faces;
      std::vector<VertexIndex> new_vertices;
      const bool cubic_allowed = cycle_edges[i] <= static_cast<std::size_t>(kCubicHoleEdges);
      const auto result = PMP::triangulate_refine_and_fair_hole(
          mesh, cycles[i], std::back_inserter(new_faces), std::back_inserter(new_vertices),
          CGAL::parameters::do_not_use_cubic_algorithm(!cubic_allowed));
      if (new_faces.empty()) {
        ++failed;
        continue;
      }
      ++filled;
      if (!std::get<0>(result)) ++unfaired;
      progress(0.3 + 0.1 * static_cast<double>(i + 1) / static_cast<double>(cycles.size()),
               "fill holes");
    }
    report->holes_filled = filled;
    AddRepair(report, "fill_holes", filled,
              std::to_string(filled) + " of " + std::to_string(cycles.size()) +
                  " holes filled (triangulate, refine, fair)" +
                  (unfaired > 0 ? "; fairing failed on " + std::to_string(unfaired) +
                                      " (refined triangulation kept)"
                                : std::string()));
    AddRepair(report, "holes_left_too_large", too_big,
              std::to_string(too_big) + " holes with more than " +
                  std::to_string(options.max_hole_edges) + " edges left open");
    AddRepair(report, "holes_left_on_sheet", on_sheet,
              std::to_string(on_sheet) +
                  " holes left open: their component bounds no volume (a sheet)");
    AddRepair(report, "holes_fill_failed", failed,
              std::to_string(failed) + " holes CGAL could not triangulate, left open");
    if (filled > 0 && (!CGAL::is_valid_polygon_mesh(mesh) || !CGAL::is_triangle_mesh(mesh))) {
      return Status::Error("bake: hole filling left an invalid mesh");
    }
  }
  progress(0.4, "fill holes");

  // 7. Orientation: every component that bounds a volume (closed, or open but closed by its hole
  //    fans) is oriented outward: positive signed volume (divergence theorem), else its faces are
  //    reversed. Sheets keep the orientation the soup step gave them. Nested shells (a cavity
  //    inside a body) are not recognised: each shell is made outward on its own.
  {
    auto ids = mesh.add_property_map<FaceIndex, std::size_t>("f:pliant_cc", 0).first;
    const std::size_t n = ComponentIds(mesh, ids);
    std::vector<double> volume, area;
    ClosedVolumes(mesh, ids, n, &volume, &area);
    std::vector<std::vector<FaceIndex>> to_flip(n);
    int flipped = 0;
    for (std::size_t c = 0; c < n; ++c) {
      if (volume[c] < -kSheetVolumeRatio * std::pow(area[c], 1.5)) ++flipped;
    }
    if (flipped > 0) {
      std::vector<FaceIndex> faces;
      for (const FaceIndex f : mesh.faces()) {
        const std::size_t c = ids[f];
        if (volume[c] < -kSheetVolumeRatio * std::pow(area[c], 1.5)) faces.push_back(f);
      }
      PMP::reverse_face_orientations(faces, mesh);
    }
    mesh.remove_property_map(ids);
    AddRepair(report, "orient_outward", flipped,
              std::to_string(flipped) + " inside-out components reversed");
  }
  progress(0.45, "orient");

  // 8. Self-intersections: counted (face pairs), not repaired.
  {
    std::vector<std::pair<FaceIndex, FaceIndex>> pairs;
    PMP::self_intersections(mesh.faces(), mesh, std::back_inserter(pairs));
    report->self_intersections = static_cast<int>(pairs.size());
  }
  progress(0.5, "self-intersections");

  // 9. Simplification to max_triangles: edge collapse (Lindstrom-Turk framework of CGAL) with the
  //    Garland-Heckbert plane quadrics (Garland & Heckbert 1997, "Surface simplification using
  //    quadric error metrics", SIGGRAPH); border edges are constrained (never collapsed, their
  //    vertices never move) so holes and open ends keep their shape. Then the symmetric Hausdorff
  //    distance between the mesh before and after (PMP::bounded_error_symmetric_Hausdorff_distance,
  //    error bound kHausdorffBoundRatio x bbox diagonal).
  if (options.max_triangles > 0 &&
      mesh.number_of_faces() > static_cast<std::size_t>(options.max_triangles)) {
    const SurfaceMesh before = mesh;
    const std::size_t initial = mesh.number_of_faces();
    auto constrained = mesh.add_property_map<EdgeIndex, bool>("e:pliant_border", false).first;
    for (const EdgeIndex e : mesh.edges()) constrained[e] = mesh.is_border(e);
    SMS::GarlandHeckbert_plane_policies<SurfaceMesh, Kernel> gh(mesh);
    using Placement = SMS::Constrained_placement<
        SMS::GarlandHeckbert_plane_policies<SurfaceMesh, Kernel>::Get_placement,
        SurfaceMesh::Property_map<EdgeIndex, bool>>;
    const Placement placement(constrained, gh.get_placement());
    FaceCountStop stop{&mesh, static_cast<std::size_t>(options.max_triangles)};
    SimplifyVisitor simplify_visitor;
    simplify_visitor.mesh = &mesh;
    simplify_visitor.progress = &progress;
    simplify_visitor.begin = 0.5;
    simplify_visitor.end = 0.8;
    simplify_visitor.initial = initial;
    simplify_visitor.target = stop.target;
    SMS::edge_collapse(mesh, stop,
                       CGAL::parameters::get_cost(gh.get_cost())
                           .get_placement(placement)
                           .edge_is_constrained_map(constrained)
                           .visitor(simplify_visitor));
    mesh.remove_property_map(constrained);
    mesh.collect_garbage();
    const int removed = static_cast<int>(initial - mesh.number_of_faces());
    AddRepair(report, "simplify", removed,
              std::to_string(initial) + " -> " + std::to_string(mesh.number_of_faces()) +
                  " triangles (budget " + std::to_string(options.max_triangles) + ")");
    // Both one-sided distances, without CGAL's face matching (it filters faces common to both
    // meshes, few after a simplification, and tripled the time on the femur).
    progress(0.8, "hausdorff");
    const double bound = options.hausdorff_tolerance_fraction * BboxDiagonal(before);
    const auto no_matching = CGAL::parameters::match_faces(false);
    const double before_to_after = PMP::bounded_error_Hausdorff_distance<CGAL::Sequential_tag>(
        before, mesh, bound, no_matching, no_matching);
    progress(0.9, "hausdorff");
    const double after_to_before = PMP::bounded_error_Hausdorff_distance<CGAL::Sequential_tag>(
        mesh, before, bound, no_matching, no_matching);
    report->hausdorff_error_m = std::max(before_to_after, after_to_before);
    report->hausdorff_tolerance_m = bound;
  }
  progress(0.95, "finish");

  // 10. The result: facts, then the TriangleMesh (validated, normals).
  report->boundary_edges = BorderEdges(mesh);
  report->closed = report->boundary_edges == 0;
  {
    auto ids = mesh.add_property_map<FaceIndex, std::size_t>("f:pliant_cc", 0).first;
    report->components = static_cast<int>(ComponentIds(mesh, ids));
    mesh.remove_property_map(ids);
  }
  const Status s = FromSurfaceMesh(mesh, "bake", out);
  if (!s.ok()) return s;
  report->triangles = out->num_triangles();
  report->vertices = out->num_vertices();
  progress(1.0, "done");
  return Status::Ok();
}

}  // namespace

Status BakeMesh(const TriangleMesh& input, const BakeOptions& options, TriangleMesh* out,
                BakeReport* report) {
  if (out == nullptr) return Status::Error("bake: \"out\" must not be null");
  if (report == nullptr) return Status::Error("bake: \"report\" must not be null");
  *report = BakeReport{};
  Status s = ValidateBakeOptions(options);
  if (!s.ok()) return s;
  s = ValidateTriangleMesh(input);
  if (!s.ok()) return Status::Error("bake: input: " + s.message());
  try {
    TriangleMesh result;
    s = BakeImpl(input, options, &result, report);
    if (s.ok()) *out = std::move(result);
    return s;
  } catch (const std::exception& e) {
    return Status::Error(std::string("bake: CGAL failed: ") + e.what());
  } catch (...) {
    return Status::Error("bake: CGAL failed (unknown exception)");
  }
}
}  // namespace pliant::core
