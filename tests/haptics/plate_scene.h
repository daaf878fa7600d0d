#pragma once
// A scene small enough to reason about by hand, for the scene client and scene run tests.

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <memory>
#include <utility>
#include <vector>

#include "pliant/core/rod_collision.h"
#include "pliant/core/triangle_mesh.h"
#include "pliant/haptics/scene.h"

namespace pliant::haptics {

// A flat square plate (two triangles, 40 mm, normal +z) at the origin, and a straight 20 mm probe
// along -z of the handle: a scene small enough to reason about by hand.
inline LoadedScene PlateScene(double stiffness, double damping) {
  LoadedScene scene;
  scene.spec.source = "plate.json";
  scene.spec.name = "plate";
  core::RodDef& rod = scene.spec.instrument.rod;
  rod.shape.kind = core::RestShapeDef::Kind::kStraight;
  rod.shape.length_m = 20e-3;
  rod.shape.direction = -Eigen::Vector3d::UnitZ();
  rod.section.radius_base_m = rod.section.radius_tip_m = 0.25e-3;
  rod.material = core::StainlessSteelMaterial();
  rod.elements = 10;
  SceneObjectSpec object;
  object.name = "plate";
  object.material.stiffness_n_per_m = stiffness;
  object.material.damping_n_s_per_m = damping;
  scene.spec.objects.push_back(object);
  core::TriangleMesh mesh;
  const double h = 20e-3;
  std::vector<Eigen::Vector3d> v = {{-h, -h, 0}, {h, -h, 0}, {h, h, 0}, {-h, h, 0}};
  std::vector<Eigen::Vector3i> f = {{0, 1, 2}, {0, 2, 3}};
  EXPECT_TRUE(core::MakeTriangleMesh(v, f, &mesh).ok());
  auto body = std::make_unique<core::CollisionBody>();
  EXPECT_TRUE(core::MakeCollisionBody(std::move(mesh), false, body.get()).ok());
  core::CollisionObject o;
  o.body = body.get();
  o.material = object.material;
  scene.objects.push_back(o);
  scene.bodies.push_back(std::move(body));
  scene.triangles.push_back(2);
  return scene;
}

}  // namespace pliant::haptics
