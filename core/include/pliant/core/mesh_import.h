#pragma once
/// \file mesh_import.h
/// Mesh import, the first step of `pliant bake`: reads STL (ASCII and binary), OBJ, PLY and
/// glTF 2.0
/// (.gltf, .glb) through assimp, applies the scene graph's node transforms, scales file units to
/// metres and returns one TriangleMesh per body (all meshes merged, or split into connected
/// components).
///
/// Design note. Import repairs nothing that changes geometry: repairs (duplicate faces, holes,
/// orientation, debris) belong to the CGAL bake that follows, which reports each one. Import only
/// drops the triangles a TriangleMesh cannot hold (indices out of range, non-finite vertices, zero
/// area by the ValidateTriangleMesh rule, point and line primitives) and counts each drop in the
/// report. Assimp runs with aiProcess_RemoveComponent (normals, tangents, colours, texture
/// coordinates, bones, animations, materials: geometry only), aiProcess_Triangulate and
/// aiProcess_JoinIdenticalVertices; it is not asked to find or remove degenerate faces
/// (aiProcess_FindDegenerates) or to sort primitive types, so the triangle count reaching this code
/// equals the file's (for triangle-only files). Out-of-range indices are removed from the assimp
/// scene before its post-processing, which would otherwise read out of bounds. After the node
/// transforms and the unit scale, vertices with bit-identical positions are welded across all
/// meshes (assimp's join also compares normals and texture coordinates and works per mesh), so
/// bodies are the connected components of the welded vertex graph. The rejected alternative,
/// welding with a distance tolerance, could join separate bodies that touch and is a repair for the
/// bake.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "pliant/core/status.h"
#include "pliant/core/triangle_mesh.h"

namespace pliant::core {

/// How far ImportMesh trusts the importer library (assimp) with a file. A mesh from a scanner, a
/// colleague or the internet may make a third-party parser crash, loop forever or allocate without
/// bound (issue 14, items 2-5); these limits turn each into an error naming the file.
struct MeshImportSandbox {
  /// Run assimp in a child process (fork) under the limits below and take back only its triangles
  /// and report, which the parent checks again (MakeTriangleMesh). false runs it in this process
  /// (for comparisons; a crash of the parser then takes the process down).
  bool isolate = true;
  /// Check a PLY file's header before assimp sees it: a "ply" magic, a known format, an end_header
  /// line within the first 64 KiB, known property types, integer list counts, and element counts
  /// the file's size can hold. Cheap (reads the header only) and gives the exact rule in the
  /// message; the child process is the net for what the header cannot show.
  bool screen_headers = true;
  /// Wall-clock time the import may take (s), > 0. The shipped meshes take < 0.1 s.
  double wall_limit_s = 120.0;
  /// CPU time the importer may use (s), > 0.
  double cpu_limit_s = 120.0;
  /// Memory the importer may add to the process's address space (bytes); 0 chooses
  /// max(1 GiB, 64 x the file's size). Not enforced under AddressSanitizer.
  std::int64_t memory_limit_bytes = 0;
};

/// How ImportMesh reads a file.
struct MeshImportOptions {
  /// How the triangles of a file become meshes.
  enum class Bodies {
    kMerge,           ///< every mesh of the file in one TriangleMesh.
    kSplitConnected,  ///< one TriangleMesh per connected component, most triangles first.
  };
  /// Metres per file unit (m): 1e-3 for a file in millimetres, 1 for metres (glTF is in metres by
  /// its specification). Must be finite and > 0.
  double unit_scale_m = 1.0;
  /// Merge or split (see Bodies).
  Bodies bodies = Bodies::kMerge;
  /// Isolation and limits of the third-party parser.
  MeshImportSandbox sandbox;
};

/// Why ImportMesh dropped a triangle.
enum class DroppedTriangleReason {
  kIndexOutOfRange,  ///< a vertex index >= the mesh's vertex count (removed before
                     ///< post-processing).
  kNotTriangle,      ///< a point or line primitive left after triangulation.
  kNonFinite,        ///< a vertex is NaN or infinite after transform and scaling.
  kZeroArea,  ///< |e1 x e2| <= 1e-14 x (longest edge)^2 after welding (ValidateTriangleMesh).
};

/// One dropped face: where it was in the file and why.
struct DroppedTriangle {
  int mesh = 0;  ///< index of the assimp mesh in the scene (glTF primitive, OBJ group, ...).
  int face =
      0;  ///< index of the face in that mesh after triangulation (before it for kIndexOutOfRange).
  DroppedTriangleReason reason = DroppedTriangleReason::kZeroArea;
};

/// What ImportMesh read and what it dropped.
struct MeshImportReport {
  /// Most entries kept in `dropped`; the counts below are always exact.
  static constexpr int kMaxListedDrops = 1000;

