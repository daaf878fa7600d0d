#pragma once
/// \file triangle_bvh.h
/// Axis-aligned bounding-box tree over the triangles of a mesh: the broad phase of rod-mesh collision.
/// Built once with the mesh model; queries read it and allocate nothing.
///
/// Design note. Nodes sit in one flat array in depth-first order: an inner node's left child is the
/// next node and it stores the index of its right child, a leaf stores a range of `triangle_order`.
/// The split is at the median triangle (by centroid) along the longest axis of the centroid bounds,
/// so the tree is balanced: depth <= ceil(log2(num_triangles)) + 1, which bounds the fixed traversal
/// stack. Leaves hold at most kDefaultLeafTriangles = 16 triangles unless Build is given another size
/// (1..kMaxLeafTriangles = 16; docs/ACCURACY.md measures the trade). The rejected alternative, a SAH split,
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
#include <algorithm>
#include <cmath>
#include <utility>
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
  static constexpr int kMaxLeafTriangles = 16;
  /// Leaf size of Build's default: the fastest per query on the contact benchmark.
  static constexpr int kDefaultLeafTriangles = 16;
  /// Traversal stack size; Build keeps the depth below it (balanced median split).
  static constexpr int kMaxDepth = 64;

  /// Builds the tree over all triangles of `mesh` (which passed ValidateTriangleMesh) with leaves of
  /// at most `leaf_triangles` triangles (clamped to [1, kMaxLeafTriangles]). Allocates.
  void Build(const TriangleMesh& mesh, int leaf_triangles = kDefaultLeafTriangles);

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

  /// FindClosestTriangle over the triangles t for which `keep(t)` is true (a callable
  /// bool(int)); the others are skipped as if absent. With kLowestIndexOnTies, ties go to the
  /// lowest triangle index instead of the first found, and every bound prunes only once it exceeds
  /// the best distance by more than its round-off (internal::RoundOffSafeBound2): the result is then
  /// the minimum of (squared distance, triangle index) over the kept triangles within
  /// max_distance_m, whatever the traversal order, so another search over the same triangles (the
  /// capsule query's, capsule_mesh_query.h) can return the same triangle to the bit. Allocates
  /// nothing.
  template <bool kLowestIndexOnTies = false, typename Keep>
  bool FindClosestTriangleIf(const TriangleMesh& mesh, const Eigen::Vector3d& a,
                             const Eigen::Vector3d& b, double max_distance_m, Keep&& keep,
                             int* triangle, SegmentTriangleClosest* closest) const;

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
  int leaf_triangles_ = kDefaultLeafTriangles;  // Build's leaf size
  int BuildRange(const TriangleMesh& mesh, const std::vector<Eigen::Vector3d>& centroids,
                 int begin, int end, int level);

  std::vector<TriangleBvhNode> nodes_;
  std::vector<int> order_;
  std::vector<Eigen::Vector3d> tri_lower_m_;  // box of triangle_order[i] (m).
  std::vector<Eigen::Vector3d> tri_upper_m_;
  int depth_ = 0;
};

