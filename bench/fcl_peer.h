#pragma once
/// \file fcl_peer.h
/// FCL (the Flexible Collision Library, libfcl-dev 0.7) as a benchmark peer: capsule-mesh distance
/// with FCL's OBBRSS bounding-volume hierarchy, the configuration FCL recommends for distance
/// queries. Benchmark only; nothing in Pliant links FCL.

#include <Eigen/Core>
#include <memory>

#include "pliant/core/triangle_mesh.h"

namespace pliant::bench {

/// One mesh as an FCL BVHModel<OBBRSS> collision object.
class FclPeer {
 public:
  FclPeer();
  ~FclPeer();
  FclPeer(const FclPeer&) = delete;
  FclPeer& operator=(const FclPeer&) = delete;

  /// Builds the BVH over `mesh`.
  void Build(const core::TriangleMesh& mesh);
  /// Distance (m) between the capsule a-b of radius `radius_m` and the mesh (FCL's
  /// DistanceResult::min_distance; FCL reports -1 when they overlap). Keeps the capsule object
  /// between calls.
  double CapsuleDistance(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius_m);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pliant::bench
