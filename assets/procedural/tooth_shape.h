#pragma once
/// \file tooth_shape.h
/// The outer shape of a single-rooted tooth (a mandibular premolar: crown 7 x 7.8 mm at the height
/// of contour, 21 mm from the occlusal reference to the apex), shared by the root-canal tooth and
/// the sulcus scene. The tooth is a swept ellipse: its centre runs along a centreline (straight,
/// then optionally a circular arc, then a short straight tail through the apex) and its semi-axes
/// vary with the arc length u along it.
///
/// Frame. x is mesiodistal (mesial +x), y buccolingual (buccal +y), z occlusal (+z up); the
/// occlusal reference (centre of the occlusal surface) is the origin and the straight part of the
/// centreline runs down -z. A curved root bends distally (towards -x) in the xz plane. At arc length
/// u the centreline has unit tangent T (apical), and the cross-section is
///   S(t, u) = C(u) + a(u) cos t N(u) + b(u) sin t y,   N x y = -T,
/// so t runs counter-clockwise seen from the occlusal side and t = 0 faces mesially.
/// Semi-axes a (mesiodistal) and b (buccolingual) are monotone cubic (Fritsch & Carlson 1980,
/// "Monotone piecewise cubic interpolation", SIAM J. Numer. Anal. 17(2)) through measured-looking
/// knots: rim of the occlusal table, height of contour, cemento-enamel junction (CEJ), mid-root,
/// start of the apical cap; a half-ellipsoid caps the apex.

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace pliant::assets {

/// Curvature of the tooth's centreline.
struct ToothCurveDef {
  /// Radius of the apical arc (m), > 0 (ignored when arc_angle_rad = 0).
  double arc_radius_m = 6e-3;
  /// Angle the centreline turns through on the arc (rad), in [0, 60 deg]; 0 = straight tooth.
  double arc_angle_rad = 0.0;
};

/// The outer shape (see the file note). Cheap to copy; all lengths in metres.
class ToothShape {
 public:
  /// Arc length from the occlusal reference to the anatomic apex (m).
  static constexpr double kLength = 21e-3;
  /// Arc length of the occlusal-table rim, where the side surface meets the occlusal surface (m).
  static constexpr double kRimU = 0.8e-3;
  /// Arc length of the cemento-enamel junction (m).
  static constexpr double kCejU = 8.0e-3;
  /// Axial semi-axis of the apical half-ellipsoid (m); the side surface ends at kLength - this.
  static constexpr double kApexCap = 0.8e-3;

  /// A straight tooth or one whose root bends through `curve` (must be valid: radius > 0, angle in
  /// [0, 60 deg] and the arc fitting between the CEJ and the apical cap).
  explicit ToothShape(const ToothCurveDef& curve);

  /// Centreline point at arc length u (m), u in [0, kLength].
  Eigen::Vector3d Centre(double u) const;
  /// Unit apical tangent at u.
  Eigen::Vector3d Tangent(double u) const;
  /// Unit section axis N at u (mesial on the straight part), N x y = -T.
  Eigen::Vector3d SectionAxis(double u) const;
  /// Outer semi-axes (mesiodistal, buccolingual) (m) at u in [kRimU, kLength - kApexCap].
  Eigen::Vector2d SemiAxes(double u) const;
  /// Side-surface point S(t, u) (m), u in [kRimU, kLength - kApexCap].
  Eigen::Vector3d Surface(double t, double u) const;
  /// Outward unit normal of the side surface at (t, u) (central differences of S).
  Eigen::Vector3d SurfaceNormal(double t, double u) const;
  /// Point of the apical half-ellipsoid at section angle t and polar angle phi in [0, pi/2]
  /// (phi = 0: the last side-surface section; phi = pi/2: the apex).
  Eigen::Vector3d ApexCap(double t, double phi) const;
  /// Point of the occlusal surface at section angle t and fraction s in [0, 1] from the inner
  /// outline to the rim: the inner outline is a circle of radius `inner_radius_m` about the
  /// occlusal reference (0 gives a point, the top of the dome); height -kRimU s^2 (a dome).
  Eigen::Vector3d Occlusal(double t, double s, double inner_radius_m) const;

  /// Arc length where the centreline leaves the straight axis (m); kLength - kApexCap - arc
  /// length when curved, kLength when straight.
  double arc_start_u() const { return arc_start_u_; }
  /// Arc length where the arc ends and the straight apical tail begins (m).
  double arc_end_u() const { return arc_end_u_; }
  /// The curvature definition.
  const ToothCurveDef& curve() const { return curve_; }

 private:
  ToothCurveDef curve_;
  double arc_start_u_;
  double arc_end_u_;
};

}  // namespace pliant::assets
