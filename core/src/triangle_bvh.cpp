#include "pliant/core/triangle_bvh.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace pliant::core {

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

namespace {

/// Squared distance between two axis-aligned boxes: a lower bound of the distance between anything
/// inside them, six compares. The traversals test it before the exact segment-box distance, which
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
  if (SegmentCrossesBox(a, b, lower, upper)) return 0.0;
  return SegmentBoxDistanceSquared(a, b, lower, upper);
}

}  // namespace

void TriangleBvh::Build(const TriangleMesh& mesh) {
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
  if (end - begin <= kMaxLeafTriangles) {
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
  if (nodes_.empty()) return false;
  // Depth-first, nearer child first, pruning boxes farther than the best distance so far. Box
  // distances are exact where they decide anything; the box-box bound only skips work early.
  double best2 = max_distance_m * max_distance_m;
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
    if (stack_d2[top] > best2) continue;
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
      if (d_far <= best2) {
        stack[top] = left_first ? right : left;
        stack_d2[top++] = d_far;
      }
      if (d_near <= best2) {
        stack[top] = left_first ? left : right;
        stack_d2[top++] = d_near;
      }
      continue;
    }
    // Leaf: exact closest points of each triangle whose own box is within the bound.
    for (int i = node.first; i < node.first + node.count; ++i) {
      if (BoxBoxDistanceSquared(seg_lower, seg_upper, tri_lower_m_[i], tri_upper_m_[i]) > best2) {
        continue;
      }
      const int t = order_[i];
      const SegmentTriangleClosest c = ClosestSegmentMeshTriangle(mesh, t, a, b);
      const double d2 = c.distance_m * c.distance_m;
      if (d2 < best2 || (!any && d2 <= best2)) {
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
