#include "procedural/sulcus_scene.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "procedural/ring_mesh.h"
#include "procedural/tooth_shape.h"

namespace pliant::assets {

using core::Status;

namespace {

// Section angles of the sites (MB, B, DB, DL, L, ML), multiples of 45 degrees.
constexpr std::array<int, kProbingSites> kSiteEighths = {1, 2, 3, 5, 6, 7};

// Sulcus depth at section angle t: cosine blend between consecutive sites (flat at each site).
double DepthAt(const std::array<double, kProbingSites>& depth, double t) {
  const double eighth = kPi / 4;
  double tt = std::fmod(t, 2 * kPi);
  if (tt < 0) tt += 2 * kPi;
  for (int i = 0; i < kProbingSites; ++i) {
    const int next = (i + 1) % kProbingSites;
    const double a = kSiteEighths[i] * eighth;
    double b = kSiteEighths[next] * eighth;
    if (b <= a) b += 2 * kPi;
    double x = tt;
    if (x < a) x += 2 * kPi;
    if (x >= a && x <= b) {
      const double s = (x - a) / (b - a);
      return depth[i] + (depth[next] - depth[i]) * 0.5 * (1 - std::cos(kPi * s));
    }
  }
  return depth[0];
}

}  // namespace

const char* ProbingSiteName(ProbingSite site) {
  switch (site) {
    case ProbingSite::kMesioBuccal: return "MB";
    case ProbingSite::kBuccal: return "B";
    case ProbingSite::kDistoBuccal: return "DB";
    case ProbingSite::kDistoLingual: return "DL";
    case ProbingSite::kLingual: return "L";
    case ProbingSite::kMesioLingual: return "ML";
  }
  return "?";
}

Status MakeSulcusScene(const SulcusSceneDef& def, SulcusScene* out) {
  auto fail = [](const std::string& field, const std::string& rule) {
    return Status::Error("sulcus scene: \"" + field + "\" " + rule);
  };
  if (!(def.sulcus_width_m >= 0.05 * kMm && def.sulcus_width_m <= 1 * kMm)) return fail("sulcus_width_m", "must be in [0.05, 1] mm");
  if (!(def.margin_depth_m >= 4 * kMm && def.margin_depth_m <= 9 * kMm)) return fail("margin_depth_m", "must be in [4, 9] mm");
  double max_depth = 0.0;
  for (int i = 0; i < kProbingSites; ++i) {
    if (!(def.sulcus_depth_m[i] >= 0.5 * kMm && def.sulcus_depth_m[i] <= 5 * kMm)) {
      return fail("sulcus_depth_m[" + std::to_string(i) + "]", "must be in [0.5, 5] mm");
    }
    max_depth = std::max(max_depth, def.sulcus_depth_m[i]);
  }
  if (!(def.attachment_clearance_m > 0.0 && def.attachment_clearance_m < def.sulcus_width_m)) {
    return fail("attachment_clearance_m", "must be in (0, sulcus_width_m)");
  }
  if (!(def.block_height_m > max_depth + 1 * kMm && def.margin_depth_m + def.block_height_m < 18 * kMm)) {
    return fail("block_height_m", "must exceed the deepest sulcus by 1 mm and end 18 mm from the occlusal reference");
  }
  if (!(def.segments >= 32 && def.segments % 8 == 0)) return fail("segments", "must be a multiple of 8, >= 32 (got " + std::to_string(def.segments) + ")");
  if (!(def.step_m >= 0.02 * kMm && def.step_m <= 1 * kMm)) return fail("step_m", "must be in [0.02, 1] mm");

  const ToothShape shape(ToothCurveDef{6e-3, 0.0});
  const int n = def.segments;
  std::vector<double> angle(n);
  for (int j = 0; j < n; ++j) angle[j] = 2.0 * kPi * j / n;
  std::vector<Eigen::Vector3d> ring(n);
  SulcusScene result;

  // Tooth: apex pole, apical cap, side surface, occlusal dome, top pole.
  {
    RingMeshBuilder builder(n);
    builder.StartPole(shape.ApexCap(0.0, kPi / 2));
    const int cap_rings = 6;
    for (int k = 1; k <= cap_rings; ++k) {
      const double phi = kPi / 2 * (1.0 - static_cast<double>(k) / cap_rings);
      for (int j = 0; j < n; ++j) ring[j] = shape.ApexCap(angle[j], phi);
      builder.AddRing(ring, 0);
    }
    const double top = ToothShape::kRimU, bottom = ToothShape::kLength - ToothShape::kApexCap;
    const int side_steps = Steps(bottom - top, def.step_m);
    for (int k = 1; k <= side_steps; ++k) {
      const double u = bottom - (bottom - top) * k / side_steps;
      for (int j = 0; j < n; ++j) ring[j] = shape.Surface(angle[j], u);
      builder.AddRing(ring, 0);
    }
    const int dome_steps = Steps(3.5e-3, def.step_m);
    for (int k = 1; k < dome_steps; ++k) {
      const double s = 1.0 - static_cast<double>(k) / dome_steps;
      for (int j = 0; j < n; ++j) ring[j] = shape.Occlusal(angle[j], s, 0.0);
      builder.AddRing(ring, 0);
    }
    builder.EndPole(shape.Occlusal(0.0, 0.0, 0.0), 0);
    const Status status = builder.Build(&result.tooth, nullptr);
    if (!status.ok()) return Status::Error("sulcus scene (tooth): " + status.message());
  }

  // Gingiva: one closed profile per section angle, stacked around the tooth and closed.
  const double w = def.sulcus_width_m, eps = def.attachment_clearance_m;
  const double u_margin = def.margin_depth_m, u_base = def.margin_depth_m + def.block_height_m;
  auto offset = [&](double t, double u, double g) -> Eigen::Vector3d {
    return shape.Surface(t, u) + g * shape.SurfaceNormal(t, u);
  };
  const int wall_points = Steps(max_depth, def.step_m) + 1;
  const int attached_points = Steps(def.block_height_m - 0.5 * kMm, def.step_m);
  const int base_points = Steps(3 * kMm, 2 * def.step_m);
  const int side_points = Steps(def.block_height_m - 1.5 * kMm, 2 * def.step_m);
  const int top_points = Steps(3 * kMm, def.step_m);
  auto outline = [](double polar) { return std::pow(std::pow(std::abs(std::cos(polar) / 6.0e-3), 4) + std::pow(std::abs(std::sin(polar) / 6.5e-3), 4), -0.25); };
  std::vector<std::vector<Eigen::Vector3d>> profiles(n);
  for (int j = 0; j < n; ++j) {
    const double t = angle[j];
    const double d = DepthAt(def.sulcus_depth_m, t);
    std::vector<Eigen::Vector3d>& p = profiles[j];
    // Sulcus wall from the crest to the top of the floor; the 45-degree floor meets the gap's
    // midline at u_margin + d.
    const double u_a = u_margin + d - w / 2, u_b = u_a + (w - eps);
    for (int k = 0; k < wall_points; ++k) p.push_back(offset(t, u_margin + (u_a - u_margin) * k / (wall_points - 1), w));
    for (int k = 1; k <= 3; ++k) {
      const double f = k / 3.0;
      p.push_back(offset(t, u_a + f * (u_b - u_a), w + f * (eps - w)));
    }
    // Attached wall at the clearance down to the base.
    for (int k = 1; k <= attached_points; ++k) p.push_back(offset(t, u_b + (u_base - u_b) * k / attached_points, eps));
    // Base outwards to the block's outline (a superellipse 12 x 13 mm), side up, surface back in.
    const Eigen::Vector3d inner = p.back();
    const double polar = std::atan2(inner.y(), inner.x());
    const Eigen::Vector3d dir(std::cos(polar), std::sin(polar), 0.0);
    const Eigen::Vector3d outer_base = Eigen::Vector3d(0, 0, inner.z()) + outline(polar) * dir;
    for (int k = 1; k <= base_points; ++k) p.push_back(inner + (outer_base - inner) * k / base_points);
    const Eigen::Vector3d crest = p.front();
    const double top_z = crest.z() - 1.5 * kMm;
    for (int k = 1; k <= side_points; ++k) p.push_back(outer_base + Eigen::Vector3d(0, 0, (top_z - outer_base.z()) * k / side_points));
    const Eigen::Vector3d outer_top = p.back();
    for (int k = 1; k < top_points; ++k) p.push_back(outer_top + (crest - outer_top) * (static_cast<double>(k) / top_points));
  }
  {
    RingMeshBuilder builder(n);
    const int profile_size = static_cast<int>(profiles[0].size());
    for (int k = 0; k < profile_size; ++k) {
      for (int j = 0; j < n; ++j) ring[j] = profiles[j][k];
      builder.AddRing(ring, 0);
    }
    builder.CloseCycle(0);
    const Status status = builder.Build(&result.gingiva, nullptr);
    if (!status.ok()) return Status::Error("sulcus scene (gingiva): " + status.message());
  }

  // Data: the sites.
  SulcusSceneData& data = result.data;
  data.sulcus_width_m = w;
  data.attachment_clearance_m = eps;
  data.margin_depth_m = u_margin;
  for (int i = 0; i < kProbingSites; ++i) {
    ProbingSiteData& site = data.sites[i];
    const double t = kSiteEighths[i] * kPi / 4;
    const double d = def.sulcus_depth_m[i];
    site.section_angle_rad = t;
    site.depth_m = d;
    site.entry_m = offset(t, u_margin, w / 2);
    site.bottom_m = offset(t, u_margin + d, w / 2);
    site.direction = (site.bottom_m - site.entry_m).normalized();
    const int steps = Steps(d, def.step_m);
    for (int k = 0; k <= steps; ++k) site.midline_m.push_back(offset(t, u_margin + d * k / steps, w / 2));
  }
  *out = std::move(result);
  return Status::Ok();
}

}  // namespace pliant::assets
