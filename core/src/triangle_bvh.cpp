#include "pliant/core/triangle_bvh.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

namespace pliant::core {
namespace {

// The arrays Restore checks, and what the depth-first walk has seen so far.
struct RestoreCheck {
  const TriangleMesh& mesh;
  const std::vector<TriangleBvhNode>& nodes;
  const std::vector<Eigen::Vector3d>& tri_lower;
  const std::vector<Eigen::Vector3d>& tri_upper;
  int next_leaf_first = 0;  // where the next leaf's range must start (leaves tile in order)
  int depth = 0;            // deepest level reached
};

bool FiniteBox(const Eigen::Vector3d& lower, const Eigen::Vector3d& upper) {
  return lower.allFinite() && upper.allFinite() && (lower.array() <= upper.array()).all();
}

bool BoxContains(const Eigen::Vector3d& lower, const Eigen::Vector3d& upper,
                 const Eigen::Vector3d& inner_lower, const Eigen::Vector3d& inner_upper) {
  return (lower.array() <= inner_lower.array()).all() &&
         (inner_upper.array() <= upper.array()).all();
}

std::string NodeName(int index) { return "triangle bvh: node " + std::to_string(index); }

// Checks the subtree rooted at `index` (at `level`, root = 1) and sets `*end` to the index after
// its last node. Recursion depth is bounded by kMaxDepth (checked before descending).
Status CheckSubtree(RestoreCheck* check, int index, int level, int* end) {
  const int num_nodes = static_cast<int>(check->nodes.size());
  const int nt = check->mesh.num_triangles();
  if (index >= num_nodes) {
    return Status::Error("triangle bvh: a child index " + std::to_string(index) +
                         " must be < the node count " + std::to_string(num_nodes));
  }
  if (level > TriangleBvh::kMaxDepth) {
    return Status::Error(NodeName(index) + " is at depth " + std::to_string(level) +
                         ", deeper than kMaxDepth = " + std::to_string(TriangleBvh::kMaxDepth));
  }
  check->depth = std::max(check->depth, level);
  const TriangleBvhNode& node = check->nodes[index];
  if (!FiniteBox(node.lower_m, node.upper_m)) {
    return Status::Error(NodeName(index) + ": box must be finite with lower <= upper");
  }
  // Leaf: the next range of triangle_order, each triangle box inside the leaf box.
  if (node.count != 0) {
    if (node.count < 0 || node.count > TriangleBvh::kMaxLeafTriangles) {
      return Status::Error(NodeName(index) + ": leaf count " + std::to_string(node.count) +
                           " must be in [1, " + std::to_string(TriangleBvh::kMaxLeafTriangles) +
                           "]");
    }
    if (node.first != check->next_leaf_first || node.count > nt - node.first) {
      return Status::Error(NodeName(index) + ": leaf range [" + std::to_string(node.first) + ", +" +
                           std::to_string(node.count) + ") must start at " +
                           std::to_string(check->next_leaf_first) + " and end <= " +
                           std::to_string(nt) + " (leaves tile the triangle order)");
    }
    for (int i = node.first; i < node.first + node.count; ++i) {
      if (!BoxContains(node.lower_m, node.upper_m, check->tri_lower[i], check->tri_upper[i])) {
        return Status::Error(NodeName(index) + ": leaf box must contain the box of order entry " +
                             std::to_string(i));
      }
    }
    check->next_leaf_first += node.count;
    *end = index + 1;
    return Status::Ok();
  }
  // Inner: the left subtree starts at index + 1 and ends where the right child starts.
  int left_end = 0, right_end = 0;
  if (Status s = CheckSubtree(check, index + 1, level + 1, &left_end); !s.ok()) return s;
  if (node.first != left_end) {
    return Status::Error(NodeName(index) + ": right child " + std::to_string(node.first) +
                         " must follow the left subtree (node " + std::to_string(left_end) +
                         ")");
  }
  if (Status s = CheckSubtree(check, node.first, level + 1, &right_end); !s.ok()) return s;
  for (const int child : {index + 1, node.first}) {
    const TriangleBvhNode& c = check->nodes[child];
    if (!BoxContains(node.lower_m, node.upper_m, c.lower_m, c.upper_m)) {
      return Status::Error(NodeName(index) + ": box must contain the box of child " +
                           std::to_string(child));
    }
  }
  *end = right_end;
  return Status::Ok();
}

}  // namespace

double SegmentBoxDistanceSquared(const Eigen::Vector3d& p, const Eigen::Vector3d& q,
                                 const Eigen::Vector3d& lower, const Eigen::Vector3d& upper) {
  // The squared distance of p + t d to the box is convex in t and quadratic between the parameters
  // where the segment crosses a slab plane. Collect those breakpoints (at most 6) with 0 and 1.
  const Eigen::Vector3d d = q - p;
  double ts[8];
  int n = 0;
  ts[n++] = 0.0;
  ts[n++] = 1.0;
  for (int i = 0; i < 3; ++i) {
    if (d[i] == 0.0) continue;
    const double t0 = (lower[i] - p[i]) / d[i];
    const double t1 = (upper[i] - p[i]) / d[i];
    if (t0 > 0.0 && t0 < 1.0) ts[n++] = t0;
    if (t1 > 0.0 && t1 < 1.0) ts[n++] = t1;
  }
  // Insertion sort of the few breakpoints.
  for (int i = 1; i < n; ++i) {
    for (int j = i; j > 0 && ts[j] < ts[j - 1]; --j) std::swap(ts[j], ts[j - 1]);
  }
  // On each piece, minimise the quadratic of the axes that are outside there; evaluate the distance
  // at the minimiser directly (clamping) rather than from the expanded quadratic, to avoid
  // cancellation far from the box.
  auto point_d2 = [&](double t) {
    const Eigen::Vector3d x = p + t * d;
    return (x - x.cwiseMax(lower).cwiseMin(upper)).squaredNorm();
  };
  double best = point_d2(0.0);
  for (int k = 0; k + 1 < n; ++k) {
    const double t0 = ts[k], t1 = ts[k + 1];
    if (!(t1 > t0)) continue;
    const double tm = 0.5 * (t0 + t1);
    double a2 = 0.0, b1 = 0.0;
    for (int i = 0; i < 3; ++i) {
      const double x = p[i] + tm * d[i];
      double offset;
      if (x < lower[i]) {
        offset = p[i] - lower[i];
      } else if (x > upper[i]) {
        offset = p[i] - upper[i];
      } else {
        continue;
      }
      a2 += d[i] * d[i];
      b1 += offset * d[i];
    }
    const double t = a2 > 0.0 ? std::clamp(-b1 / a2, t0, t1) : t0;
    best = std::min({best, point_d2(t), point_d2(t1)});
  }
  return best;
}

using internal::PrunedSegmentBoxDistanceSquared;

void TriangleBvh::Build(const TriangleMesh& mesh, int leaf_triangles) {
  leaf_triangles_ = std::clamp(leaf_triangles, 1, kMaxLeafTriangles);
  const int nt = mesh.num_triangles();
  nodes_.clear();
  nodes_.reserve(nt > 0 ? 2 * nt : 1);
  order_.resize(nt);
  std::vector<Eigen::Vector3d> centroids(nt);
  for (int t = 0; t < nt; ++t) {
    order_[t] = t;
    const Eigen::Vector3i& tri = mesh.triangles[t];
    centroids[t] =
        (mesh.vertices_m[tri[0]] + mesh.vertices_m[tri[1]] + mesh.vertices_m[tri[2]]) / 3.0;
  }
  depth_ = 0;
  if (nt > 0) BuildRange(mesh, centroids, 0, nt, 1);
  // Boxes of the triangles in leaf order, for the per-triangle test of FindTrianglesNearSegment.
  tri_lower_m_.resize(nt);
  tri_upper_m_.resize(nt);
  for (int i = 0; i < nt; ++i) {
    const Eigen::Vector3i& tri = mesh.triangles[order_[i]];
    const Eigen::Vector3d& a = mesh.vertices_m[tri[0]];
    const Eigen::Vector3d& b = mesh.vertices_m[tri[1]];
    const Eigen::Vector3d& c = mesh.vertices_m[tri[2]];
    tri_lower_m_[i] = a.cwiseMin(b).cwiseMin(c);
    tri_upper_m_[i] = a.cwiseMax(b).cwiseMax(c);
  }
}

Status TriangleBvh::Restore(const TriangleMesh& mesh, std::vector<TriangleBvhNode> nodes,
                            std::vector<int> triangle_order,
                            std::vector<Eigen::Vector3d> triangle_lower_m,
                            std::vector<Eigen::Vector3d> triangle_upper_m, TriangleBvh* out) {
  const int nt = mesh.num_triangles();
  const int nv = mesh.num_vertices();
  // Array sizes.
  if (nodes.empty()) return Status::Error("triangle bvh: must hold >= 1 node (got 0)");
  if (nt < 1) return Status::Error("triangle bvh: the mesh must hold >= 1 triangle (got 0)");
  if (triangle_order.size() != static_cast<size_t>(nt) ||
      triangle_lower_m.size() != static_cast<size_t>(nt) ||
      triangle_upper_m.size() != static_cast<size_t>(nt)) {
    return Status::Error("triangle bvh: triangle order and boxes must hold " + std::to_string(nt) +
                         " entries (got " + std::to_string(triangle_order.size()) + ", " +
                         std::to_string(triangle_lower_m.size()) + ", " +
                         std::to_string(triangle_upper_m.size()) + ")");
  }
  // triangle_order is a permutation; each triangle box is finite and contains its triangle.
  std::vector<char> seen(nt, 0);
  for (int i = 0; i < nt; ++i) {
    const int t = triangle_order[i];
    if (t < 0 || t >= nt || seen[t]) {
      return Status::Error("triangle bvh: triangle order entry " + std::to_string(i) + " (" +
                           std::to_string(t) + ") must be a triangle index in [0, " +
                           std::to_string(nt) + ") listed once");
    }
    seen[t] = 1;
    if (!FiniteBox(triangle_lower_m[i], triangle_upper_m[i])) {
      return Status::Error("triangle bvh: box of order entry " + std::to_string(i) +
                           " must be finite with lower <= upper");
    }
    for (int k = 0; k < 3; ++k) {
      const int v = mesh.triangles[t][k];
      if (v < 0 || v >= nv ||
          !BoxContains(triangle_lower_m[i], triangle_upper_m[i], mesh.vertices_m[v],
                       mesh.vertices_m[v])) {
        return Status::Error("triangle bvh: box of order entry " + std::to_string(i) +
                             " must contain triangle " + std::to_string(t));
      }
    }
  }
  // The tree: depth-first from the root, every node once, leaves tiling the order.
  RestoreCheck check{mesh, nodes, triangle_lower_m, triangle_upper_m};
  int end = 0;
  if (Status s = CheckSubtree(&check, 0, 1, &end); !s.ok()) return s;
  if (end != static_cast<int>(nodes.size())) {
    return Status::Error("triangle bvh: the tree ends at node " + std::to_string(end) +
                         " but " + std::to_string(nodes.size()) +
                         " nodes are stored (every node must be reached once)");
  }
  if (check.next_leaf_first != nt) {
    return Status::Error("triangle bvh: the leaves cover " +
                         std::to_string(check.next_leaf_first) + " of " + std::to_string(nt) +
                         " triangles");
  }
  // Accept.
  out->nodes_ = std::move(nodes);
  out->order_ = std::move(triangle_order);
  out->tri_lower_m_ = std::move(triangle_lower_m);
  out->tri_upper_m_ = std::move(triangle_upper_m);
  out->depth_ = check.depth;
  return Status::Ok();
}

int TriangleBvh::BuildRange(const TriangleMesh& mesh, const std::vector<Eigen::Vector3d>& centroids,
                            int begin, int end, int level) {
  depth_ = std::max(depth_, level);
  const int index = static_cast<int>(nodes_.size());
  nodes_.emplace_back();
  // Bounds of the triangles and of their centroids.
  Eigen::Vector3d lower = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d upper = -lower;
  Eigen::Vector3d clower = lower, cupper = upper;
  for (int i = begin; i < end; ++i) {
    const Eigen::Vector3i& tri = mesh.triangles[order_[i]];
    for (int k = 0; k < 3; ++k) {
      lower = lower.cwiseMin(mesh.vertices_m[tri[k]]);
      upper = upper.cwiseMax(mesh.vertices_m[tri[k]]);
    }
    clower = clower.cwiseMin(centroids[order_[i]]);
    cupper = cupper.cwiseMax(centroids[order_[i]]);
  }
  nodes_[index].lower_m = lower;
  nodes_[index].upper_m = upper;
  // Leaf.
  if (end - begin <= leaf_triangles_) {
    nodes_[index].first = begin;
    nodes_[index].count = end - begin;
    return index;
  }
  // Median split on the longest centroid axis; halves the count, so the depth stays logarithmic.
  int axis;
  (cupper - clower).maxCoeff(&axis);
  const int mid = begin + (end - begin) / 2;
  std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end,
                   [&](int x, int y) { return centroids[x][axis] < centroids[y][axis]; });
  BuildRange(mesh, centroids, begin, mid, level + 1);
  const int right = BuildRange(mesh, centroids, mid, end, level + 1);
  nodes_[index].first = right;
  nodes_[index].count = 0;
  return index;
}

