#include "fcl_peer.h"

#include <fcl/geometry/bvh/BVH_model.h>
#include <fcl/geometry/shape/capsule.h>
#include <fcl/narrowphase/collision_object.h>
#include <fcl/narrowphase/distance.h>

#include <Eigen/Geometry>
#include <vector>

namespace pliant::bench {

struct FclPeer::Impl {
  std::shared_ptr<fcl::BVHModel<fcl::OBBRSSd>> model;
  std::unique_ptr<fcl::CollisionObjectd> object;
  // The query capsule, kept between calls as an FCL user would (rebuilt when its size changes).
  std::unique_ptr<fcl::CollisionObjectd> capsule;
  double capsule_radius = -1.0, capsule_length = -1.0;
};

FclPeer::FclPeer() : impl_(std::make_unique<Impl>()) {}
FclPeer::~FclPeer() = default;

void FclPeer::Build(const core::TriangleMesh& mesh) {
  std::vector<fcl::Vector3d> points(mesh.vertices_m.begin(), mesh.vertices_m.end());
  std::vector<fcl::Triangle> triangles;
  triangles.reserve(mesh.triangles.size());
  for (const Eigen::Vector3i& t : mesh.triangles) triangles.emplace_back(t[0], t[1], t[2]);
  impl_->model = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
  impl_->model->beginModel(static_cast<int>(triangles.size()), static_cast<int>(points.size()));
  impl_->model->addSubModel(points, triangles);
  impl_->model->endModel();
  impl_->object = std::make_unique<fcl::CollisionObjectd>(impl_->model);
}

double FclPeer::CapsuleDistance(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                double radius_m) {
  // FCL's capsule lies along its local z axis, centred at the origin.
  const Eigen::Vector3d axis = b - a;
  const double length = axis.norm();
  fcl::Transform3d pose = fcl::Transform3d::Identity();
  pose.linear() = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis / length)
                      .toRotationMatrix();
  pose.translation() = 0.5 * (a + b);
  if (impl_->capsule == nullptr || impl_->capsule_radius != radius_m ||
      impl_->capsule_length != length) {
    impl_->capsule = std::make_unique<fcl::CollisionObjectd>(
        std::make_shared<fcl::Capsuled>(radius_m, length));
    impl_->capsule_radius = radius_m;
    impl_->capsule_length = length;
  }
  impl_->capsule->setTransform(pose);
  impl_->capsule->computeAABB();
  fcl::DistanceRequestd request;
  fcl::DistanceResultd result;
  fcl::distance(impl_->capsule.get(), impl_->object.get(), request, result);
  return result.min_distance;
}

}  // namespace pliant::bench
