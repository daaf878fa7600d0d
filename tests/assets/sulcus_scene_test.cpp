// The sulcus scene: two closed outward bodies that never touch, a gap of the stated width along
// each site's midline, the probe stopping at the stated depth at each of the six sites.

#include "procedural/sulcus_scene.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <string>
#include <vector>

#include "pliant/core/triangle_bvh.h"
#include "procedural/ring_mesh.h"

namespace pliant::assets {
namespace {

constexpr double kMm = 1e-3;

struct Body {
  const core::TriangleMesh* mesh;
  core::TriangleBvh bvh;
  explicit Body(const core::TriangleMesh& m) : mesh(&m) { bvh.Build(m); }
  // Closest surface point (m).
  Eigen::Vector3d Foot(const Eigen::Vector3d& p) const {
    int tri = -1;
    core::SegmentTriangleClosest c;
    bvh.FindClosestTriangle(*mesh, p, p, 1.0, &tri, &c);
    return c.point_on_triangle_m;
  }
  // Distance (m) to the surface; negative inside (sign from the closest feature's pseudo-normal).
  double SignedDistance(const Eigen::Vector3d& p) const {
    int tri = -1;
    core::SegmentTriangleClosest c;
    if (!bvh.FindClosestTriangle(*mesh, p, p, 1.0, &tri, &c)) return 1.0;
    Eigen::Vector3d n = mesh->face_normals[tri];
    if (c.feature == core::TriangleFeature::kEdge) n = mesh->edge_normals[3 * tri + c.feature_index];
    if (c.feature == core::TriangleFeature::kVertex) n = mesh->vertex_normals[mesh->triangles[tri][c.feature_index]];
    return (p - c.point_on_triangle_m).dot(n) >= 0.0 ? c.distance_m : -c.distance_m;
  }
};

SulcusScene Make(const SulcusSceneDef& def = SulcusSceneDef()) {
  SulcusScene scene;
  const core::Status status = MakeSulcusScene(def, &scene);
  EXPECT_TRUE(status.ok()) << status.message();
  return scene;
}

TEST(SulcusScene, BothBodiesClosedOutward) {
  const SulcusScene scene = Make();
  for (const core::TriangleMesh* mesh : {&scene.tooth, &scene.gingiva}) {
    const MeshTopology topo = ComputeMeshTopology(*mesh);
    EXPECT_TRUE(topo.closed_oriented()) << topo.boundary_edges << " boundary, " << topo.misoriented_edges << " misoriented";
    EXPECT_GT(SignedVolume(*mesh), 0.0);
    EXPECT_GT(mesh->num_triangles(), 3000);
    EXPECT_LT(mesh->num_triangles(), 30000);
  }
  // The gingiva is a ring around the tooth (genus 1): V - E + F = 0.
  const MeshTopology topo = ComputeMeshTopology(scene.gingiva);
  EXPECT_EQ(scene.gingiva.num_vertices() - topo.edges + scene.gingiva.num_triangles(), 0);
}

TEST(SulcusScene, BodiesNeverTouch) {
  const SulcusSceneDef def;
  const SulcusScene scene = Make(def);
  const Body tooth(scene.tooth);
  // Every gingiva vertex is outside the tooth by at least the clearance, less the tooth's chordal
  // sag between its rings (< 1 um at 0.2 mm spacing).
  double nearest = 1.0;
  for (const Eigen::Vector3d& v : scene.gingiva.vertices_m) nearest = std::min(nearest, tooth.SignedDistance(v));
  EXPECT_GE(nearest, def.attachment_clearance_m - 1e-6);
  std::printf("nearest gingiva vertex %.5f mm outside the tooth\n", nearest * 1e3);
}

TEST(SulcusScene, GapHasStatedWidthAlongEverySiteMidline) {
  const SulcusSceneDef def;
  const SulcusScene scene = Make(def);
  const Body tooth(scene.tooth), gingiva(scene.gingiva);
  // Midline points above the floor (the floor starts w / 2 above the bottom) are w / 2 from both
  // surfaces. Tolerance 5 um: the sites sit on ring angles where both surfaces have vertex
  // columns; between rings (0.2 mm) the chords sag by < 1 um; the normal is a finite difference.
  const double w = def.sulcus_width_m;
  for (const ProbingSiteData& site : scene.data.sites) {
    for (const Eigen::Vector3d& p : site.midline_m) {
      if ((p - site.entry_m).dot(site.direction) > site.depth_m - w) continue;
      EXPECT_NEAR(tooth.SignedDistance(p), w / 2, 5e-6);
      EXPECT_NEAR(gingiva.SignedDistance(p), w / 2, 5e-6);
    }
    // The entry is in the gap: outside both bodies.
    EXPECT_GT(tooth.SignedDistance(site.entry_m), 0.0);
    EXPECT_GT(gingiva.SignedDistance(site.entry_m), 0.0);
  }
}

TEST(SulcusScene, ProbeStopsAtStatedDepthAtEachSite) {
  const SulcusSceneDef def;
  const SulcusScene scene = Make(def);
  const Body tooth(scene.tooth), gingiva(scene.gingiva);
  for (int i = 0; i < kProbingSites; ++i) {
    const ProbingSiteData& site = scene.data.sites[i];
    EXPECT_DOUBLE_EQ(site.depth_m, def.sulcus_depth_m[i]);
    // The bottom is where the midline meets the floor: on the gingiva's surface (to 1 um: the
    // floor is straight in the site's section), open gap 50 um above it, gingiva 50 um beyond.
    EXPECT_NEAR(gingiva.SignedDistance(site.bottom_m), 0.0, 1e-6) << ProbingSiteName(static_cast<ProbingSite>(i));
    EXPECT_GT(gingiva.SignedDistance(site.bottom_m - 0.05 * kMm * site.direction), 0.0);
    EXPECT_LT(gingiva.SignedDistance(site.bottom_m + 0.05 * kMm * site.direction), 0.0);
    // Depth along the tooth axis, measured on the tooth: the closest tooth points of entry and
    // bottom (the feet of the normal offsets) are depth apart in z, to the chords' sag (< 1 um).
    EXPECT_NEAR(tooth.Foot(site.entry_m).z() - tooth.Foot(site.bottom_m).z(), site.depth_m, 1e-6);
    EXPECT_LT(site.direction.z(), -0.95);  // down the sulcus.
  }
  // The depths differ between sites (1.5 to 3 mm by default).
  EXPECT_NE(scene.data.sites[0].depth_m, scene.data.sites[2].depth_m);
}

TEST(SulcusScene, SitesAreAroundTheTooth) {
  const SulcusScene scene = Make();
  const auto& s = scene.data.sites;
  // x mesial, y buccal.
  EXPECT_GT(s[0].entry_m.x(), 0);  EXPECT_GT(s[0].entry_m.y(), 0);   // MB
  EXPECT_GT(s[1].entry_m.y(), 0);                                    // B
  EXPECT_LT(s[2].entry_m.x(), 0);  EXPECT_GT(s[2].entry_m.y(), 0);   // DB
  EXPECT_LT(s[3].entry_m.x(), 0);  EXPECT_LT(s[3].entry_m.y(), 0);   // DL
  EXPECT_LT(s[4].entry_m.y(), 0);                                    // L
  EXPECT_GT(s[5].entry_m.x(), 0);  EXPECT_LT(s[5].entry_m.y(), 0);   // ML
  for (const ProbingSiteData& site : s) EXPECT_NEAR(site.entry_m.z(), s[0].entry_m.z(), 5e-6);  // flat margin.
}

TEST(SulcusScene, GenerationIsDeterministic) {
  const SulcusScene a = Make(), b = Make();
  EXPECT_EQ(a.gingiva.vertices_m, b.gingiva.vertices_m);
  EXPECT_EQ(a.gingiva.triangles, b.gingiva.triangles);
  EXPECT_EQ(a.tooth.vertices_m, b.tooth.vertices_m);
}

TEST(SulcusScene, BadDefinitionRejectedNamingField) {
  SulcusSceneDef def;
  def.segments = 60;
  SulcusScene scene;
  core::Status status = MakeSulcusScene(def, &scene);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("segments"), std::string::npos);
  def = SulcusSceneDef();
  def.sulcus_depth_m[3] = 0.0;
  status = MakeSulcusScene(def, &scene);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("sulcus_depth_m[3]"), std::string::npos);
}

}  // namespace
}  // namespace pliant::assets
