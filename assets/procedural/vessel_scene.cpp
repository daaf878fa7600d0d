#include "procedural/vessel_scene.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "procedural/ring_mesh.h"

namespace pliant::assets {

using core::Status;

namespace {


struct Centreline {
  double l1, radius, angle, l3;
  double length() const { return l1 + radius * angle + l3; }
  Eigen::Vector3d Tangent(double s) const {
    const double phi = std::clamp((s - l1) / radius, 0.0, angle);
    return Eigen::Vector3d(std::cos(phi), std::sin(phi), 0.0);
  }
  Eigen::Vector3d Point(double s) const {
    if (s <= l1) return Eigen::Vector3d(s, 0, 0);
    const double phi = std::min((s - l1) / radius, angle);
    // Centre of the bend at (l1, R, 0).
    Eigen::Vector3d p(l1 + radius * std::sin(phi), radius - radius * std::cos(phi), 0.0);
    if (s > l1 + radius * angle) p += (s - l1 - radius * angle) * Tangent(s);
    return p;
  }
};

}  // namespace

Status MakeVesselScene(const VesselSceneDef& def, VesselScene* out) {
  auto fail = [](const std::string& field, const std::string& rule) {
    return Status::Error("vessel scene: \"" + field + "\" " + rule);
  };
  if (!(def.inner_radius_m >= 0.5 * kMm && def.inner_radius_m <= 10 * kMm)) return fail("inner_radius_m", "must be in [0.5, 10] mm");
  if (!(def.wall_thickness_m >= 0.1 * kMm && def.wall_thickness_m <= 5 * kMm)) return fail("wall_thickness_m", "must be in [0.1, 5] mm");
  const double outer = def.inner_radius_m + def.wall_thickness_m;
  if (!(def.entry_length_m >= 0.0 && def.entry_length_m < 1.0)) return fail("entry_length_m", "must be in [0, 1) m");
  if (!(def.exit_length_m >= 0.0 && def.exit_length_m < 1.0)) return fail("exit_length_m", "must be in [0, 1) m");
  if (!(def.bend_radius_m > 2 * outer && def.bend_radius_m < 1.0)) return fail("bend_radius_m", "must be > 2 x (inner_radius_m + wall_thickness_m) and < 1 m");
  if (!(def.bend_angle_rad >= 0.0 && def.bend_angle_rad <= kPi)) return fail("bend_angle_rad", "must be in [0, pi]");
  if (!(def.segments >= 8)) return fail("segments", "must be >= 8 (got " + std::to_string(def.segments) + ")");
  if (!(def.step_m >= 0.05 * kMm && def.step_m <= 5 * kMm)) return fail("step_m", "must be in [0.05, 5] mm");
  const Centreline line{def.entry_length_m, def.bend_radius_m, def.bend_angle_rad, def.exit_length_m};
  if (!(line.length() > 0.0)) return fail("entry_length_m", "with the bend and exit must give a length > 0");
  if (!(def.target_arc_length_m > 0.0 && def.target_arc_length_m < line.length())) {
    return fail("target_arc_length_m", "must be in (0, " + std::to_string(line.length() * 1e3) + " mm)");
  }

  // Stations: equal steps on each piece (the bend's rings are rotations of each other).
  std::vector<double> stations{0.0};
  const double pieces[] = {line.l1, line.radius * line.angle, line.l3};
  double s0 = 0.0;
  for (double piece : pieces) {
    if (piece <= 0.0) continue;
    const int steps = Steps(piece, def.step_m);
    for (int k = 1; k <= steps; ++k) stations.push_back(s0 + piece * k / steps);
    s0 += piece;
  }
  stations.back() = line.length();

  const int n = def.segments;
  std::vector<Eigen::Vector3d> ring(n);
  // Ring about the centreline: C + r (cos t Nrm + sin t z), Nrm = z x T, so Nrm x z = T.
  auto make_ring = [&](double s, double r) {
    const Eigen::Vector3d c = line.Point(s), tangent = line.Tangent(s);
    const Eigen::Vector3d nrm = Eigen::Vector3d::UnitZ().cross(tangent);
    for (int j = 0; j < n; ++j) {
      const double t = 2 * kPi * j / n;
      ring[j] = c + r * (std::cos(t) * nrm + std::sin(t) * Eigen::Vector3d::UnitZ());
    }
  };
  RingMeshBuilder builder(n);
  const int outer_wall = static_cast<int>(VesselRegion::kOuterWall);
  const int lumen = static_cast<int>(VesselRegion::kLumen);
  const int end = static_cast<int>(VesselRegion::kEnd);
  const int annulus_steps = Steps(def.wall_thickness_m, def.step_m / 2);
  // Outer wall, entry to exit.
  for (double s : stations) {
    make_ring(s, outer);
    builder.AddRing(ring, outer_wall);
  }
  // Exit annulus inwards, lumen back to the entry, entry annulus outwards (closes the cycle).
  for (int k = 1; k <= annulus_steps; ++k) {
    make_ring(line.length(), outer - def.wall_thickness_m * k / annulus_steps);
    builder.AddRing(ring, end);
  }
  for (int i = static_cast<int>(stations.size()) - 2; i >= 0; --i) {
    make_ring(stations[i], def.inner_radius_m);
    builder.AddRing(ring, lumen);
  }
  for (int k = 1; k < annulus_steps; ++k) {
    make_ring(0.0, def.inner_radius_m + def.wall_thickness_m * k / annulus_steps);
    builder.AddRing(ring, end);
  }
  builder.CloseCycle(end);
  VesselScene result;
  const Status status = builder.Build(&result.mesh, &result.regions);
  if (!status.ok()) return Status::Error("vessel scene: " + status.message());

  VesselSceneData& data = result.data;
  for (double s : stations) {
    data.centreline_m.push_back(line.Point(s));
    data.arc_length_m.push_back(s);
  }
  data.inner_radius_m = def.inner_radius_m;
  data.outer_radius_m = outer;
  data.length_m = line.length();
  data.entry_m = line.Point(0.0);
  data.entry_direction = line.Tangent(0.0);
  data.target_m = line.Point(def.target_arc_length_m);
  data.target_arc_length_m = def.target_arc_length_m;
  data.bend_radius_m = def.bend_radius_m;
  data.bend_angle_rad = def.bend_angle_rad;
  *out = std::move(result);
  return Status::Ok();
}

}  // namespace pliant::assets