int TriangleBvh::FindTrianglesNearSegment(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                          double radius_m, int capacity, int* out) const {
  if (nodes_.empty()) return 0;
  const double r2 = radius_m * radius_m;
  const Eigen::Vector3d seg_lower = a.cwiseMin(b), seg_upper = a.cwiseMax(b);
  int found = 0;
  int stack[kMaxDepth + 1];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const TriangleBvhNode& node = nodes_[stack[--top]];
    // Prune a box farther than r (it bounds all triangle boxes below it).
    if (PrunedSegmentBoxDistanceSquared(a, b, seg_lower, seg_upper, node.lower_m, node.upper_m,
                                        r2) > r2) {
      continue;
    }
    if (node.count == 0) {
      const int left = static_cast<int>(&node - nodes_.data()) + 1;
      stack[top++] = node.first;
      stack[top++] = left;
      continue;
    }
    // Leaf: test each triangle's own box.
    for (int i = node.first; i < node.first + node.count; ++i) {
      if (PrunedSegmentBoxDistanceSquared(a, b, seg_lower, seg_upper, tri_lower_m_[i],
                                          tri_upper_m_[i], r2) > r2) {
        continue;
      }
      if (found < capacity) out[found] = order_[i];
      ++found;
    }
  }
  return found;
}

bool TriangleBvh::FindClosestTriangle(const TriangleMesh& mesh, const Eigen::Vector3d& a,
                                      const Eigen::Vector3d& b, double max_distance_m,
                                      int* triangle, SegmentTriangleClosest* closest) const {
  return FindClosestTriangleIf(mesh, a, b, max_distance_m, [](int) { return true; }, triangle,
                               closest);
}

}  // namespace pliant::core