  /// Format of the file: "stl-binary", "stl-ascii", "obj", "ply", "gltf", "glb" (from the extension
  /// and, for STL, the content).
  std::string source_format;
  /// Name of the assimp importer that read the file.
  std::string importer;
  /// Meshes in the file as assimp sees them (glTF: one per primitive; OBJ: one per group/material).
  int meshes_in_file = 0;
  /// Mesh instances placed by the scene graph (a mesh referenced by two nodes counts twice).
  int mesh_instances = 0;
  /// Faces read from the file (polygons, lines and points, before triangulation), over all meshes.
  int faces_read = 0;
  /// Vertices read from the file, before assimp's join, over all meshes.
  int vertices_read = 0;
  /// Faces after aiProcess_Triangulate over all instances (equals faces_read for triangle files).
  int triangles_read = 0;
  /// Vertices after aiProcess_JoinIdenticalVertices over all instances.
  int vertices_after_join = 0;
  /// Triangles kept over all output meshes.
  int triangles = 0;
  /// Vertices over all output meshes (welded by exact position, unused vertices removed).
  int vertices = 0;
  /// Output meshes (1 with kMerge; the number of connected components with kSplitConnected).
  int bodies = 0;
  /// Triangles in each output mesh, in output order (num bodies entries).
  std::vector<int> body_triangles;
  /// Lower corner of the bounding box of the kept triangles (m).
  Eigen::Vector3d bbox_min_m = Eigen::Vector3d::Zero();
  /// Upper corner of the bounding box of the kept triangles (m).
  Eigen::Vector3d bbox_max_m = Eigen::Vector3d::Zero();
  /// Dropped triangles with index out of range (assimp faces, before triangulation).
  int dropped_index_out_of_range = 0;
  /// Dropped point and line primitives.
  int dropped_not_triangle = 0;
  /// Dropped triangles with a non-finite vertex.
  int dropped_non_finite = 0;
  /// Dropped zero-area triangles.
  int dropped_zero_area = 0;
  /// The first kMaxListedDrops dropped faces in the order found: out-of-range faces per mesh, then
  /// the other reasons per mesh instance in scene-graph order.
  std::vector<DroppedTriangle> dropped;

  /// Total number of dropped faces.
  int num_dropped() const {
    return dropped_index_out_of_range + dropped_not_triangle + dropped_non_finite +
           dropped_zero_area;
  }
};

/// Short name of a drop reason: "index out of range", "not a triangle", "non-finite vertex",
/// "zero area".
const char* DroppedTriangleReasonName(DroppedTriangleReason reason);

/// Reads the mesh file at `path` (STL, OBJ, PLY, glTF/GLB) into `out` (cleared first): one mesh
/// with Bodies::kMerge, one per connected component sorted by triangle count (descending; ties keep
/// file order) with Bodies::kSplitConnected. Each mesh passed MakeTriangleMesh (normals computed).
/// Positions are node transform x file position x options.unit_scale_m; a node transform with a
/// negative determinant reverses the winding so faces keep their orientation. `report` (may be
/// null) receives the counts. Fails, naming the file and the rule, when the file cannot be read
/// (missing, a directory, unknown format, truncated, garbage: "<path>: cannot read (assimp:
/// <message>)"), holds no triangles ("<path>: no triangles"), or when every triangle was dropped;
/// when a PLY header breaks a rule ("<path>: not a valid PLY file (<rule>)"); and when the
/// sandboxed importer crashes, passes a limit or fails ("<path>: cannot read (the mesh importer
/// crashed on it (Aborted, signal 6))", "... did not finish within 120 s", "... needed more than
/// 1.0 GiB of memory"). The result with options.sandbox.isolate is bit-identical to the one
/// without. Never throws.
Status ImportMesh(const std::string& path, const MeshImportOptions& options,
                  std::vector<TriangleMesh>* out, MeshImportReport* report);

}  // namespace pliant::core
