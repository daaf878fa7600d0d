#include "cgal_peer.h"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/squared_distance_3.h>
#include <CGAL/intersections.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

namespace pliant::bench {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = Kernel::Point_3;
using Segment = Kernel::Segment_3;
using Triangle = Kernel::Triangle_3;
using Iterator = std::vector<Triangle>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<Kernel, Iterator>;
using Traits = CGAL::AABB_traits<Kernel, Primitive>;
using Tree = CGAL::AABB_tree<Traits>;

Point ToPoint(const Eigen::Vector3d& v) { return Point(v.x(), v.y(), v.z()); }

/// Squared distance of a segment and a triangle from CGAL primitives (see cgal_peer.h).
double SegmentTriangleSquaredDistance(const Segment& s, const Triangle& t) {
  if (CGAL::do_intersect(s, t)) return 0.0;
  double d2 = std::min(CGAL::to_double(CGAL::squared_distance(s.source(), t)),
                       CGAL::to_double(CGAL::squared_distance(s.target(), t)));
  for (int k = 0; k < 3; ++k) {
    const Segment edge(t.vertex(k), t.vertex((k + 1) % 3));
    d2 = std::min(d2, CGAL::to_double(CGAL::squared_distance(s, edge)));
  }
  return d2;
}

/// Traversal traits: nearest triangle to a segment, pruning boxes grown by the best distance.
class SegmentDistanceTraits {
 public:
  using Priority = double;
  SegmentDistanceTraits(const Point& mid, double d2) : mid_(mid), best_d2_(d2) {}

  bool go_further() const { return best_d2_ > 0.0; }
  void intersection(const Segment& s, const Primitive& primitive) {
    best_d2_ = std::min(best_d2_, SegmentTriangleSquaredDistance(s, primitive.datum()));
  }
  template <typename Node>
  bool do_intersect(const Segment& s, const Node& node) const {
    const CGAL::Bbox_3& b = node.bbox();
    const double d = std::sqrt(best_d2_);
    const CGAL::Bbox_3 grown(b.xmin() - d, b.ymin() - d, b.zmin() - d, b.xmax() + d,
                             b.ymax() + d, b.zmax() + d);
    return CGAL::do_intersect(s, grown);
  }
  template <typename Node>
  std::pair<bool, Priority> do_intersect_with_priority(const Segment& s, const Node& node) const {
    if (!do_intersect(s, node)) return {false, 0.0};
    // Nearest box (to the segment's midpoint) first: priority = -(squared point-box distance).
    const CGAL::Bbox_3& b = node.bbox();
    double d2 = 0.0;
    for (int i = 0; i < 3; ++i) {
      const double c = mid_[i];
      const double e = c < b.min(i) ? b.min(i) - c : (c > b.max(i) ? c - b.max(i) : 0.0);
      d2 += e * e;
    }
    return {true, -d2};
  }
  double best_d2() const { return best_d2_; }

 private:
  Point mid_;
  double best_d2_;
};

}  // namespace

struct CgalPeer::Impl {
  std::vector<Triangle> triangles;
  Tree tree;
};

CgalPeer::CgalPeer() : impl_(std::make_unique<Impl>()) {}
CgalPeer::~CgalPeer() = default;

void CgalPeer::Build(const core::TriangleMesh& mesh) {
  impl_->triangles.clear();
  impl_->triangles.reserve(mesh.triangles.size());
  for (const Eigen::Vector3i& t : mesh.triangles) {
    impl_->triangles.emplace_back(ToPoint(mesh.vertices_m[t[0]]), ToPoint(mesh.vertices_m[t[1]]),
                                  ToPoint(mesh.vertices_m[t[2]]));
  }
  impl_->tree.clear();
  impl_->tree.insert(impl_->triangles.begin(), impl_->triangles.end());
  impl_->tree.build();
  impl_->tree.accelerate_distance_queries();
}

double CgalPeer::PointSquaredDistance(const Eigen::Vector3d& p) const {
  return CGAL::to_double(impl_->tree.squared_distance(ToPoint(p)));
}

double CgalPeer::SegmentSquaredDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& q) const {
  const Segment s(ToPoint(p), ToPoint(q));
  const Point mid = CGAL::midpoint(s.source(), s.target());
  // Seed the bound with the native point query at the midpoint (its triangle's segment distance).
  const auto hint = impl_->tree.closest_point_and_primitive(mid);
  SegmentDistanceTraits traits(mid, SegmentTriangleSquaredDistance(s, *hint.second));
  impl_->tree.traversal_with_priority(s, traits);
  return traits.best_d2();
}

}  // namespace pliant::bench
