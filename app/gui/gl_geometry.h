#pragma once
/// \file gl_geometry.h
/// Triangle soups for the 3D view (view3d.h), built on the CPU in world coordinates: tubes through
/// a polyline with a radius per node, spheres, cylinders, arrows and boxes, each vertex with a unit
/// normal and an RGBA colour. Plain data, no GL: the view uploads what these functions append.
/// Triangles wind counter-clockwise seen from outside (the side the normals point to).
#include <array>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace pliant::app::gui {

/// One vertex as the view's shader reads it: position (world, m), unit normal, RGBA in [0, 1].
struct GlVertex {
  float position[3];
  float normal[3];
  float color[4];
};

using Rgba = std::array<float, 4>;

/// Appends one vertex.
void AppendVertex(const Eigen::Vector3d& p, const Eigen::Vector3d& n, const Rgba& color,
                  std::vector<GlVertex>* out);

/// A tube through `nodes` (>= 2, world m) with radius `radius_m[i]` at node i (> 0), `sides`
/// around (>= 3). Rings are oriented by parallel transport of one normal along the tangents
/// (central differences), so a bent tube does not twist; normals are radial (smooth). Consecutive
/// coincident nodes are skipped. `cap_start` / `cap_end` close the ends with a hemisphere.
void AppendTube(const std::vector<Eigen::Vector3d>& nodes, const std::vector<double>& radius_m,
                const Rgba& color, int sides, bool cap_start, bool cap_end,
                std::vector<GlVertex>* out);

/// A UV sphere of radius `radius_m` about `center`: `stacks` >= 2 and `slices` >= 3.
void AppendSphere(const Eigen::Vector3d& center, double radius_m, const Rgba& color, int stacks,
                  int slices, std::vector<GlVertex>* out);

/// A closed cylinder (flat end discs) from `a` to `b` of radius `radius_m`, `sides` >= 3.
void AppendCylinder(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius_m,
                    const Rgba& color, int sides, std::vector<GlVertex>* out);

/// A cone from base centre `base` (disc of radius `radius_m`, closed) to `apex`.
void AppendCone(const Eigen::Vector3d& base, const Eigen::Vector3d& apex, double radius_m,
                const Rgba& color, int sides, std::vector<GlVertex>* out);

/// An arrow from `from` along `vector` (its length, m): a shaft of radius `shaft_radius_m` and a
/// head of 3x that radius and 6x as long (at most 40 % of the arrow). Nothing for a zero vector.
void AppendArrow(const Eigen::Vector3d& from, const Eigen::Vector3d& vector, double shaft_radius_m,
                 const Rgba& color, std::vector<GlVertex>* out);

/// The box [lower, upper] of a frame placed at world <- frame (`rotation`, `translation`), flat
/// faces.
void AppendBox(const Eigen::Vector3d& lower, const Eigen::Vector3d& upper,
               const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation,
               const Rgba& color, std::vector<GlVertex>* out);

/// A unit vector perpendicular to `v` (v non-zero).
Eigen::Vector3d AnyPerpendicular(const Eigen::Vector3d& v);

}  // namespace pliant::app::gui
