#pragma once
/// \file triangle_mesh.h
/// A triangle mesh as plain data, with the normals collision needs: unit face normals and the
/// angle-weighted pseudo-normals of vertices and edges (Baerentzen & Aanaes 2005, "Signed distance
/// computation using the angle weighted pseudonormal", IEEE TVCG 11(3)). For a closed, consistently
/// oriented (outward, counter-clockwise) mesh the sign of (x - c) . N(feature), where c is the closest
/// surface point to x and N the pseudo-normal of the feature (face, edge or vertex) holding c, tells
/// whether x is outside (> 0) or inside (< 0); the same normals give a contact normal where the
/// distance vanishes.
///
/// Design note. Edge pseudo-normals are stored per triangle corner (3 per triangle, edge k joins
/// corners k and k + 1 mod 3) rather than in an edge table: a closest-feature query knows its triangle
/// and local edge, so the lookup is one index, and no edge map has to be kept in the model. An edge
/// shared by two triangles gets the same value in both. Boundary edges (open surfaces) take the
/// normal of their single face; an edge shared by more than two faces (non-manifold) sums all of them.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "pliant/core/status.h"

namespace pliant::core {

/// A triangle mesh (model data: built once, read by queries).
struct TriangleMesh {
  /// Vertex positions (m), num_vertices entries.
  std::vector<Eigen::Vector3d> vertices_m;
  /// Vertex indices of each triangle, counter-clockwise seen from outside, num_triangles entries.
  std::vector<Eigen::Vector3i> triangles;
  /// Unit face normals (dimensionless), num_triangles entries; filled by ComputeMeshNormals.
  std::vector<Eigen::Vector3d> face_normals;
  /// Unit angle-weighted vertex pseudo-normals (dimensionless), num_vertices entries; a vertex used
  /// by no triangle gets zero. Filled by ComputeMeshNormals.
  std::vector<Eigen::Vector3d> vertex_normals;
  /// Unit edge pseudo-normals (dimensionless), 3 x num_triangles entries: entry 3 t + k is the edge
  /// from corner k to corner (k + 1) mod 3 of triangle t. Filled by ComputeMeshNormals.
  std::vector<Eigen::Vector3d> edge_normals;

  /// Number of triangles.
  int num_triangles() const { return static_cast<int>(triangles.size()); }
  /// Number of vertices.
  int num_vertices() const { return static_cast<int>(vertices_m.size()); }
};

/// Checks `vertices_m` and `triangles` of `mesh`: at least one triangle, every vertex finite, every
/// index in [0, num_vertices), the three indices of a triangle distinct, and every triangle of
/// positive area (|e1 x e2| > 1e-14 x (longest edge)^2). The error names the vertex or triangle index.
/// The normal arrays are not checked.
Status ValidateTriangleMesh(const TriangleMesh& mesh);

/// Fills face_normals, vertex_normals and edge_normals of a mesh that passed ValidateTriangleMesh.
void ComputeMeshNormals(TriangleMesh* mesh);

/// The mesh has thickness everywhere: at no vertex do the angle-weighted face normals cancel
/// (their sum below 1e-6 of the vertex's summed angles; a mesh that passed ValidateTriangleMesh).
/// Cancelling faces mean that faces of opposite sides lie on each other, as in a flattened scan or
/// a mesh whose coordinates were all projected onto a plane, so the side a contact pushes to is
/// undefined there (issue 14, item 9: `pliant bake` then failed its own model check, exit 3). The
/// error, in words about the mesh: "the mesh has no thickness at N of its M vertices (...)".
Status CheckMeshThickness(const TriangleMesh& mesh);

/// ValidateTriangleMesh, then ComputeMeshNormals: the usual way to build a mesh model.
Status MakeTriangleMesh(std::vector<Eigen::Vector3d> vertices_m,
                        std::vector<Eigen::Vector3i> triangles, TriangleMesh* mesh);

}  // namespace pliant::core
