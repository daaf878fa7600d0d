#pragma once
/// \file mesh_bake.h
/// The bake: turns an imported triangle mesh (a scan or a CAD export) into a collision model that
/// the tick can trust, and reports every repair it made. Implemented with CGAL Polygon Mesh
/// Processing in a single translation unit (mesh_bake_cgal.cpp); nothing CGAL leaks through this
/// header.
///
/// Stages, in order (each one that changes the mesh adds a BakeRepair to the report; its kind in
/// quotes):
///  1. polygon soup: merge vertices closer than merge_tolerance_m ("merge_vertices"), drop faces
///     collapsed by the merge ("remove_collapsed_faces"), duplicate faces (same vertices, either
///     orientation: "remove_duplicate_faces") and unused vertices ("remove_unused_vertices");
///  2. orient the soup consistently (PMP::orient_polygon_soup): edges of more than two faces are cut
///     ("split_non_manifold_edges"), non-manifold vertices duplicated
///     ("split_non_manifold_vertices"), faces reversed to agree ("make_orientation_consistent");
///  3. stitch borders (boundary edges that coincide: "stitch_borders");
///  4. remove degenerate faces (collinear corners: "remove_degenerate_faces");
///  5. drop floating debris: connected components whose area is below debris_area_fraction of the
///     largest component's area ("remove_debris");
///  6. holes: fill them (triangulate + refine + fair: "fill_holes") or leave them and mark the
///     surface open (one-sided contact). A hole stays open when it has more than max_hole_edges
///     edges ("holes_left_too_large"), when CGAL finds no triangulation ("holes_fill_failed"), or
///     when its component is a sheet ("holes_left_on_sheet"): a surface whose holes, closed by fans,
///     would bound a volume below 1e-4 A^(3/2) (A its area), which filling would turn into a
///     zero-thickness double surface;
///  7. orient each component that bounds a volume (closed, or open but not a sheet: its volume
///     closed by hole fans) outward, i.e. with positive signed volume ("orient_outward"). Nested
///     shells (a cavity inside a body) are not recognised: each shell is made outward alone;
///  8. self-intersections: count the intersecting face pairs (not repaired);
///  9. simplify to max_triangles (edge collapse, Garland-Heckbert plane quadrics; border edges are
///     constrained, so open ends keep their edges: "simplify"), reporting the Hausdorff distance
///     between the mesh before and after simplification (m).
/// Also the CGAL booleans used by the procedural anatomy (assets/): a closed mesh minus or united
/// with another.
///
/// Design note. The bake works on a CGAL polygon soup first, then a CGAL::Surface_mesh (EPICK
/// kernel: exact predicates, double constructions), because orient_polygon_soup is the one CGAL step
/// that accepts non-manifold input and makes it manifold; a halfedge mesh cannot even hold a
/// non-manifold edge. The repair_polygon_soup steps are called one by one so each is counted.
/// Vertex merging within a tolerance is done on the soup (a grid of cells of the tolerance) rather
/// than by CGAL's stitching, which in 5.5 only joins coincident borders. The Hausdorff error is
/// CGAL's bounded-error distance (Tang et al. 2009), not a sampled estimate: the true distance is
/// within hausdorff_tolerance_m of the report, at a cost (seconds for 10^4 triangles at 1e-4 of the
/// diagonal); the rejected alternative, PMP::approximate_Hausdorff_distance on a sampling grid,
/// was slower at the same spacing and only a lower bound.

#include <functional>
#include <string>
#include <vector>

#include "pliant/core/status.h"
#include "pliant/core/triangle_mesh.h"

