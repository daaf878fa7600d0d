#pragma once
/// \file mesh_bake.h
/// The bake: turns an imported triangle mesh (a scan or a CAD export) into a collision model that
/// the tick can trust, and reports every repair it made. Implemented with CGAL Polygon Mesh
/// Processing in a single translation unit (mesh_bake_cgal.cpp); nothing CGAL leaks through this
/// header.
///
/// Stages, in order (each one that changes the mesh adds a BakeRepair to the report):
///  1. merge duplicate vertices (positions closer than merge_tolerance_m);
///  2. remove degenerate faces (collapsed edges, needles, caps) and duplicate faces;
///  3. drop floating debris: connected components whose area is below debris_area_fraction of the
///     largest component's area;
///  4. stitch borders (boundary edges that coincide);
///  5. orient each closed component outward (and open ones consistently);
///  6. holes: fill them (triangulate + refine + fair) or leave them and mark the surface open
///     (one-sided contact);
///  7. self-intersections: count them (and report the face pairs' count);
///  8. simplify to max_triangles (edge collapse, Garland-Heckbert), reporting the Hausdorff error
///     between the mesh before and after simplification (m).
/// Also the CGAL boolean used by the procedural anatomy (assets/): a closed mesh minus another.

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
  /// Triangle budget: simplify when the mesh has more triangles; 0 = no limit.
  int max_triangles = 0;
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
  double hausdorff_error_m = 0.0;  ///< symmetric Hausdorff distance added by simplification (m).
  std::vector<BakeRepair> repairs;  ///< every stage that changed something, in order.
};

/// Bakes `input` (passed ValidateTriangleMesh) into `out` (normals computed). Fails, naming the
/// option and the rule, for bad options, or when nothing is left (every component was debris).
/// Never throws.
Status BakeMesh(const TriangleMesh& input, const BakeOptions& options, TriangleMesh* out,
                BakeReport* report);

/// `a` minus `b` (CGAL corefinement), both closed, outward, without self-intersections; the result
/// is closed and outward with normals computed. Fails with a message when an input is not closed or
/// self-intersects, or when CGAL cannot produce the result. Never throws.
Status MeshDifference(const TriangleMesh& a, const TriangleMesh& b, TriangleMesh* out);

/// `a` united with `b` (CGAL corefinement); same rules as MeshDifference.
Status MeshUnion(const TriangleMesh& a, const TriangleMesh& b, TriangleMesh* out);

}  // namespace pliant::core
