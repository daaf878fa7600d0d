// Triangle soups for the 3D view: tubes, spheres, cylinders, cones, arrows, boxes (gl_geometry.h).
#include "gl_geometry.h"

#include <algorithm>
#include <cmath>

namespace pliant::app::gui {
namespace {

constexpr double kPi = 3.14159265358979323846;

// One quad a-b-c-d (counter-clockwise from outside) as two triangles with per-corner normals.
void Quad(const Eigen::Vector3d& a, const Eigen::Vector3d& na, const Eigen::Vector3d& b,
          const Eigen::Vector3d& nb, const Eigen::Vector3d& c, const Eigen::Vector3d& nc,
          const Eigen::Vector3d& d, const Eigen::Vector3d& nd, const Rgba& color,
          std::vector<GlVertex>* out) {
  AppendVertex(a, na, color, out);
  AppendVertex(b, nb, color, out);
  AppendVertex(c, nc, color, out);
  AppendVertex(a, na, color, out);
  AppendVertex(c, nc, color, out);
  AppendVertex(d, nd, color, out);
}

// A hemisphere closing a tube end at `center`, bulging along `axis` (unit), ring frame (n, b).
void Hemisphere(const Eigen::Vector3d& center, const Eigen::Vector3d& axis,
                const Eigen::Vector3d& n, const Eigen::Vector3d& b, double r, const Rgba& color,
                int sides, std::vector<GlVertex>* out) {
  const int stacks = std::max(2, sides / 4);
  for (int k = 0; k < stacks; ++k) {
    const double p0 = 0.5 * kPi * k / stacks, p1 = 0.5 * kPi * (k + 1) / stacks;
    for (int j = 0; j < sides; ++j) {
      const double t0 = 2.0 * kPi * j / sides, t1 = 2.0 * kPi * (j + 1) / sides;
      const Eigen::Vector3d r00 = std::cos(t0) * n + std::sin(t0) * b;
      const Eigen::Vector3d r01 = std::cos(t1) * n + std::sin(t1) * b;
      const Eigen::Vector3d n00 = std::cos(p0) * r00 + std::sin(p0) * axis;
      const Eigen::Vector3d n01 = std::cos(p0) * r01 + std::sin(p0) * axis;
      const Eigen::Vector3d n10 = std::cos(p1) * r00 + std::sin(p1) * axis;
      const Eigen::Vector3d n11 = std::cos(p1) * r01 + std::sin(p1) * axis;
      Quad(center + r * n00, n00, center + r * n01, n01, center + r * n11, n11, center + r * n10,
           n10, color, out);
    }
  }
}

}  // namespace

void AppendVertex(const Eigen::Vector3d& p, const Eigen::Vector3d& n, const Rgba& color,
                  std::vector<GlVertex>* out) {
  GlVertex v;
  for (int i = 0; i < 3; ++i) {
    v.position[i] = static_cast<float>(p[i]);
    v.normal[i] = static_cast<float>(n[i]);
  }
  for (int i = 0; i < 4; ++i) v.color[i] = color[static_cast<std::size_t>(i)];
  out->push_back(v);
}

Eigen::Vector3d AnyPerpendicular(const Eigen::Vector3d& v) {
  const Eigen::Vector3d u = v.normalized();
  // Cross with the world axis least aligned with v.
  Eigen::Vector3d axis = Eigen::Vector3d::UnitX();
  if (std::abs(u.y()) < std::abs(u[0]) && std::abs(u.y()) <= std::abs(u.z())) {
    axis = Eigen::Vector3d::UnitY();
  } else if (std::abs(u.z()) < std::abs(u[0])) {
    axis = Eigen::Vector3d::UnitZ();
  }
  return u.cross(axis).normalized();
}

void AppendTube(const std::vector<Eigen::Vector3d>& nodes_in, const std::vector<double>& radius_in,
                const Rgba& color, int sides, bool cap_start, bool cap_end,
                std::vector<GlVertex>* out) {
  sides = std::max(3, sides);
  // Drop coincident consecutive nodes (a zero tangent has no ring frame).
  std::vector<Eigen::Vector3d> nodes;
  std::vector<double> radius;
  for (std::size_t i = 0; i < nodes_in.size() && i < radius_in.size(); ++i) {
    if (!nodes_in[i].allFinite() || !std::isfinite(radius_in[i])) continue;
    if (!nodes.empty() && (nodes_in[i] - nodes.back()).norm() <= 1e-12) continue;
    nodes.push_back(nodes_in[i]);
    radius.push_back(std::max(radius_in[i], 1e-7));
  }
  const int n = static_cast<int>(nodes.size());
  if (n < 2) return;
  // Tangents by central differences, ring normals by parallel transport (projection of the last
  // normal onto the next ring's plane).
  std::vector<Eigen::Vector3d> tangent(n), normal(n), binormal(n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d d = nodes[std::min(i + 1, n - 1)] - nodes[std::max(i - 1, 0)];
    tangent[i] = d.normalized();
  }
  normal[0] = AnyPerpendicular(tangent[0]);
  for (int i = 1; i < n; ++i) {
    Eigen::Vector3d m = normal[i - 1] - normal[i - 1].dot(tangent[i]) * tangent[i];
    normal[i] = m.norm() > 1e-9 ? m.normalized() : AnyPerpendicular(tangent[i]);
  }
  for (int i = 0; i < n; ++i) binormal[i] = tangent[i].cross(normal[i]);
  // Side quads between consecutive rings.
  for (int i = 0; i + 1 < n; ++i) {
    for (int j = 0; j < sides; ++j) {
      const double t0 = 2.0 * kPi * j / sides, t1 = 2.0 * kPi * (j + 1) / sides;
      const Eigen::Vector3d a0 = std::cos(t0) * normal[i] + std::sin(t0) * binormal[i];
      const Eigen::Vector3d a1 = std::cos(t1) * normal[i] + std::sin(t1) * binormal[i];
      const Eigen::Vector3d b0 = std::cos(t0) * normal[i + 1] + std::sin(t0) * binormal[i + 1];
      const Eigen::Vector3d b1 = std::cos(t1) * normal[i + 1] + std::sin(t1) * binormal[i + 1];
      Quad(nodes[i] + radius[i] * a0, a0, nodes[i + 1] + radius[i + 1] * b0, b0,
           nodes[i + 1] + radius[i + 1] * b1, b1, nodes[i] + radius[i] * a1, a1, color, out);
    }
  }
  if (cap_start) {
    Hemisphere(nodes[0], -tangent[0], normal[0], binormal[0], radius[0], color, sides, out);
  }
  if (cap_end) {
    Hemisphere(nodes[n - 1], tangent[n - 1], normal[n - 1], binormal[n - 1], radius[n - 1], color,
               sides, out);
  }
}

void AppendSphere(const Eigen::Vector3d& center, double radius_m, const Rgba& color, int stacks,
                  int slices, std::vector<GlVertex>* out) {
  stacks = std::max(2, stacks);
  slices = std::max(3, slices);
  auto dir = [&](int i, int j) {
    const double th = kPi * i / stacks, ph = 2.0 * kPi * j / slices;
    return Eigen::Vector3d(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th));
  };
  for (int i = 0; i < stacks; ++i) {
    for (int j = 0; j < slices; ++j) {
      const Eigen::Vector3d a = dir(i, j), b = dir(i + 1, j), c = dir(i + 1, j + 1),
                            d = dir(i, j + 1);
      Quad(center + radius_m * a, a, center + radius_m * b, b, center + radius_m * c, c,
           center + radius_m * d, d, color, out);
    }
  }
}

