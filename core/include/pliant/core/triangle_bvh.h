#pragma once
/// \file triangle_bvh.h
/// Axis-aligned bounding-box tree over the triangles of a mesh: the broad phase of rod-mesh collision.
/// Built once with the mesh model; queries read it and allocate nothing.
///
/// Design note. Nodes sit in one flat array in depth-first order: an inner node's left child is the
/// next node and it stores the index of its right child, a leaf stores a range of `triangle_order`.
/// The split is at the median triangle (by centroid) along the longest axis of the centroid bounds,
/// so the tree is balanced: depth <= ceil(log2(num_triangles)) + 1, which bounds the fixed traversal
/// stack. Leaves hold at most kMaxLeafTriangles = 4 triangles. The rejected alternative, a SAH split,
/// builds slower and only pays off on very uneven meshes; it can replace the split later without
/// changing the layout. Distances to boxes are exact Euclidean segment-box distances (a 1-D convex
/// piecewise-quadratic minimisation over the slab crossings), so "within r" means what it says.
///
/// A tree saved to a file (baked_mesh.h) comes back through Restore, which accepts only arrays a
/// query can traverse safely and correctly: the nodes form a binary tree in depth-first order, its
/// leaves tile triangle_order in order, triangle_order is a permutation, leaves hold
/// 1..kMaxLeafTriangles triangles, the depth is <= kMaxDepth (the traversal stacks hold
/// kMaxDepth + 1 entries), and every box is finite and conservative (a triangle box contains its
/// triangle, a node box the boxes below it), so no query reads out of bounds or misses a triangle.
/// Restore checks and does not rebuild (rebuilding would make the stored tree pointless; the checks
/// are O(num_triangles), one pass).

#include <Eigen/Core>
#include <vector>

#include "pliant/core/capsule_mesh_query.h"
#include "pliant/core/status.h"
#include "pliant/core/triangle_mesh.h"

namespace pliant::core {

/// One node of a TriangleBvh.
struct TriangleBvhNode {
  Eigen::Vector3d lower_m = Eigen::Vector3d::Zero();  ///< box minimum corner (m).
  Eigen::Vector3d upper_m = Eigen::Vector3d::Zero();  ///< box maximum corner (m).
  /// Leaf: first entry of its range in triangle_order. Inner: index of the right child (the left
  /// child is the next node).
  int first = 0;
  int count = 0;  ///< leaf: number of triangles, 1..kMaxLeafTriangles; inner: 0.
};

/// Exact squared Euclidean distance (m^2) between segment p-q and the box [lower, upper].
double SegmentBoxDistanceSquared(const Eigen::Vector3d& p, const Eigen::Vector3d& q,
                                 const Eigen::Vector3d& lower, const Eigen::Vector3d& upper);

/// AABB tree over the triangles of one mesh (model data).
class TriangleBvh {
 public:
  /// Most triangles in a leaf.
  static constexpr int kMaxLeafTriangles = 4;
  /// Traversal stack size; Build keeps the depth below it (balanced median split).
  static constexpr int kMaxDepth = 64;

  /// Builds the tree over all triangles of `mesh` (which passed ValidateTriangleMesh). Allocates.
  void Build(const TriangleMesh& mesh);

  /// Restores a tree from the arrays of a built one (nodes(), triangle_order(),
  /// triangle_lower_m(), triangle_upper_m()) over `mesh` (which passed ValidateTriangleMesh; the
  /// mesh the tree was built from). Checks, in one O(num_triangles) pass: at least one node; every
  /// node reached once from the root in depth-first order (an inner node's left child is the next
  /// node, its right child `first` follows the left subtree, the tree ends at the last node);
  /// leaves with count in [1, kMaxLeafTriangles] whose ranges tile [0, num_triangles) in order;
  /// depth <= kMaxDepth; triangle_order a permutation of 0..num_triangles-1; the two box arrays
  /// num_triangles long; every box finite with lower <= upper, each triangle box containing its
  /// triangle's vertices and each node box containing its children's (or its triangles') boxes.
  /// On success moves the arrays into `out` (depth recomputed); on failure returns an error naming
  /// the node or entry and the rule, and leaves `out` unchanged. Allocates.
  static Status Restore(const TriangleMesh& mesh, std::vector<TriangleBvhNode> nodes,
                        std::vector<int> triangle_order,
                        std::vector<Eigen::Vector3d> triangle_lower_m,
                        std::vector<Eigen::Vector3d> triangle_upper_m, TriangleBvh* out);

  /// Triangles whose own axis-aligned box is within `radius_m` (Euclidean, >= 0) of segment a-b (m).
  /// Writes the first min(found, capacity) triangle indices to `out` (capacity >= 0 entries), in
  /// tree order, and returns the number found; a return above `capacity` means the buffer overflowed
  /// and the rest were dropped. Allocates nothing.
  int FindTrianglesNearSegment(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius_m,
                               int capacity, int* out) const;

  /// The triangle of `mesh` (the one the tree was built from) closest to segment a-b, if its distance
  /// is <= max_distance_m; writes its index and closest points and returns true, else returns false
  /// and leaves the outputs alone. Ties between triangles at the same distance go to the one found
  /// first in tree order. Allocates nothing.
  bool FindClosestTriangle(const TriangleMesh& mesh, const Eigen::Vector3d& a,
                           const Eigen::Vector3d& b, double max_distance_m, int* triangle,
                           SegmentTriangleClosest* closest) const;

  /// Nodes, root first (empty before Build).
  const std::vector<TriangleBvhNode>& nodes() const { return nodes_; }
  /// Triangle indices in leaf order; a leaf covers [first, first + count).
  const std::vector<int>& triangle_order() const { return order_; }
  /// Lower corner of the box of triangle triangle_order()[i] for each i (m), num_triangles entries.
  const std::vector<Eigen::Vector3d>& triangle_lower_m() const { return tri_lower_m_; }
  /// Upper corner of the box of triangle triangle_order()[i] for each i (m), num_triangles entries.
  const std::vector<Eigen::Vector3d>& triangle_upper_m() const { return tri_upper_m_; }
  /// Depth of the tree (1 for a single leaf).
  int depth() const { return depth_; }

 private:
  int BuildRange(const TriangleMesh& mesh, const std::vector<Eigen::Vector3d>& centroids,
                 int begin, int end, int level);

  std::vector<TriangleBvhNode> nodes_;
  std::vector<int> order_;
  std::vector<Eigen::Vector3d> tri_lower_m_;  // box of triangle_order[i] (m).
  std::vector<Eigen::Vector3d> tri_upper_m_;
  int depth_ = 0;
};

}  // namespace pliant::core