namespace internal {

/// Squared distance between two axis-aligned boxes: a lower bound of the distance between anything
/// inside them (six compares). The traversals test it before the exact segment-box distance, which
/// costs about ten times more; most boxes a query rejects fail this test already.
inline double BoxBoxDistanceSquared(const Eigen::Vector3d& lower_a, const Eigen::Vector3d& upper_a,
                                    const Eigen::Vector3d& lower_b,
                                    const Eigen::Vector3d& upper_b) {
  double d2 = 0.0;
  for (int i = 0; i < 3; ++i) {
    const double gap = std::max({0.0, lower_b[i] - upper_a[i], lower_a[i] - upper_b[i]});
    d2 += gap * gap;
  }
  return d2;
}

/// A lower bound of a squared distance (m^2), lowered by far more than its round-off (relative
/// 1e-9, absolute 1e-30 m^2, a femtometre squared): below the squared distance ClosestSegmentTriangle
/// computes for any triangle the bound holds for, where the bound itself (a box or plane distance
/// of millimetre coordinates) may exceed it by a few ulps. Used where a search must not prune a
/// triangle that ties the best distance (FindClosestTriangleIf<true>, the capsule query).
inline double RoundOffSafeBound2(double bound2) { return bound2 * (1.0 - 1e-9) - 1e-30; }

/// True when segment a-b meets the closed box (slab test, Kay & Kajiya 1986): the boxes on the
/// path to the leaves near a query contain the segment, and their distance is 0 without the
/// piecewise minimisation.
inline bool SegmentCrossesBox(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                              const Eigen::Vector3d& lower, const Eigen::Vector3d& upper) {
  double t0 = 0.0, t1 = 1.0;
  for (int i = 0; i < 3; ++i) {
    const double d = b[i] - a[i];
    if (d == 0.0) {
      if (a[i] < lower[i] || a[i] > upper[i]) return false;
      continue;
    }
    double ta = (lower[i] - a[i]) / d, tb = (upper[i] - a[i]) / d;
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  return true;
}

/// Exact segment-box distance, unless the cheap box-box bound already exceeds `limit2` (then that
/// bound, which is then > limit2 as well).
inline double PrunedSegmentBoxDistanceSquared(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                              const Eigen::Vector3d& seg_lower,
                                              const Eigen::Vector3d& seg_upper,
                                              const Eigen::Vector3d& lower,
                                              const Eigen::Vector3d& upper, double limit2) {
  const double bound = BoxBoxDistanceSquared(seg_lower, seg_upper, lower, upper);
  if (bound > limit2) return bound;
  // A point (a distance field's bake): the box-box distance is the exact point-box distance.
  if (seg_lower == seg_upper) return bound;
  if (SegmentCrossesBox(a, b, lower, upper)) return 0.0;
  return SegmentBoxDistanceSquared(a, b, lower, upper);
}

}  // namespace internal

template <bool kLowestIndexOnTies, typename Keep>
bool TriangleBvh::FindClosestTriangleIf(const TriangleMesh& mesh, const Eigen::Vector3d& a,
                                        const Eigen::Vector3d& b, double max_distance_m,
                                        Keep&& keep, int* triangle,
                                        SegmentTriangleClosest* closest) const {
  using internal::BoxBoxDistanceSquared;
  using internal::PrunedSegmentBoxDistanceSquared;
  if (nodes_.empty()) return false;
  // Depth-first, nearer child first, pruning boxes farther than the best distance so far. Box
  // distances are exact where they decide anything; the box-box bound only skips work early.
  double best2 = max_distance_m * max_distance_m;
  // A bound beyond the best so far: nothing under it can be accepted.
  auto beyond = [&best2](double bound2) {
    return (kLowestIndexOnTies ? internal::RoundOffSafeBound2(bound2) : bound2) > best2;
  };
  const Eigen::Vector3d seg_lower = a.cwiseMin(b), seg_upper = a.cwiseMax(b);
  bool any = false;
  int stack[kMaxDepth + 1];
  double stack_d2[kMaxDepth + 1];
  int top = 0;
  stack[top] = 0;
  stack_d2[top++] = PrunedSegmentBoxDistanceSquared(a, b, seg_lower, seg_upper, nodes_[0].lower_m,
                                                    nodes_[0].upper_m, best2);
  while (top > 0) {
    --top;
    if (beyond(stack_d2[top])) continue;
    const int index = stack[top];
    const TriangleBvhNode& node = nodes_[index];
    if (node.count == 0) {
      const int left = index + 1, right = node.first;
      const double dl = PrunedSegmentBoxDistanceSquared(
          a, b, seg_lower, seg_upper, nodes_[left].lower_m, nodes_[left].upper_m, best2);
      const double dr = PrunedSegmentBoxDistanceSquared(
          a, b, seg_lower, seg_upper, nodes_[right].lower_m, nodes_[right].upper_m, best2);
      // Push the farther first so the nearer is popped next; children beyond the bound are dropped.
      const bool left_first = dl <= dr;
      const double d_far = left_first ? dr : dl, d_near = left_first ? dl : dr;
      if (!beyond(d_far)) {
        stack[top] = left_first ? right : left;
        stack_d2[top++] = d_far;
      }
      if (!beyond(d_near)) {
        stack[top] = left_first ? left : right;
        stack_d2[top++] = d_near;
      }
      continue;
    }
    // Leaf: exact closest points of each kept triangle whose own box is within the bound.
    for (int i = node.first; i < node.first + node.count; ++i) {
      if (beyond(BoxBoxDistanceSquared(seg_lower, seg_upper, tri_lower_m_[i], tri_upper_m_[i]))) {
        continue;
      }
      const int t = order_[i];
      if (!keep(t)) continue;
      // Lower bound from the triangle's plane: a segment that stays on one side is at least
      // min(|s_a|, |s_b|) from it (two dot products against the exact test's ~40 flops).
      if (!mesh.face_normals.empty()) {
        const Eigen::Vector3d& n = mesh.face_normals[t];
        const Eigen::Vector3d& p0 = mesh.vertices_m[mesh.triangles[t][0]];
        const double sa = n.dot(a - p0), sb = n.dot(b - p0);
        if (sa * sb > 0.0) {
          const double plane = std::min(std::abs(sa), std::abs(sb));
          if (beyond(plane * plane)) continue;
        }
      }
      const SegmentTriangleClosest c = ClosestSegmentMeshTriangle(mesh, t, a, b);
      const double d2 = c.distance_m * c.distance_m;
      const bool better = kLowestIndexOnTies
                              ? d2 < best2 || (d2 == best2 && (!any || t < *triangle))
                              : d2 < best2 || (!any && d2 <= best2);
      if (better) {
        best2 = d2;
        any = true;
        *triangle = t;
        *closest = c;
      }
    }
  }
  return any;
}

}  // namespace pliant::core
