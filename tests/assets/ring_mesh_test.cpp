// The ring mesher and the mesh checks the other tests rely on: a ring stack closed by poles is a
// closed outward mesh with the closed-form volume of its polygonal prism; the topology check
// catches open, flipped and non-manifold meshes; an unclosed stack is rejected.

#include "procedural/ring_mesh.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace pliant::assets {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Ring of n points on a circle of radius r at height z, counter-clockwise seen from +z.
std::vector<Eigen::Vector3d> Circle(int n, double r, double z) {
  std::vector<Eigen::Vector3d> ring;
  for (int j = 0; j < n; ++j) ring.emplace_back(r * std::cos(2 * kPi * j / n), r * std::sin(2 * kPi * j / n), z);
  return ring;
}

TEST(RingMesh, PolesAndRingsMakeClosedOutwardPrism) {
  // A closed cylinder: bottom pole, bottom disc ring, top ring, top pole.
  const int n = 24;
  const double r = 2e-3, h = 5e-3;
  RingMeshBuilder builder(n);
  builder.StartPole(Eigen::Vector3d::Zero());
  builder.AddRing(Circle(n, r, 0.0), 1);
  builder.AddRing(Circle(n, r, h), 2);
  builder.EndPole(Eigen::Vector3d(0, 0, h), 3);
  core::TriangleMesh mesh;
  std::vector<int> labels;
  ASSERT_TRUE(builder.Build(&mesh, &labels).ok());
  EXPECT_EQ(mesh.num_triangles(), 4 * n);
  EXPECT_TRUE(ComputeMeshTopology(mesh).closed_oriented());
  // Volume of the prism over the inscribed n-gon, (n / 2) r^2 sin(2 pi / n) h, to rounding.
  const double expected = n / 2.0 * r * r * std::sin(2 * kPi / n) * h;
  EXPECT_NEAR(SignedVolume(mesh), expected, 1e-12 * expected);
  // Labels per band: n fan triangles, 2n band triangles, n fan triangles.
  EXPECT_EQ(labels.front(), 1);
  EXPECT_EQ(labels[n], 2);
  EXPECT_EQ(labels.back(), 3);
  // The side faces point away from the axis.
  EXPECT_GT(mesh.face_normals[n].head<2>().dot(mesh.vertices_m[mesh.triangles[n][0]].head<2>()), 0.0);
}

TEST(RingMesh, TopologyCheckCatchesOpenFlippedAndNonManifoldMeshes) {
  // A tetrahedron, outward.
  const std::vector<Eigen::Vector3d> v = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  std::vector<Eigen::Vector3i> f = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}};
  core::TriangleMesh mesh;
  ASSERT_TRUE(core::MakeTriangleMesh(v, f, &mesh).ok());
  EXPECT_TRUE(ComputeMeshTopology(mesh).closed_oriented());
  EXPECT_NEAR(SignedVolume(mesh), 1.0 / 6.0, 1e-15);
  // One face removed: three boundary edges.
  ASSERT_TRUE(core::MakeTriangleMesh(v, {f[0], f[1], f[2]}, &mesh).ok());
  EXPECT_EQ(ComputeMeshTopology(mesh).boundary_edges, 3);
  // One face flipped: its three edges are used twice in the same direction.
  ASSERT_TRUE(core::MakeTriangleMesh(v, {f[0], f[1], f[2], {0, 2, 3}}, &mesh).ok());
  EXPECT_EQ(ComputeMeshTopology(mesh).misoriented_edges, 3);
  // A fifth face on edge 0-1: non-manifold.
  std::vector<Eigen::Vector3d> v5 = v;
  v5.emplace_back(1, 1, -1);
  std::vector<Eigen::Vector3i> f5 = f;
  f5.emplace_back(0, 4, 1);
  ASSERT_TRUE(core::MakeTriangleMesh(v5, f5, &mesh).ok());
  EXPECT_EQ(ComputeMeshTopology(mesh).nonmanifold_edges, 1);
}

TEST(RingMesh, UnclosedStackRejected) {
  RingMeshBuilder builder(8);
  builder.StartPole(Eigen::Vector3d::Zero());
  builder.AddRing(Circle(8, 1.0, 1.0), 0);
  core::TriangleMesh mesh;
  const core::Status status = builder.Build(&mesh, nullptr);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("closed"), std::string::npos);
  RingMeshBuilder wrong(8);
  wrong.StartPole(Eigen::Vector3d::Zero());
  wrong.AddRing(Circle(7, 1.0, 1.0), 0);
  wrong.EndPole(Eigen::Vector3d(0, 0, 2), 0);
  EXPECT_FALSE(wrong.Build(&mesh, nullptr).ok());
}

}  // namespace
}  // namespace pliant::assets
