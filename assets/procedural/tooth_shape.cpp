#include "procedural/tooth_shape.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace pliant::assets {
namespace {

constexpr int kKnots = 5;
// Knots (u, a, b) in mm: occlusal rim, height of contour, CEJ, mid-root, start of the apical cap.
constexpr std::array<double, kKnots> kKnotU = {0.8, 2.5, 8.0, 14.0, 20.2};
constexpr std::array<double, kKnots> kKnotA = {2.9, 3.5, 2.5, 1.8, 0.8};
constexpr std::array<double, kKnots> kKnotB = {3.2, 3.9, 3.3, 2.4, 0.85};

// Fritsch-Carlson monotone cubic through (kKnotU, y) at x (mm): secant slopes, then tangents as
// the weighted harmonic mean of neighbouring secants (0 at a local extremum), then Hermite.
double MonotoneCubic(const std::array<double, kKnots>& y, double x) {
  std::array<double, kKnots - 1> secant{};
  for (int i = 0; i + 1 < kKnots; ++i) secant[i] = (y[i + 1] - y[i]) / (kKnotU[i + 1] - kKnotU[i]);
  std::array<double, kKnots> slope{};
  slope[0] = 0.0;
  slope[kKnots - 1] = 0.0;  // zero end slopes: the occlusal rim and the apical cap meet smoothly.
  for (int i = 1; i + 1 < kKnots; ++i) {
    if (secant[i - 1] * secant[i] <= 0.0) {
      slope[i] = 0.0;
    } else {
      const double h0 = kKnotU[i] - kKnotU[i - 1], h1 = kKnotU[i + 1] - kKnotU[i];
      const double w0 = 2.0 * h1 + h0, w1 = h1 + 2.0 * h0;
      slope[i] = (w0 + w1) / (w0 / secant[i - 1] + w1 / secant[i]);
    }
  }
  const double xc = std::clamp(x, kKnotU.front(), kKnotU.back());
  int i = 0;
  while (i + 2 < kKnots && xc > kKnotU[i + 1]) ++i;
  const double h = kKnotU[i + 1] - kKnotU[i];
  const double s = (xc - kKnotU[i]) / h;
  const double h00 = (1 + 2 * s) * (1 - s) * (1 - s), h10 = s * (1 - s) * (1 - s);
  const double h01 = s * s * (3 - 2 * s), h11 = s * s * (s - 1);
  return h00 * y[i] + h10 * h * slope[i] + h01 * y[i + 1] + h11 * h * slope[i + 1];
}

}  // namespace

ToothShape::ToothShape(const ToothCurveDef& curve) : curve_(curve) {
  // The arc ends where the apical cap starts; the tail through the apex is straight.
  const double arc_length = curve_.arc_angle_rad > 0.0 ? curve_.arc_radius_m * curve_.arc_angle_rad : 0.0;
  arc_end_u_ = kLength - kApexCap;
  arc_start_u_ = arc_end_u_ - arc_length;
  if (arc_length == 0.0) arc_start_u_ = arc_end_u_ = kLength;
}

Eigen::Vector3d ToothShape::Centre(double u) const {
  // Straight down -z to the arc start.
  if (u <= arc_start_u_) return Eigen::Vector3d(0.0, 0.0, -u);
  // Circular arc in the xz plane bending towards -x, centre of curvature at (-R, 0, -u_s).
  const double r = curve_.arc_radius_m;
  const double phi = (std::min(u, arc_end_u_) - arc_start_u_) / r;
  Eigen::Vector3d p(-r + r * std::cos(phi), 0.0, -arc_start_u_ - r * std::sin(phi));
  // Straight tail along the end tangent.
  if (u > arc_end_u_) p += (u - arc_end_u_) * Tangent(u);
  return p;
}

Eigen::Vector3d ToothShape::Tangent(double u) const {
  if (u <= arc_start_u_) return Eigen::Vector3d(0.0, 0.0, -1.0);
  const double phi = (std::min(u, arc_end_u_) - arc_start_u_) / curve_.arc_radius_m;
  return Eigen::Vector3d(-std::sin(phi), 0.0, -std::cos(phi));
}

Eigen::Vector3d ToothShape::SectionAxis(double u) const {
  // N = T x y keeps N x y = -T; N = +x on the straight part.
  return Tangent(u).cross(Eigen::Vector3d::UnitY());
}

Eigen::Vector2d ToothShape::SemiAxes(double u) const {
  const double u_mm = u * 1e3;
  return Eigen::Vector2d(MonotoneCubic(kKnotA, u_mm), MonotoneCubic(kKnotB, u_mm)) * 1e-3;
}

Eigen::Vector3d ToothShape::Surface(double t, double u) const {
  const Eigen::Vector2d ab = SemiAxes(u);
  return Centre(u) + ab.x() * std::cos(t) * SectionAxis(u) +
         ab.y() * std::sin(t) * Eigen::Vector3d::UnitY();
}

Eigen::Vector3d ToothShape::SurfaceNormal(double t, double u) const {
  // Central differences; the outward normal is dS/du x dS/dt (t counter-clockwise from occlusal).
  const double ht = 1e-6, hu = 1e-7;
  const Eigen::Vector3d st = (Surface(t + ht, u) - Surface(t - ht, u)) / (2 * ht);
  const Eigen::Vector3d su = (Surface(t, u + hu) - Surface(t, u - hu)) / (2 * hu);
  return su.cross(st).normalized();
}

Eigen::Vector3d ToothShape::ApexCap(double t, double phi) const {
  const double u0 = kLength - kApexCap;
  const Eigen::Vector2d ab = SemiAxes(u0);
  return Centre(u0) + std::cos(phi) * (ab.x() * std::cos(t) * SectionAxis(u0) +
                                       ab.y() * std::sin(t) * Eigen::Vector3d::UnitY()) +
         kApexCap * std::sin(phi) * Tangent(u0);
}

Eigen::Vector3d ToothShape::Occlusal(double t, double s, double inner_radius_m) const {
  // Blend the inner circle with the rim ellipse; the crown part of the centreline is straight.
  const Eigen::Vector2d ab = SemiAxes(kRimU);
  const double x = (1 - s) * inner_radius_m * std::cos(t) + s * ab.x() * std::cos(t);
  const double y = (1 - s) * inner_radius_m * std::sin(t) + s * ab.y() * std::sin(t);
  return Eigen::Vector3d(x, y, -kRimU * s * s);
}

}  // namespace pliant::assets
