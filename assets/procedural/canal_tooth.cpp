#include "procedural/canal_tooth.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "procedural/ring_mesh.h"
#include "procedural/tooth_shape.h"

namespace pliant::assets {

using core::Status;

namespace {


// Number of equal steps no longer than `step` covering `length` (>= 1).
std::string Mm(double metres) { return std::to_string(metres * 1e3) + " mm"; }

// The lumen (access funnel + canal + rounded end) about the centreline.
struct Lumen {
  const ToothShape* shape;
  double access_r, orifice_u, orifice_r, apical_r, end_u;

  // Arc length where the rounded end starts.
  double cap_u() const { return end_u - apical_r; }
  // Radius at arc length u in [0, end_u].
  double Radius(double u) const {
    if (u <= orifice_u) return access_r + (orifice_r - access_r) * u / orifice_u;
    if (u <= cap_u()) return orifice_r + (apical_r - orifice_r) * (u - orifice_u) / (cap_u() - orifice_u);
    const double d = std::min(u - cap_u(), apical_r);
    return std::sqrt(std::max(0.0, apical_r * apical_r - d * d));
  }
  // Circular ring of radius r about the centreline at u.
  Eigen::Vector3d Ring(double t, double u, double r) const {
    return shape->Centre(u) + r * (std::cos(t) * shape->SectionAxis(u) + std::sin(t) * Eigen::Vector3d::UnitY());
  }
};

}  // namespace

Status MakeCanalTooth(const CanalToothDef& def, CanalTooth* out) {
  // Validate the definition field by field.
  auto fail = [](const std::string& field, const std::string& rule) {
    return Status::Error("canal tooth: \"" + field + "\" " + rule);
  };
  if (!(def.segments >= 12)) return fail("segments", "must be >= 12 (got " + std::to_string(def.segments) + ")");
  if (!(def.axial_step_m >= 0.02e-3 && def.axial_step_m <= 2e-3)) {
    return fail("axial_step_m", "must be in [0.02, 2] mm (got " + Mm(def.axial_step_m) + ")");
  }
  if (!(def.arc_angle_rad >= 0.0 && def.arc_angle_rad <= kPi / 3.0)) {
    return fail("arc_angle_rad", "must be in [0, 60] deg");
  }
  if (!(def.arc_radius_m >= 3e-3 && def.arc_radius_m <= 20e-3)) {
    return fail("arc_radius_m", "must be in [3, 20] mm (got " + Mm(def.arc_radius_m) + ")");
  }
  const double arc_length = def.arc_radius_m * def.arc_angle_rad;
  if (!(ToothShape::kLength - ToothShape::kApexCap - arc_length > ToothShape::kCejU)) {
    return fail("arc_radius_m", "times arc_angle_rad must leave the arc below the CEJ (" +
                                    Mm(ToothShape::kLength - ToothShape::kApexCap - ToothShape::kCejU) + " at most)");
  }
  if (!(def.apical_radius_m > 0.02e-3 && def.apical_radius_m < def.orifice_radius_m)) {
    return fail("apical_radius_m", "must be in (0.02 mm, orifice_radius_m)");
  }
  if (!(def.orifice_radius_m < def.access_radius_m)) return fail("orifice_radius_m", "must be < access_radius_m");
  if (!(def.access_radius_m > 0.0 && def.access_radius_m < 2.0e-3)) return fail("access_radius_m", "must be in (0, 2) mm");
  if (!(def.orifice_depth_m > 1e-3 && def.orifice_depth_m < 12e-3)) return fail("orifice_depth_m", "must be in (1, 12) mm");
  if (!(def.apical_stop_m > 0.2e-3 && def.apical_stop_m < ToothShape::kApexCap)) {
    return fail("apical_stop_m", "must be in (0.2 mm, " + Mm(ToothShape::kApexCap) + ")");
  }
  const ToothShape shape(ToothCurveDef{def.arc_radius_m, def.arc_angle_rad});
  const Lumen lumen{&shape, def.access_radius_m, def.orifice_depth_m, def.orifice_radius_m,
                    def.apical_radius_m, ToothShape::kLength - def.apical_stop_m};
  if (!(lumen.cap_u() > def.orifice_depth_m + def.axial_step_m)) return fail("orifice_depth_m", "must end above the canal's rounded end");
  // The lumen must leave >= 0.3 mm of dentin inside the side surface (checked at every 0.05 mm).
  for (double u = ToothShape::kRimU; u <= ToothShape::kLength - ToothShape::kApexCap; u += 0.05e-3) {
    if (u > lumen.end_u) break;
    if (lumen.Radius(u) > shape.SemiAxes(u).minCoeff() - 0.3e-3) {
      return fail("orifice_radius_m", "with access_radius_m leaves less than 0.3 mm of dentin at " + Mm(u) + " from the occlusal reference");
    }
  }

  const int n = def.segments;
  std::vector<double> angle(n);
  for (int j = 0; j < n; ++j) angle[j] = 2.0 * kPi * j / n;
  RingMeshBuilder builder(n);
  std::vector<Eigen::Vector3d> ring(n);
  auto add_ring = [&](auto&& point, ToothRegion region) {
    for (int j = 0; j < n; ++j) ring[j] = point(angle[j]);
    builder.AddRing(ring, static_cast<int>(region));
  };
  const int canal = static_cast<int>(ToothRegion::kCanal);

  // Apex pole, then the apical half-ellipsoid rings up to the last side section.
  builder.StartPole(shape.ApexCap(0.0, kPi / 2));
  const int cap_rings = 6;
  for (int k = 1; k <= cap_rings; ++k) {
    const double phi = kPi / 2 * (1.0 - static_cast<double>(k) / cap_rings);
    add_ring([&](double t) -> Eigen::Vector3d { return shape.ApexCap(t, phi); }, ToothRegion::kOuter);
  }
  // Side surface from the apical cap up to the occlusal rim.
  const double side_top = ToothShape::kRimU, side_bottom = ToothShape::kLength - ToothShape::kApexCap;
  const int side_steps = Steps(side_bottom - side_top, def.axial_step_m);
  for (int k = 1; k <= side_steps; ++k) {
    const double u = side_bottom - (side_bottom - side_top) * k / side_steps;
    add_ring([&](double t) -> Eigen::Vector3d { return shape.Surface(t, u); }, ToothRegion::kOuter);
  }
  // Occlusal surface from the rim in to the access outline (s = 0).
  const int occlusal_steps = Steps(3e-3, def.axial_step_m);
  for (int k = 1; k <= occlusal_steps; ++k) {
    const double s = 1.0 - static_cast<double>(k) / occlusal_steps;
    add_ring([&](double t) -> Eigen::Vector3d { return shape.Occlusal(t, s, def.access_radius_m); }, ToothRegion::kOuter);
  }
  // Access funnel down to the orifice, then the canal to the start of its rounded end.
  const int funnel_steps = Steps(def.orifice_depth_m, def.axial_step_m);
  for (int k = 1; k <= funnel_steps; ++k) {
    const double u = def.orifice_depth_m * k / funnel_steps;
    add_ring([&](double t) -> Eigen::Vector3d { return lumen.Ring(t, u, lumen.Radius(u)); }, ToothRegion::kAccess);
  }
  const int canal_steps = Steps(lumen.cap_u() - def.orifice_depth_m, def.axial_step_m);
  for (int k = 1; k <= canal_steps; ++k) {
    const double u = def.orifice_depth_m + (lumen.cap_u() - def.orifice_depth_m) * k / canal_steps;
    add_ring([&](double t) -> Eigen::Vector3d { return lumen.Ring(t, u, lumen.Radius(u)); }, ToothRegion::kCanal);
  }
  // Rounded end: a hemisphere of the apical radius about the centreline's tangent at cap_u.
  const Eigen::Vector3d cap_centre = shape.Centre(lumen.cap_u());
  const Eigen::Vector3d cap_axis = shape.Tangent(lumen.cap_u());
  const int end_rings = 4;
  for (int k = 1; k <= end_rings; ++k) {
    const double phi = kPi / 2 * k / (end_rings + 1);
    add_ring([&](double t) -> Eigen::Vector3d {
      return lumen.Ring(t, lumen.cap_u(), def.apical_radius_m * std::cos(phi)) +
             def.apical_radius_m * std::sin(phi) * cap_axis;
    }, ToothRegion::kCanal);
  }
  const Eigen::Vector3d terminus = cap_centre + def.apical_radius_m * cap_axis;
  builder.EndPole(terminus, canal);

  CanalTooth result;
  const Status status = builder.Build(&result.mesh, &result.regions);
  if (!status.ok()) return Status::Error("canal tooth: " + status.message());

  // Data: the centreline sampled at the axial step with the lumen's breakpoints, and the points.
  CanalToothData& data = result.data;
  std::vector<double> us;
  const double breaks[] = {0.0, def.orifice_depth_m, shape.arc_start_u(), shape.arc_end_u(), lumen.cap_u(), lumen.end_u};
  for (int b = 0; b + 1 < 6; ++b) {
    const double a = breaks[b], c = std::min(breaks[b + 1], lumen.end_u);
    if (!(c > a)) continue;
    const int steps = Steps(c - a, def.axial_step_m);
    for (int k = 0; k < steps; ++k) us.push_back(a + (c - a) * k / steps);
  }
  us.push_back(lumen.end_u);
  std::sort(us.begin(), us.end());
  for (double u : us) {
    data.arc_length_m.push_back(u);
    data.radius_m.push_back(lumen.Radius(u));
    data.centreline_m.push_back(u >= lumen.end_u ? terminus : shape.Centre(u));
  }
  data.working_length_m = lumen.end_u;
  data.occlusal_reference_m = shape.Centre(0.0);
  data.orifice_m = shape.Centre(def.orifice_depth_m);
  data.terminus_m = terminus;
  data.apex_m = shape.ApexCap(0.0, kPi / 2);
  data.curve_start_m = shape.Centre(shape.arc_start_u());
  data.arc_radius_m = def.arc_radius_m;
  data.arc_angle_rad = def.arc_angle_rad;
  const Eigen::Vector3d chord = (data.apex_m - data.curve_start_m).normalized();
  data.schneider_angle_rad = std::acos(std::clamp(chord.dot(-Eigen::Vector3d::UnitZ()), -1.0, 1.0));
  data.orifice_radius_m = def.orifice_radius_m;
  data.apical_radius_m = def.apical_radius_m;
  *out = std::move(result);
  return Status::Ok();
}

}  // namespace pliant::assets
