// The root-canal tooth: a closed outward solid whose lumen (access funnel + tapered curved canal)
// has the stated radius about the returned centreline, the arc's radius and Schneider angle, the
// working length, and at least 0.45 mm of dentin everywhere.

#include "procedural/canal_tooth.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <string>
#include <cmath>
#include <vector>

#include "pliant/core/triangle_bvh.h"
#include "procedural/ring_mesh.h"
#include "procedural/tooth_shape.h"

namespace pliant::assets {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kMm = 1e-3;

// Distance (m) from p to the mesh (zero-length segment query; the BVH was built from `mesh`).
double DistanceToMesh(const core::TriangleMesh& mesh, const core::TriangleBvh& bvh, const Eigen::Vector3d& p) {
  int tri = -1;
  core::SegmentTriangleClosest closest;
  if (!bvh.FindClosestTriangle(mesh, p, p, 1.0, &tri, &closest)) return 1.0;
  return closest.distance_m;
}

// The triangles of `mesh` with region `region`, as their own mesh.
core::TriangleMesh SubMesh(const CanalTooth& tooth, ToothRegion region) {
  std::vector<Eigen::Vector3i> tris;
  for (int t = 0; t < tooth.mesh.num_triangles(); ++t) {
    if (tooth.regions[t] == static_cast<int>(region)) tris.push_back(tooth.mesh.triangles[t]);
  }
  core::TriangleMesh sub;
  EXPECT_TRUE(core::MakeTriangleMesh(tooth.mesh.vertices_m, tris, &sub).ok());
  return sub;
}

CanalTooth Make(const CanalToothDef& def = CanalToothDef()) {
  CanalTooth tooth;
  const core::Status status = MakeCanalTooth(def, &tooth);
  EXPECT_TRUE(status.ok()) << status.message();
  return tooth;
}

TEST(CanalTooth, MeshIsClosedOutwardAndLabelled) {
  const CanalTooth tooth = Make();
  const MeshTopology topo = ComputeMeshTopology(tooth.mesh);
  EXPECT_TRUE(topo.closed_oriented()) << topo.boundary_edges << " boundary, " << topo.nonmanifold_edges
                                      << " non-manifold, " << topo.misoriented_edges << " misoriented";
  EXPECT_GT(SignedVolume(tooth.mesh), 0.0);
  ASSERT_EQ(tooth.regions.size(), tooth.mesh.triangles.size());
  // Default resolution: a few thousand to ~30k triangles.
  EXPECT_GT(tooth.mesh.num_triangles(), 3000);
  EXPECT_LT(tooth.mesh.num_triangles(), 30000);
  // Tooth length: the apex is 21 mm from the occlusal reference along the centreline, so the
  // tooth's extent is at most 21 mm and (30 deg arc) at least 20 mm in z.
  EXPECT_LT(-tooth.data.apex_m.z(), 21 * kMm);
  EXPECT_GT(-tooth.data.apex_m.z(), 20 * kMm);
}

TEST(CanalTooth, LumenVolumeMatchesTaperedTubeClosedForm) {
  const CanalToothDef def;
  const CanalTooth tooth = Make(def);
  // The outer part closes with the access disc, which lies in z = 0 through the origin and adds
  // nothing to the divergence sum; so the lumen's volume is outer minus solid.
  const double outer = SignedVolume(SubMesh(tooth, ToothRegion::kOuter));
  const double lumen = outer - SignedVolume(tooth.mesh);
  // Closed form: integral of pi r(u)^2 along the centreline (Pappus-Guldin for a planar sweep) as
  // two frusta (funnel, canal) plus a hemisphere, with the inscribed-polygon area factor
  // k = (N / 2 pi) sin(2 pi / N). Frusta of similar polygons are exact; what is left is the
  // hemisphere's tessellation (< its volume) and the arc's chords (relative Dphi^2 / 6, Dphi =
  // step / R, on the arc's share): the tolerance is their sum.
  auto frustum = [](double h, double r1, double r2) { return kPi * h * (r1 * r1 + r1 * r2 + r2 * r2) / 3.0; };
  const double rt = def.apical_radius_m;
  const double canal_length = ToothShape::kLength - def.apical_stop_m - rt - def.orifice_depth_m;
  const double hemisphere = 2.0 / 3.0 * kPi * rt * rt * rt;
  const double smooth = frustum(def.orifice_depth_m, def.access_radius_m, def.orifice_radius_m) +
                        frustum(canal_length, def.orifice_radius_m, rt) + hemisphere;
  const double k = def.segments / (2 * kPi) * std::sin(2 * kPi / def.segments);
  const double dphi = def.axial_step_m / def.arc_radius_m;
  const double tolerance = hemisphere + smooth * dphi * dphi / 6.0;
  EXPECT_NEAR(lumen, k * (smooth - hemisphere) + k * hemisphere, tolerance);
  EXPECT_GT(lumen, 0.0);
}

TEST(CanalTooth, CentrelineLiesInsideCanalAtLocalRadius) {
  const CanalToothDef def;
  const CanalTooth tooth = Make(def);
  core::TriangleBvh bvh;
  bvh.Build(tooth.mesh);
  const CanalToothData& d = tooth.data;
  const double cap_u = d.working_length_m - def.apical_radius_m;
  // Lower bound: the inscribed polygon (cos(pi/N)) and the wall's slope (cos of the funnel's half
  // angle, the steeper taper) bring the wall closer than r, and on the arc the chord between two
  // rings sags towards the centreline by at most step^2 / (8 R); upper bound: nothing beyond r.
  const double funnel_slope = (def.access_radius_m - def.orifice_radius_m) / def.orifice_depth_m;
  const double factor = std::cos(kPi / def.segments) / std::sqrt(1 + funnel_slope * funnel_slope);
  int checked = 0;
  for (size_t i = 0; i < d.centreline_m.size(); ++i) {
    const double u = d.arc_length_m[i];
    const double dist = DistanceToMesh(tooth.mesh, bvh, d.centreline_m[i]);
    EXPECT_LE(dist, d.radius_m[i] + 1e-12) << "u = " << u;
    if (u >= cap_u) continue;  // the rounded end: its latitude rings' chords sit closer than r.
    const double sag = def.axial_step_m * def.axial_step_m / (8 * def.arc_radius_m);
    EXPECT_GE(dist, d.radius_m[i] * factor - sag) << "u = " << u;
    ++checked;
  }
  EXPECT_GT(checked, 90);
  // The canal's own radii.
  EXPECT_DOUBLE_EQ(d.orifice_radius_m, 0.4 * kMm);
  EXPECT_DOUBLE_EQ(d.apical_radius_m, 0.15 * kMm);
}

TEST(CanalTooth, ArcRadiusAndSchneiderAngleMatchDefinition) {
  const CanalToothDef def;
  const CanalTooth tooth = Make(def);
  const CanalToothData& d = tooth.data;
  // Every three centreline points on the arc lie on a circle of the arc's radius (circumradius
  // abc / 4 area): exact up to rounding (1e-6 relative allows the cancellation of short chords).
  const Eigen::Vector3d start = d.curve_start_m;
  const double arc_start_u = ToothShape::kLength - ToothShape::kApexCap - def.arc_radius_m * def.arc_angle_rad;
  int triples = 0;
  for (size_t i = 0; i + 2 < d.centreline_m.size(); ++i) {
    if (d.arc_length_m[i] < arc_start_u - 1e-12 || d.arc_length_m[i + 2] > ToothShape::kLength - ToothShape::kApexCap + 1e-12) continue;
    const Eigen::Vector3d a = d.centreline_m[i], b = d.centreline_m[i + 1], c = d.centreline_m[i + 2];
    const double radius = (a - b).norm() * (b - c).norm() * (c - a).norm() / (2.0 * (b - a).cross(c - a).norm());
    EXPECT_NEAR(radius, def.arc_radius_m, 1e-6 * def.arc_radius_m);
    ++triples;
  }
  EXPECT_GE(triples, 10);
  EXPECT_NEAR(start.z(), -arc_start_u, 1e-15);
  // Schneider angle: departure -> apex over an arc (R, alpha) and a straight tail of kApexCap.
  const double r = def.arc_radius_m, alpha = def.arc_angle_rad, tail = ToothShape::kApexCap;
  const double expected = std::atan2(r * (1 - std::cos(alpha)) + tail * std::sin(alpha), r * std::sin(alpha) + tail * std::cos(alpha));
  EXPECT_NEAR(d.schneider_angle_rad, expected, 1e-12);
  EXPECT_GT(d.schneider_angle_rad, 15.0 * kPi / 180);
}

TEST(CanalTooth, WorkingLengthIsCentrelineLengthToCanalEnd) {
  const CanalToothDef def;
  const CanalTooth tooth = Make(def);
  const CanalToothData& d = tooth.data;
  EXPECT_NEAR(d.working_length_m, ToothShape::kLength - def.apical_stop_m, 1e-15);
  // The polyline's chords are shorter than the arc by R (2 sin(Dphi/2) - Dphi) per chord, at most
  // R alpha Dphi^2 / 24 in all; elsewhere the centreline is straight.
  double length = 0.0;
  for (size_t i = 1; i < d.centreline_m.size(); ++i) length += (d.centreline_m[i] - d.centreline_m[i - 1]).norm();
  const double dphi = def.axial_step_m / def.arc_radius_m;
  EXPECT_LE(length, d.working_length_m + 1e-12);
  EXPECT_GE(length, d.working_length_m - def.arc_radius_m * def.arc_angle_rad * dphi * dphi / 24 - 1e-12);
  EXPECT_EQ(d.centreline_m.back(), d.terminus_m);
  EXPECT_NEAR((d.apex_m - d.terminus_m).norm(), def.apical_stop_m, 1e-12);
}

TEST(CanalTooth, DentinIsNowhereThinnerThanBound) {
  const CanalTooth tooth = Make();
  const core::TriangleMesh outer = SubMesh(tooth, ToothRegion::kOuter);
  core::TriangleBvh bvh;
  bvh.Build(outer);
  // Every vertex of the lumen (access + canal) is >= 0.45 mm from the outer surface: the design
  // leaves 0.5 mm between the canal's end and the apex and >= 0.65 mm around the root; 0.45 mm
  // allows the chordal sag of the outer surface (< 0.01 mm).
  double thinnest = 1.0;
  for (int t = 0; t < tooth.mesh.num_triangles(); ++t) {
    if (tooth.regions[t] == static_cast<int>(ToothRegion::kOuter)) continue;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d& p = tooth.mesh.vertices_m[tooth.mesh.triangles[t][k]];
      if (p.z() > -1 * kMm) continue;  // the access opening's rim meets the occlusal surface.
      thinnest = std::min(thinnest, DistanceToMesh(outer, bvh, p));
    }
  }
  EXPECT_GE(thinnest, 0.45 * kMm);
  RecordProperty("thinnest_dentin_mm", std::to_string(thinnest * 1e3));
  std::printf("thinnest dentin %.4f mm\n", thinnest * 1e3);
}

TEST(CanalTooth, GenerationIsDeterministic) {
  const CanalTooth a = Make(), b = Make();
  ASSERT_EQ(a.mesh.vertices_m.size(), b.mesh.vertices_m.size());
  ASSERT_EQ(a.mesh.triangles, b.mesh.triangles);
  for (size_t i = 0; i < a.mesh.vertices_m.size(); ++i) ASSERT_EQ(a.mesh.vertices_m[i], b.mesh.vertices_m[i]);
  EXPECT_EQ(a.regions, b.regions);
  EXPECT_EQ(a.data.centreline_m, b.data.centreline_m);
}

TEST(CanalTooth, BadDefinitionRejectedNamingField) {
  CanalToothDef def;
  def.segments = 3;
  CanalTooth tooth;
  core::Status status = MakeCanalTooth(def, &tooth);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("segments"), std::string::npos);
  def = CanalToothDef();
  def.orifice_radius_m = 1.9e-3;
  def.access_radius_m = 1.95e-3;
  def.orifice_depth_m = 11.9e-3;
  status = MakeCanalTooth(def, &tooth);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("dentin"), std::string::npos) << status.message();
}

}  // namespace
}  // namespace pliant::assets
