#include "procedural/molar_crown.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include "pliant/core/mesh_bake.h"
#include "pliant/core/triangle_bvh.h"
#include "procedural/ring_mesh.h"

namespace pliant::assets {

using core::Status;

namespace {


// Polar radius of the superellipse |x/a|^p + |y/b|^p = 1 at angle t.
double Superellipse(double a, double b, double p, double t) {
  return std::pow(std::pow(std::abs(std::cos(t) / a), p) + std::pow(std::abs(std::sin(t) / b), p), -1.0 / p);
}

// The crown's shape (lengths in m).
struct Crown {
  static constexpr double kHalfLength = 5.0 * kMm;  // footprint semi-axes at the height of contour.
  static constexpr double kHalfWidth = 5.5 * kMm;
  static constexpr double kPower = 2.6;
  static constexpr double kRimScale = 0.92;  // occlusal table rim relative to the footprint.
  static constexpr double kTable = 5.0 * kMm;  // occlusal table height before cusps.
  static constexpr double kRollOff = 0.6 * kMm;  // the table drops this much at its rim.
  static constexpr double kCuspSigma = 0.3;     // cusp width in normalised table coordinates.

  // Cusps in normalised table coordinates with heights: MB, DB, DL, ML.
  static constexpr std::array<double, 4> kCuspX = {0.5, -0.5, -0.5, 0.5};
  static constexpr std::array<double, 4> kCuspY = {0.5, 0.5, -0.5, -0.5};
  static constexpr std::array<double, 4> kCuspH = {2.2 * kMm, 2.0 * kMm, 2.1 * kMm, 2.3 * kMm};