namespace pliant::core {

/// What to do with holes (boundary cycles) left after stitching.
enum class HoleMode {
  kFill,      ///< triangulate, refine and fair every hole up to max_hole_edges; bigger ones stay open.
  kMarkOpen,  ///< leave holes; the result is an open surface (one-sided contact).
};

/// Options of BakeMesh. Defaults suit a dental scan in metres.
struct BakeOptions {
  /// Vertices closer than this are merged (m), >= 0.
  double merge_tolerance_m = 1e-9;
  /// Components with area below this fraction of the largest component's area are debris, in [0, 1).
  double debris_area_fraction = 0.01;
  /// Hole handling.
  HoleMode holes = HoleMode::kFill;
  /// Holes with more boundary edges than this are never filled (they stay open), >= 3.
  int max_hole_edges = 2000;
  /// Triangle budget: simplify when the mesh has more triangles; 0 = no limit, else >= 4.
  int max_triangles = 0;
  /// Error bound of the Hausdorff distance reported after simplification, as a fraction of the
  /// bounding-box diagonal, in (0, 1]. Its cost grows as it shrinks: 1e-4 takes ~7 s on the femur
  /// (20k -> 10k triangles), 3e-4 about a third of that.
  double hausdorff_tolerance_fraction = 1e-4;
  /// Called with (fraction done in [0, 1], stage name) between and inside stages; may be empty.
  std::function<void(double fraction, const char* stage)> progress;
};

/// One repair (or check) the bake made.
struct BakeRepair {
  std::string kind;    ///< short id: "merge_vertices", "remove_degenerate_faces", "remove_debris", ...
  int count = 0;       ///< how many elements it changed (vertices, faces, components, holes, ...).
  std::string detail;  ///< one human-readable line.
};

/// What BakeMesh found and did.
struct BakeReport {
  int input_triangles = 0;   ///< triangles in.
  int input_vertices = 0;    ///< vertices in.
  int triangles = 0;         ///< triangles out.
  int vertices = 0;          ///< vertices out.
  int components = 0;        ///< connected components out.
  bool closed = false;       ///< true when the result has no boundary edge (two-sided contact).
  int boundary_edges = 0;    ///< boundary edges out (0 when closed).
  int holes_found = 0;       ///< boundary cycles after stitching.
  int holes_filled = 0;      ///< of them, filled.
  int self_intersections = 0;  ///< intersecting face pairs out (reported, not repaired).
  /// Symmetric Hausdorff distance between the mesh before and after simplification (m), CGAL's
  /// bounded-error estimate: the true distance is within hausdorff_tolerance_m of it. 0 when the
  /// mesh was not simplified.
  double hausdorff_error_m = 0.0;
  /// Error bound of hausdorff_error_m (m): hausdorff_tolerance_fraction x the bounding-box diagonal
  /// of the mesh before simplification; 0 when not simplified.
  double hausdorff_tolerance_m = 0.0;
  int debris_triangles_removed = 0;  ///< triangles of the components removed as debris.
  std::vector<BakeRepair> repairs;  ///< every stage that changed something, in order.
};

/// Bakes `input` (passed ValidateTriangleMesh) into `out` (normals computed). Fails, naming the
/// option and the rule, for bad options, or when nothing is left (every component was debris).
/// Never throws.
Status BakeMesh(const TriangleMesh& input, const BakeOptions& options, TriangleMesh* out,
                BakeReport* report);

/// Counts the intersecting face pairs of `mesh` into `pairs` exactly as stage 8 of BakeMesh does
/// (PMP::self_intersections on a Surface_mesh of the same vertices and faces, EPICK exact
/// predicates; faces sharing a vertex or an edge count only when they meet elsewhere too), so a
/// baked body that was not simplified gives the count its bake reported. `mesh` must pass
/// ValidateTriangleMesh and be a manifold, consistently oriented surface (a bake's result is);
/// otherwise it fails naming the triangle. Time O(T log T) (CGAL's box intersection): about a
/// second for 10^5 triangles. Never throws.
Status CountSelfIntersections(const TriangleMesh& mesh, int* pairs);

/// `a` minus `b` (CGAL corefinement), both closed, outward, without self-intersections; the result
/// is closed and outward with normals computed. Fails with a message when an input is not closed or
/// self-intersects, or when CGAL cannot produce the result. Never throws.
Status MeshDifference(const TriangleMesh& a, const TriangleMesh& b, TriangleMesh* out);

/// `a` united with `b` (CGAL corefinement); same rules as MeshDifference.
Status MeshUnion(const TriangleMesh& a, const TriangleMesh& b, TriangleMesh* out);

}  // namespace pliant::core