void AppendCylinder(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius_m,
                    const Rgba& color, int sides, std::vector<GlVertex>* out) {
  const Eigen::Vector3d axis = b - a;
  if (!(axis.norm() > 0.0)) return;
  sides = std::max(3, sides);
  const Eigen::Vector3d t = axis.normalized(), n = AnyPerpendicular(t), bn = t.cross(n);
  for (int j = 0; j < sides; ++j) {
    const double t0 = 2.0 * kPi * j / sides, t1 = 2.0 * kPi * (j + 1) / sides;
    const Eigen::Vector3d r0 = std::cos(t0) * n + std::sin(t0) * bn;
    const Eigen::Vector3d r1 = std::cos(t1) * n + std::sin(t1) * bn;
    Quad(a + radius_m * r0, r0, b + radius_m * r0, r0, b + radius_m * r1, r1, a + radius_m * r1, r1,
         color, out);
    // End discs.
    AppendVertex(a, -t, color, out);
    AppendVertex(a + radius_m * r1, -t, color, out);
    AppendVertex(a + radius_m * r0, -t, color, out);
    AppendVertex(b, t, color, out);
    AppendVertex(b + radius_m * r0, t, color, out);
    AppendVertex(b + radius_m * r1, t, color, out);
  }
}

void AppendCone(const Eigen::Vector3d& base, const Eigen::Vector3d& apex, double radius_m,
                const Rgba& color, int sides, std::vector<GlVertex>* out) {
  const Eigen::Vector3d axis = apex - base;
  const double h = axis.norm();
  if (!(h > 0.0)) return;
  sides = std::max(3, sides);
  const Eigen::Vector3d t = axis / h, n = AnyPerpendicular(t), bn = t.cross(n);
  // Slant normal: radial * h + axis * r, normalised.
  for (int j = 0; j < sides; ++j) {
    const double t0 = 2.0 * kPi * j / sides, t1 = 2.0 * kPi * (j + 1) / sides;
    const Eigen::Vector3d r0 = std::cos(t0) * n + std::sin(t0) * bn;
    const Eigen::Vector3d r1 = std::cos(t1) * n + std::sin(t1) * bn;
    const Eigen::Vector3d n0 = (h * r0 + radius_m * t).normalized();
    const Eigen::Vector3d n1 = (h * r1 + radius_m * t).normalized();
    AppendVertex(base + radius_m * r0, n0, color, out);
    AppendVertex(base + radius_m * r1, n1, color, out);
    AppendVertex(apex, (n0 + n1).normalized(), color, out);
    AppendVertex(base, -t, color, out);
    AppendVertex(base + radius_m * r1, -t, color, out);
    AppendVertex(base + radius_m * r0, -t, color, out);
  }
}