  // Footprint polar radius at t.
  static double Footprint(double t) { return Superellipse(kHalfLength, kHalfWidth, kPower, t); }
  // Side scale from the cervix (s = 0) to the rim (s = 1): bulges to the height of contour at 0.55.
  static double SideScale(double s) {
    const double rise = 0.18 * std::sin(kPi / 2 * std::min(s / 0.55, 1.0));
    const double fall = s > 0.55 ? 0.08 * std::pow((s - 0.55) / 0.45, 2) : 0.0;
    return 0.82 + rise - fall;
  }
  // Occlusal height at (x, y) (m): table + cusps - roll-off towards the rim.
  static double Height(double x, double y) {
    const double xi = x / (kHalfLength * kRimScale), eta = y / (kHalfWidth * kRimScale);
    const double rho = std::pow(std::pow(std::abs(xi), kPower) + std::pow(std::abs(eta), kPower), 1.0 / kPower);
    double h = kTable - kRollOff * std::pow(rho, 4);
    for (int i = 0; i < 4; ++i) {
      const double d2 = (xi - kCuspX[i]) * (xi - kCuspX[i]) + (eta - kCuspY[i]) * (eta - kCuspY[i]);
      h += kCuspH[i] * std::exp(-d2 / (2 * kCuspSigma * kCuspSigma));
    }
    return h;
  }
  static Eigen::Vector3d OnTable(double r, double t) {
    const double x = r * std::cos(t), y = r * std::sin(t);
    return Eigen::Vector3d(x, y, Height(x, y));
  }
};

// The cavity: floor outline (superellipse, p = 4) and walls diverging by the taper.
struct Cavity {
  double a, b, floor_z, taper;
  double FloorRadius(double t) const { return Superellipse(a, b, 4.0, t); }
  double Radius(double t, double z) const { return FloorRadius(t) + std::tan(taper) * (z - floor_z); }
  // Margin height at t: the wall meets the occlusal surface (fixed point z = h(r(z)); the map
  // contracts because tan(taper) |grad h| < 1).
  double MarginZ(double t) const {
    double z = Crown::Height(0.0, 0.0);
    for (int it = 0; it < 60; ++it) z = Crown::OnTable(Radius(t, z), t).z();
    return z;
  }
};

// Removed volume by midpoint quadrature in polar coordinates: column heights h - z_low.
double CavityVolume(const Cavity& cavity) {
  const int nt = 400, nr = 400;
  double volume = 0.0;
  for (int i = 0; i < nt; ++i) {
    const double t = 2 * kPi * (i + 0.5) / nt;
    const double r_floor = cavity.FloorRadius(t);
    const double r_max = cavity.Radius(t, cavity.MarginZ(t));
    for (int j = 0; j < nr; ++j) {
      const double r = r_max * (j + 0.5) / nr;
      const double h = Crown::OnTable(r, t).z();
      const double z_low = r <= r_floor ? cavity.floor_z : cavity.floor_z + (r - r_floor) / std::tan(cavity.taper);
      volume += std::max(0.0, h - z_low) * r * (r_max / nr) * (2 * kPi / nt);
    }
  }
  return volume;
}

}  // namespace

Eigen::Vector3d MolarCrownSidePoint(double angle_rad, double s) {
  const double r = Crown::Footprint(angle_rad) * Crown::SideScale(s);
  const double z_rim = Crown::OnTable(Crown::Footprint(angle_rad) * Crown::kRimScale, angle_rad).z();
  return Eigen::Vector3d(r * std::cos(angle_rad), r * std::sin(angle_rad), s * z_rim);
}

Status MakeMolarCrown(const MolarCrownDef& def, MolarCrown* out) {
  auto fail = [](const std::string& field, const std::string& rule) {
    return Status::Error("molar crown: \"" + field + "\" " + rule);
  };
  if (!(def.cavity_length_m >= 1 * kMm && def.cavity_length_m <= 6 * kMm)) return fail("cavity_length_m", "must be in [1, 6] mm");
  if (!(def.cavity_width_m >= 1 * kMm && def.cavity_width_m <= 5 * kMm)) return fail("cavity_width_m", "must be in [1, 5] mm");
  if (!(def.cavity_depth_m >= 0.5 * kMm && def.cavity_depth_m <= 4 * kMm)) return fail("cavity_depth_m", "must be in [0.5, 4] mm");
  if (!(def.wall_taper_rad >= 0.0 && def.wall_taper_rad <= 15.0 * kPi / 180)) return fail("wall_taper_rad", "must be in [0, 15] deg");
  if (!(def.segments >= 16)) return fail("segments", "must be >= 16 (got " + std::to_string(def.segments) + ")");
  if (!(def.step_m >= 0.02 * kMm && def.step_m <= 1 * kMm)) return fail("step_m", "must be in [0.02, 1] mm");

  const int n = def.segments;
  std::vector<double> angle(n);
  for (int j = 0; j < n; ++j) angle[j] = 2.0 * kPi * j / n;
  const double fossa_z = Crown::Height(0.0, 0.0);
  const Cavity cavity{def.cavity_length_m / 2, def.cavity_width_m / 2, fossa_z - def.cavity_depth_m, def.wall_taper_rad};
  std::vector<double> margin_z(n), margin_r(n), rim_r(n);
  for (int j = 0; j < n; ++j) {
    margin_z[j] = cavity.MarginZ(angle[j]);
    margin_r[j] = cavity.Radius(angle[j], margin_z[j]);
    rim_r[j] = Crown::Footprint(angle[j]) * Crown::kRimScale;
  }
  std::vector<Eigen::Vector3d> ring(n);
  auto add_ring = [&](RingMeshBuilder* builder, auto&& point, CavityRegion region) {
    for (int j = 0; j < n; ++j) ring[j] = point(j);
    builder->AddRing(ring, static_cast<int>(region));
  };
  const int base_steps = Steps(Crown::kHalfLength * 0.82, 4 * def.step_m);
  const int side_steps = Steps(Crown::kTable, def.step_m * 1.5);
  const int top_steps = Steps(Crown::kHalfLength * Crown::kRimScale - def.cavity_length_m / 2, def.step_m);
  const int wall_steps = Steps(def.cavity_depth_m + 1 * kMm, 2 * def.step_m);
  const int floor_steps = Steps(def.cavity_width_m / 2, 2 * def.step_m);

  // Base and side surface shared by the intact and the prepared crown.
  auto add_base_and_side = [&](RingMeshBuilder* builder) {
    builder->StartPole(Eigen::Vector3d::Zero());
    for (int k = 1; k <= base_steps; ++k) {
      const double f = static_cast<double>(k) / base_steps;
      add_ring(builder, [&](int j) -> Eigen::Vector3d {
        const double r = f * Crown::Footprint(angle[j]) * Crown::SideScale(0.0);
        return Eigen::Vector3d(r * std::cos(angle[j]), r * std::sin(angle[j]), 0.0);
      }, CavityRegion::kOuter);
    }
    for (int k = 1; k <= side_steps; ++k) {
      const double s = static_cast<double>(k) / side_steps;
      add_ring(builder, [&](int j) -> Eigen::Vector3d {
        const double r = Crown::Footprint(angle[j]) * Crown::SideScale(s);
        const double z_rim = Crown::OnTable(rim_r[j], angle[j]).z();
        return Eigen::Vector3d(r * std::cos(angle[j]), r * std::sin(angle[j]), s * z_rim);
      }, CavityRegion::kOuter);
    }
  };
  MolarCrown result;

  // Intact crown: the occlusal table in to the central fossa.
  {
    RingMeshBuilder builder(n);
    add_base_and_side(&builder);
    const int steps = Steps(Crown::kHalfLength * Crown::kRimScale, def.step_m);
    for (int k = 1; k < steps; ++k) {
      const double f = 1.0 - static_cast<double>(k) / steps;
      add_ring(&builder, [&](int j) -> Eigen::Vector3d { return Crown::OnTable(f * rim_r[j], angle[j]); }, CavityRegion::kOuter);
    }
    builder.EndPole(Eigen::Vector3d(0, 0, fossa_z), static_cast<int>(CavityRegion::kOuter));
    const Status status = builder.Build(&result.intact, nullptr);
    if (!status.ok()) return Status::Error("molar crown (intact): " + status.message());
  }
  // Cavity tool: floor, tapered walls up past the cusps, flat top. Its ring angles are offset by
  // half a step from the crown's so that no tool edge lies in the plane of a crown edge (the
  // corefinement would otherwise meet edge-on-edge crossings and cut sliver triangles).
  std::vector<int> tool_regions;
  {
    const std::vector<double> crown_angle = angle;
    for (int j = 0; j < n; ++j) angle[j] = 2.0 * kPi * (j + 0.5) / n;
    const double top_z = 9 * kMm;
    RingMeshBuilder builder(n);
    builder.StartPole(Eigen::Vector3d(0, 0, cavity.floor_z));
    for (int k = 1; k <= floor_steps; ++k) {
      const double f = static_cast<double>(k) / floor_steps;
      add_ring(&builder, [&](int j) -> Eigen::Vector3d {
        const double r = f * cavity.FloorRadius(angle[j]);
        return Eigen::Vector3d(r * std::cos(angle[j]), r * std::sin(angle[j]), cavity.floor_z);
      }, CavityRegion::kFloor);
    }
    const int steps = Steps(top_z - cavity.floor_z, 2 * def.step_m);
    for (int k = 1; k <= steps; ++k) {
      const double z = cavity.floor_z + (top_z - cavity.floor_z) * k / steps;
      add_ring(&builder, [&](int j) -> Eigen::Vector3d {
        const double r = cavity.Radius(angle[j], z);
        return Eigen::Vector3d(r * std::cos(angle[j]), r * std::sin(angle[j]), z);
      }, CavityRegion::kWall);
    }
    for (int k = 1; k < floor_steps; ++k) {
      const double f = 1.0 - static_cast<double>(k) / floor_steps;
      add_ring(&builder, [&](int j) -> Eigen::Vector3d {
        const double r = f * cavity.Radius(angle[j], top_z);
        return Eigen::Vector3d(r * std::cos(angle[j]), r * std::sin(angle[j]), top_z);
      }, CavityRegion::kOuter);
    }
    builder.EndPole(Eigen::Vector3d(0, 0, top_z), static_cast<int>(CavityRegion::kOuter));
    const Status status = builder.Build(&result.cavity_tool, &tool_regions);
    angle = crown_angle;
    if (!status.ok()) return Status::Error("molar crown (cavity tool): " + status.message());
  }

  if (def.method == CavityMethod::kDirect) {
    // Prepared crown in one stack: table in to the margin, down the walls, across the floor.
    RingMeshBuilder builder(n);
    add_base_and_side(&builder);
    for (int k = 1; k <= top_steps; ++k) {
      const double f = 1.0 - static_cast<double>(k) / top_steps;
      add_ring(&builder, [&](int j) -> Eigen::Vector3d {
        return k == top_steps ? Eigen::Vector3d(margin_r[j] * std::cos(angle[j]), margin_r[j] * std::sin(angle[j]), margin_z[j])
                              : Crown::OnTable(margin_r[j] + f * (rim_r[j] - margin_r[j]), angle[j]);
      }, CavityRegion::kOuter);
    }
    for (int k = 1; k <= wall_steps; ++k) {
      const double f = static_cast<double>(k) / wall_steps;
      add_ring(&builder, [&](int j) -> Eigen::Vector3d {
        const double z = margin_z[j] + f * (cavity.floor_z - margin_z[j]);
        const double r = cavity.Radius(angle[j], z);
        return Eigen::Vector3d(r * std::cos(angle[j]), r * std::sin(angle[j]), z);
      }, CavityRegion::kWall);
    }
    for (int k = 1; k < floor_steps; ++k) {
      const double f = 1.0 - static_cast<double>(k) / floor_steps;
      add_ring(&builder, [&](int j) -> Eigen::Vector3d {
        const double r = f * cavity.FloorRadius(angle[j]);
        return Eigen::Vector3d(r * std::cos(angle[j]), r * std::sin(angle[j]), cavity.floor_z);
      }, CavityRegion::kFloor);
    }
    builder.EndPole(Eigen::Vector3d(0, 0, cavity.floor_z), static_cast<int>(CavityRegion::kFloor));
    const Status status = builder.Build(&result.mesh, &result.regions);
    if (!status.ok()) return Status::Error("molar crown (direct): " + status.message());
  } else {
    // Boolean: intact minus tool; a result triangle on a tool face takes that face's region.
    const Status status = core::MeshDifference(result.intact, result.cavity_tool, &result.mesh);
    if (!status.ok()) return Status::Error("molar crown: MeshDifference failed: " + status.message());
    core::TriangleBvh bvh;
    bvh.Build(result.cavity_tool);
    result.regions.assign(result.mesh.triangles.size(), static_cast<int>(CavityRegion::kOuter));
    for (int t = 0; t < result.mesh.num_triangles(); ++t) {
      const Eigen::Vector3i& tri = result.mesh.triangles[t];
      const Eigen::Vector3d c = (result.mesh.vertices_m[tri[0]] + result.mesh.vertices_m[tri[1]] + result.mesh.vertices_m[tri[2]]) / 3.0;
      int face = -1;
      core::SegmentTriangleClosest closest;
      // On the tool's surface to rounding (corefinement puts the new vertices on both surfaces).
      if (bvh.FindClosestTriangle(result.cavity_tool, c, c, 1e-9, &face, &closest)) {
        result.regions[t] = tool_regions[face] == static_cast<int>(CavityRegion::kFloor)
                                ? static_cast<int>(CavityRegion::kFloor)
                                : static_cast<int>(CavityRegion::kWall);
      }
    }
  }

  // Data.
  MolarCrownData& data = result.data;
  for (int j = 0; j < n; ++j) {
    data.margin_m.emplace_back(margin_r[j] * std::cos(angle[j]), margin_r[j] * std::sin(angle[j]), margin_z[j]);
    const double r = cavity.FloorRadius(angle[j]);
    data.floor_outline_m.emplace_back(r * std::cos(angle[j]), r * std::sin(angle[j]), cavity.floor_z);
  }
  data.fossa_z_m = fossa_z;
  data.floor_z_m = cavity.floor_z;
  data.floor_depth_m = fossa_z - cavity.floor_z;
  for (int i = 0; i < 4; ++i) {
    // Cusp tip: the highest table point near the cusp centre (a 10 um grid search over a 1 mm square).
    Eigen::Vector3d best(0, 0, -1);
    const double cx = Crown::kCuspX[i] * Crown::kHalfLength * Crown::kRimScale;
    const double cy = Crown::kCuspY[i] * Crown::kHalfWidth * Crown::kRimScale;
    for (int a = -50; a <= 50; ++a) {
      for (int b = -50; b <= 50; ++b) {
        const double x = cx + a * 0.01 * kMm, y = cy + b * 0.01 * kMm;
        const double z = Crown::Height(x, y);
        if (z > best.z()) best = Eigen::Vector3d(x, y, z);
      }
    }
    data.cusp_tips_m.push_back(best);
    data.crown_height_m = std::max(data.crown_height_m, best.z());
  }
  data.cavity_volume_m3 = CavityVolume(cavity);
  *out = std::move(result);
  return Status::Ok();
}

}  // namespace pliant::assets
