#include "procedural/molar_gingiva.h"

#include <cmath>
#include <string>

#include "procedural/molar_crown.h"
#include "procedural/ring_mesh.h"

namespace pliant::assets {

using core::Status;

Status MakeMolarGingiva(const MolarGingivaDef& def, MolarGingiva* out) {
  auto fail = [](const std::string& field, const std::string& rule) {
    return Status::Error("molar gingiva: \"" + field + "\" " + rule);
  };
  if (!(def.gap_m >= 0.02 * kMm && def.gap_m <= 1 * kMm)) return fail("gap_m", "must be in [0.02, 1] mm");
  if (!(def.crest_height_m >= 0.2 * kMm && def.crest_height_m <= 2 * kMm)) return fail("crest_height_m", "must be in [0.2, 2] mm");
  if (!(def.depth_m >= 0.5 * kMm && def.depth_m <= 10 * kMm)) return fail("depth_m", "must be in [0.5, 10] mm");
  if (!(def.width_m >= 1 * kMm && def.width_m <= 10 * kMm)) return fail("width_m", "must be in [1, 10] mm");
  if (!(def.outer_height_m >= -def.depth_m && def.outer_height_m < def.crest_height_m)) {
    return fail("outer_height_m", "must be in [-depth_m, crest_height_m)");
  }
  if (!(def.segments >= 16)) return fail("segments", "must be >= 16 (got " + std::to_string(def.segments) + ")");
  if (!(def.step_m >= 0.02 * kMm && def.step_m <= 1 * kMm)) return fail("step_m", "must be in [0.02, 1] mm");

  const int n = def.segments;
  const double z_base = -def.depth_m, z_crest = def.crest_height_m, z_outer = def.outer_height_m;
  const int crown_steps = Steps(z_crest, def.step_m);
  const int below_steps = Steps(def.depth_m, def.step_m);
  const int base_steps = Steps(def.width_m, def.step_m);
  const int side_steps = Steps(z_outer - z_base, def.step_m);
  // Profile label of the segment ending at each point (the band joining ring k-1 to ring k).
  // The oral surface's step count is the same for every profile (rings need equal sizes): its
  // length is at most the base width plus the crest's height over the outer side.
  const int oral_steps = Steps(def.width_m + z_crest - z_outer, def.step_m);
  std::vector<std::vector<Eigen::Vector3d>> profiles(n);
  std::vector<int> labels;
  MolarGingiva result;
  for (int j = 0; j < n; ++j) {
    const double t = 2.0 * kPi * j / n;
    const Eigen::Vector3d radial(std::cos(t), std::sin(t), 0.0);
    // Crown side height at s = 1 (the rim) fixes s for a height z: z = s z_rim.
    const double z_rim = MolarCrownSidePoint(t, 1.0).z();
    std::vector<Eigen::Vector3d>& p = profiles[j];
    const bool first = j == 0;
    auto push = [&](const Eigen::Vector3d& point, GingivaRegion region) {
      p.push_back(point);
      if (first) labels.push_back(static_cast<int>(region));
    };
    // Sulcular wall: the crown's side plus the gap from the crest down to the cervix, then straight down.
    for (int k = 0; k <= crown_steps; ++k) {
      const double z = z_crest * (1.0 - static_cast<double>(k) / crown_steps);
      push(MolarCrownSidePoint(t, z / z_rim) + def.gap_m * radial, GingivaRegion::kSulcular);
    }
    const Eigen::Vector3d cervix = p.back();
    for (int k = 1; k <= below_steps; ++k) {
      push(cervix + Eigen::Vector3d(0, 0, z_base * k / below_steps), GingivaRegion::kSulcular);
    }
    // Base outwards, outer side up, oral surface back to the crest (the crest itself is point 0).
    const Eigen::Vector3d inner_base = p.back();
    for (int k = 1; k <= base_steps; ++k) push(inner_base + def.width_m * radial * k / base_steps, GingivaRegion::kBase);
    const Eigen::Vector3d outer_base = p.back();
    for (int k = 1; k <= side_steps; ++k) {
      push(outer_base + Eigen::Vector3d(0, 0, (z_outer - z_base) * k / side_steps), GingivaRegion::kOral);
    }
    const Eigen::Vector3d outer_top = p.back();
    const Eigen::Vector3d crest = p.front();
    for (int k = 1; k < oral_steps; ++k) {
      push(outer_top + (crest - outer_top) * (static_cast<double>(k) / oral_steps), GingivaRegion::kOral);
    }
    if (first) labels.push_back(static_cast<int>(GingivaRegion::kOral));  // last point back to the crest.
    result.data.crest_m.push_back(crest);
    result.data.outer_top_m.push_back(outer_top);
  }
  // Stack profile point k of every angle into ring k; ring k joins ring k-1 with the label of the
  // profile segment ending at point k; the cycle closes with the segment back to the crest.
  RingMeshBuilder builder(n);
  const int profile_size = static_cast<int>(profiles[0].size());
  std::vector<Eigen::Vector3d> ring(n);
  for (int k = 0; k < profile_size; ++k) {
    for (int j = 0; j < n; ++j) ring[j] = profiles[j][k];
    builder.AddRing(ring, labels[k]);
  }
  builder.CloseCycle(labels[profile_size]);
  const Status status = builder.Build(&result.mesh, &result.regions);
  if (!status.ok()) return Status::Error("molar gingiva: " + status.message());
  result.data.gap_m = def.gap_m;
  result.data.crest_z_m = z_crest;
  result.data.base_z_m = z_base;
  result.data.outer_z_m = z_outer;
  *out = std::move(result);
  return Status::Ok();
}

}  // namespace pliant::assets