void AppendArrow(const Eigen::Vector3d& from, const Eigen::Vector3d& vector, double shaft_radius_m,
                 const Rgba& color, std::vector<GlVertex>* out) {
  const double length = vector.norm();
  if (!(length > 0.0) || !std::isfinite(length)) return;
  const Eigen::Vector3d t = vector / length;
  const double head = std::min(6.0 * shaft_radius_m, 0.4 * length);
  const double head_radius = std::min(3.0 * shaft_radius_m, 0.5 * head + shaft_radius_m);
  const Eigen::Vector3d neck = from + (length - head) * t;
  AppendCylinder(from, neck, shaft_radius_m, color, 10, out);
  AppendCone(neck, from + vector, head_radius, color, 14, out);
}

void AppendBox(const Eigen::Vector3d& lower, const Eigen::Vector3d& upper,
               const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation,
               const Rgba& color, std::vector<GlVertex>* out) {
  auto corner = [&](int i) {
    const Eigen::Vector3d local((i & 1) ? upper.x() : lower.x(), (i & 2) ? upper.y() : lower.y(),
                                (i & 4) ? upper.z() : lower.z());
    return Eigen::Vector3d(rotation * local + translation);
  };
  // Faces as corner indices (counter-clockwise from outside) with their outward local normal.
  const int faces[6][4] = {{0, 4, 6, 2}, {1, 3, 7, 5}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 2, 3, 1}, {4, 5, 7, 6}};
  const Eigen::Vector3d normals[6] = {-Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitX(),
                                      -Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitY(),
                                      -Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitZ()};
  for (int f = 0; f < 6; ++f) {
    const Eigen::Vector3d nw = rotation * normals[f];
    Quad(corner(faces[f][0]), nw, corner(faces[f][1]), nw, corner(faces[f][2]), nw,
         corner(faces[f][3]), nw, color, out);
  }
}

}  // namespace pliant::app::gui
