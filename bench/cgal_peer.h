#pragma once
/// \file cgal_peer.h
/// CGAL's AABB tree as a benchmark peer of Pliant's BVH (`pliant_bench contact`). CGAL lives in
/// cgal_peer.cpp only (one translation unit: ~70 s and ~2.4 GB to compile).
///
/// Design note. CGAL 5.5's AABB tree answers point distance queries natively
/// (closest_point_and_primitive, accelerated by its internal KD-tree of hints). It has no
/// segment-triangle distance (CGAL 5.5 has no Segment_3-Triangle_3 squared_distance), so the
/// segment query is a traversal with CGAL's own primitives: do_intersect(Segment_3, Triangle_3)
/// for a crossing, else the minimum of squared_distance(Point_3, Triangle_3) for both end points and
/// squared_distance(Segment_3, Segment_3) against the three edges; boxes are pruned with
/// do_intersect(Segment_3, Bbox_3) on the box grown by the best distance so far, children visited
/// nearest first (traversal_with_priority), the bound seeded by the native point query at the
/// segment midpoint. That is how a CGAL user would write it; the alternative, sampling points along
/// the segment, answers a different question.

#include <Eigen/Core>
#include <memory>

#include "pliant/core/triangle_mesh.h"

namespace pliant::bench {

/// A CGAL AABB tree over one mesh's triangles.
class CgalPeer {
 public:
  CgalPeer();
  ~CgalPeer();
  CgalPeer(const CgalPeer&) = delete;
  CgalPeer& operator=(const CgalPeer&) = delete;

  /// Builds the tree (and the distance-query accelerator) over `mesh`.
  void Build(const core::TriangleMesh& mesh);
  /// Squared distance (m^2) from point p to the mesh: CGAL's native query.
  double PointSquaredDistance(const Eigen::Vector3d& p) const;
  /// Squared distance (m^2) from segment p-q to the mesh (see the design note).
  double SegmentSquaredDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& q) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pliant::bench
