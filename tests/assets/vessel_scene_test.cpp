// The curved vessel: a closed genus-1 surface whose volume equals the closed form of its
// tessellation exactly and the smooth tube's pi (ro^2 - ri^2) L within the derived deficit; the
// lumen has the stated radius about the centreline; entry and target on the centreline.

#include "procedural/vessel_scene.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "pliant/core/triangle_bvh.h"
#include "procedural/ring_mesh.h"

namespace pliant::assets {
namespace {

constexpr double kPi = 3.14159265358979323846;

VesselScene Make(const VesselSceneDef& def = VesselSceneDef()) {
  VesselScene vessel;
  const core::Status status = MakeVesselScene(def, &vessel);
  EXPECT_TRUE(status.ok()) << status.message();
  return vessel;
}

TEST(VesselScene, MeshIsClosedOutwardGenusOne) {
  const VesselScene vessel = Make();
  const MeshTopology topo = ComputeMeshTopology(vessel.mesh);
  EXPECT_TRUE(topo.closed_oriented());
  EXPECT_GT(SignedVolume(vessel.mesh), 0.0);
  EXPECT_EQ(vessel.mesh.num_vertices() - topo.edges + vessel.mesh.num_triangles(), 0);  // a torus.
  EXPECT_GT(vessel.mesh.num_triangles(), 3000);
  EXPECT_LT(vessel.mesh.num_triangles(), 30000);
}

TEST(VesselScene, VolumeMatchesClosedForms) {
  const VesselSceneDef def;
  const VesselScene vessel = Make(def);
  const double ri = def.inner_radius_m, ro = ri + def.wall_thickness_m;
  const int n = def.segments;
  // Exact for this tessellation: rings are inscribed N-gons (area k pi (ro^2 - ri^2), k =
  // (N / 2 pi) sin(2 pi / N)); a straight piece is a prism; between two bend rings turned by dphi
  // the generators are parallel chords, so the piece's volume is A R sin(dphi) (Cavalieri).
  const int bend_steps = static_cast<int>(std::ceil(def.bend_radius_m * def.bend_angle_rad / def.step_m - 1e-9));
  const double dphi = def.bend_angle_rad / bend_steps;
  const double area = n / 2.0 * std::sin(2 * kPi / n) * (ro * ro - ri * ri);
  const double tessellated = area * (def.entry_length_m + def.exit_length_m + bend_steps * def.bend_radius_m * std::sin(dphi));
  const double volume = SignedVolume(vessel.mesh);
  EXPECT_NEAR(volume, tessellated, 1e-12 * tessellated);  // rounding only.
  // The smooth tube (Pappus): pi (ro^2 - ri^2) L; the mesh is smaller by the polygon deficit and
  // the bend's sin(dphi) / dphi, both derived above.
  const double smooth = kPi * (ro * ro - ri * ri) * vessel.data.length_m;
  const double deficit = 1.0 - (n / (2 * kPi)) * std::sin(2 * kPi / n) * 1.0 + dphi * dphi / 6.0;
  EXPECT_LT(volume, smooth);
  EXPECT_GT(volume, smooth * (1.0 - deficit));
}

TEST(VesselScene, LumenHasStatedRadiusAboutCentreline) {
  const VesselSceneDef def;
  const VesselScene vessel = Make(def);
  core::TriangleBvh bvh;
  bvh.Build(vessel.mesh);
  // Interior centreline points are ri cos(pi / N) .. ri from the lumen wall (the inscribed
  // polygon; on the bend the chords' sag towards the axis, step^2 / 8 (R - ri), is < 1 um).
  const double ri = def.inner_radius_m;
  for (size_t i = 1; i + 1 < vessel.data.centreline_m.size(); ++i) {
    const Eigen::Vector3d& p = vessel.data.centreline_m[i];
    int tri = -1;
    core::SegmentTriangleClosest c;
    ASSERT_TRUE(bvh.FindClosestTriangle(vessel.mesh, p, p, 1.0, &tri, &c));
    EXPECT_LE(c.distance_m, ri + 1e-12);
    EXPECT_GE(c.distance_m, ri * std::cos(kPi / def.segments) - def.step_m * def.step_m / (8 * (def.bend_radius_m - ri)));
    EXPECT_EQ(vessel.regions[tri], static_cast<int>(VesselRegion::kLumen));
  }
}

TEST(VesselScene, EntryAndTargetLieOnCentreline) {
  const VesselSceneDef def;
  const VesselScene vessel = Make(def);
  const VesselSceneData& d = vessel.data;
  EXPECT_EQ(d.entry_m, d.centreline_m.front());
  EXPECT_NEAR(d.length_m, def.entry_length_m + def.bend_radius_m * def.bend_angle_rad + def.exit_length_m, 1e-15);
  // The target at arc length 45 mm lies on the bend (20 .. 59.3 mm): at distance R from the bend's
  // centre (20 mm, 25 mm) and at angle (s - 20 mm) / R.
  const Eigen::Vector3d centre(def.entry_length_m, def.bend_radius_m, 0.0);
  EXPECT_NEAR((d.target_m - centre).norm(), def.bend_radius_m, 1e-12);
  const double phi = (def.target_arc_length_m - def.entry_length_m) / def.bend_radius_m;
  EXPECT_NEAR(d.target_m.x(), def.entry_length_m + def.bend_radius_m * std::sin(phi), 1e-12);
  // Exit: after the 90-degree bend the centreline runs along +y.
  EXPECT_NEAR(d.centreline_m.back().x(), def.entry_length_m + def.bend_radius_m, 1e-12);
}

TEST(VesselScene, GenerationIsDeterministic) {
  const VesselScene a = Make(), b = Make();
  EXPECT_EQ(a.mesh.vertices_m, b.mesh.vertices_m);
  EXPECT_EQ(a.mesh.triangles, b.mesh.triangles);
}

TEST(VesselScene, BadDefinitionRejectedNamingField) {
  VesselSceneDef def;
  def.bend_radius_m = 5e-3;
  VesselScene vessel;
  const core::Status status = MakeVesselScene(def, &vessel);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("bend_radius_m"), std::string::npos);
}

}  // namespace
}  // namespace pliant::assets
