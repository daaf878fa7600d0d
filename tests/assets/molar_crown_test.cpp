// The molar crown with a Class I cavity: closed and outward both ways it is cut (direct ring
// stack and CGAL boolean), regions where they should be, depth below the fossa, the removed
// volume against a quadrature of the smooth shape, and crown dimensions.

#include "procedural/molar_crown.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <cmath>
#include <vector>

#include "procedural/ring_mesh.h"

namespace pliant::assets {
namespace {

constexpr double kMm = 1e-3;

MolarCrown Make(CavityMethod method) {
  MolarCrownDef def;
  def.method = method;
  MolarCrown crown;
  const core::Status status = MakeMolarCrown(def, &crown);
  EXPECT_TRUE(status.ok()) << status.message();
  return crown;
}

void ExpectClosedOutward(const core::TriangleMesh& mesh) {
  const MeshTopology topo = ComputeMeshTopology(mesh);
  EXPECT_TRUE(topo.closed_oriented()) << topo.boundary_edges << " boundary, " << topo.nonmanifold_edges
                                      << " non-manifold, " << topo.misoriented_edges << " misoriented";
  EXPECT_GT(SignedVolume(mesh), 0.0);
}

// Regions: floor triangles flat at the floor facing up; wall triangles facing the cavity's axis
// and (diverging walls) slightly up, no steeper than the taper allows.
void ExpectRegionsWhereTheyBelong(const MolarCrown& crown, const MolarCrownDef& def) {
  ASSERT_EQ(crown.regions.size(), crown.mesh.triangles.size());
  int floor = 0, wall = 0;
  for (int t = 0; t < crown.mesh.num_triangles(); ++t) {
    const Eigen::Vector3i& tri = crown.mesh.triangles[t];
    const Eigen::Vector3d c = (crown.mesh.vertices_m[tri[0]] + crown.mesh.vertices_m[tri[1]] + crown.mesh.vertices_m[tri[2]]) / 3.0;
    const Eigen::Vector3d& nrm = crown.mesh.face_normals[t];
    if (crown.regions[t] == static_cast<int>(CavityRegion::kFloor)) {
      ++floor;
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(crown.mesh.vertices_m[tri[k]].z(), crown.data.floor_z_m, 1e-12);
      EXPECT_GT(nrm.z(), 1.0 - 1e-9);
    } else if (crown.regions[t] == static_cast<int>(CavityRegion::kWall)) {
      ++wall;
      EXPECT_LT(nrm.head<2>().dot(c.head<2>()), 0.0);  // faces the cavity's axis.
      // A radial offset tan(taper) dz of a superellipse tilts the normal by at most the taper;
      // chords across the rounded corners add < 1e-3.
      EXPECT_GE(nrm.z(), -1e-3);
      EXPECT_LE(nrm.z(), std::sin(def.wall_taper_rad) + 1e-3);
      EXPECT_GE(c.z(), crown.data.floor_z_m - 1e-12);
    }
  }
  EXPECT_GT(floor, 50);
  EXPECT_GT(wall, 200);
}

TEST(MolarCrown, DirectCavityIsClosedOutwardAndLabelled) {
  const MolarCrown crown = Make(CavityMethod::kDirect);
  ExpectClosedOutward(crown.mesh);
  ExpectClosedOutward(crown.intact);
  ExpectClosedOutward(crown.cavity_tool);
  ExpectRegionsWhereTheyBelong(crown, MolarCrownDef());
  EXPECT_GT(crown.mesh.num_triangles(), 3000);
  EXPECT_LT(crown.mesh.num_triangles(), 30000);
}

TEST(MolarCrown, CrownHasMolarDimensions) {
  const MolarCrown crown = Make(CavityMethod::kDirect);
  Eigen::Vector3d lo = crown.intact.vertices_m[0], hi = lo;
  for (const Eigen::Vector3d& v : crown.intact.vertices_m) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  // 10 x 11 mm at the height of contour, ~7 mm tall: within 0.2 mm (the polygon is inscribed).
  EXPECT_NEAR(hi.x() - lo.x(), 10 * kMm, 0.2 * kMm);
  EXPECT_NEAR(hi.y() - lo.y(), 11 * kMm, 0.2 * kMm);
  EXPECT_NEAR(hi.z() - lo.z(), 7 * kMm, 0.3 * kMm);
  EXPECT_NEAR(crown.data.crown_height_m, hi.z(), 0.05 * kMm);  // mesh vertices sample the tips.
  ASSERT_EQ(crown.data.cusp_tips_m.size(), 4u);
  for (const Eigen::Vector3d& tip : crown.data.cusp_tips_m) EXPECT_GT(tip.z(), crown.data.fossa_z_m + 1 * kMm);
}

TEST(MolarCrown, FloorIsCavityDepthBelowFossa) {
  const MolarCrownDef def;
  const MolarCrown crown = Make(CavityMethod::kDirect);
  // The intact crown's top pole sits on the fossa; the prepared crown's lowest cavity vertex on
  // the floor.
  double fossa = -1.0, floor = 1.0;
  for (const Eigen::Vector3d& v : crown.intact.vertices_m) {
    if (v.head<2>().norm() == 0.0) fossa = std::max(fossa, v.z());
  }
  for (int t = 0; t < crown.mesh.num_triangles(); ++t) {
    if (crown.regions[t] == static_cast<int>(CavityRegion::kOuter)) continue;
    for (int k = 0; k < 3; ++k) floor = std::min(floor, crown.mesh.vertices_m[crown.mesh.triangles[t][k]].z());
  }
  EXPECT_NEAR(fossa - floor, def.cavity_depth_m, 1e-12);
  EXPECT_NEAR(crown.data.floor_depth_m, def.cavity_depth_m, 1e-15);
  // The floor outline is the 4 x 3 mm rounded rectangle.
  double max_x = 0, max_y = 0;
  for (const Eigen::Vector3d& p : crown.data.floor_outline_m) {
    max_x = std::max(max_x, std::abs(p.x()));
    max_y = std::max(max_y, std::abs(p.y()));
  }
  EXPECT_NEAR(2 * max_x, def.cavity_length_m, 1e-12);
  EXPECT_NEAR(2 * max_y, def.cavity_width_m, 1e-12);
}

TEST(MolarCrown, RemovedVolumeMatchesQuadratureOfSmoothShape) {
  const MolarCrownDef def;
  const MolarCrown crown = Make(CavityMethod::kDirect);
  const double removed = SignedVolume(crown.intact) - SignedVolume(crown.mesh);
  // Tolerance: the inscribed polygons' deficit 1 - (N / 2 pi) sin(2 pi / N) = 7e-4 (N = 96) on the
  // cavity's cross-sections, plus the occlusal height field's linear interpolation, |h''| step^2 / 8
  // <= 1.1 / mm x (0.15 mm)^2 / 8 = 3 um over the ~9 mm^2 opening (0.2% of ~13 mm^3): 0.5% in all.
  EXPECT_NEAR(removed, crown.data.cavity_volume_m3, 5e-3 * crown.data.cavity_volume_m3);
  RecordProperty("removed_mm3", std::to_string(removed * 1e9));
  std::printf("removed %.5f mm^3, quadrature %.5f mm^3\n", removed * 1e9, crown.data.cavity_volume_m3 * 1e9);
  // 4 x 3 mm rectangle (rounded, p = 4: area 0.927 x 12 mm^2) x >= 2 mm deep: > 20 mm^3.
  EXPECT_GT(removed, 20e-9);
}

TEST(MolarCrown, BooleanCavityMatchesDirectCavity) {
  const MolarCrownDef def;
  const MolarCrown direct = Make(CavityMethod::kDirect);
  const MolarCrown boolean = Make(CavityMethod::kBoolean);
  ExpectClosedOutward(boolean.mesh);
  ExpectRegionsWhereTheyBelong(boolean, def);
  // Same solid, different tessellation: the tool's walls are straight between its rings, the
  // direct walls between theirs, both on the same ruled surface; the table's triangles differ only
  // inside the opening. Bound: the direct build's own tolerance (0.5% of the cavity volume).
  EXPECT_NEAR(SignedVolume(boolean.mesh), SignedVolume(direct.mesh), 5e-3 * direct.data.cavity_volume_m3);
}

TEST(MolarCrown, GenerationIsDeterministic) {
  for (CavityMethod method : {CavityMethod::kDirect, CavityMethod::kBoolean}) {
    const MolarCrown a = Make(method), b = Make(method);
    ASSERT_EQ(a.mesh.triangles, b.mesh.triangles);
    ASSERT_EQ(a.mesh.vertices_m, b.mesh.vertices_m);
    EXPECT_EQ(a.regions, b.regions);
  }
}

TEST(MolarCrown, BadDefinitionRejectedNamingField) {
  MolarCrownDef def;
  def.cavity_depth_m = 9e-3;
  MolarCrown crown;
  const core::Status status = MakeMolarCrown(def, &crown);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("cavity_depth_m"), std::string::npos);
}

}  // namespace
}  // namespace pliant::assets
