#pragma once
/// \file ring_mesh.h
/// Closed triangle meshes from a stack of rings: the one mesher behind every procedural anatomy.
///
/// Design note. Each anatomy is a sequence of closed rings of the same size N (ring k holds points
/// k N .. k N + N - 1, in a fixed angular order), optionally opened by a pole point before the
/// first ring and closed by a pole after the last ring, or closed into a cycle (the last ring joins
/// the first: a torus-like surface such as a thick-walled tube or a gingival collar). Consecutive
/// rings are joined by N quads split along one fixed diagonal, poles by fans. The result is closed
/// and two-manifold by construction (every edge lies in exactly two triangles with opposite
/// directions) as long as two poles or a cycle close it, so no boolean and no repair is needed;
/// the caller only has to keep rings from crossing. Orientation: with ring points counter-clockwise
/// about an axis a (P = c + x cos t e1 + y sin t e2, e1 x e2 = a) the face normal is
/// d(ring)/dt x (stack direction); the anatomies choose the ring order so that it points out of the
/// solid. The rejected alternative, marching cubes over a signed-distance field, is closed too but
/// gives no exact control of radii and depths, and per-region labels would need a reclassification.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <vector>

#include "pliant/core/status.h"
#include "pliant/core/triangle_mesh.h"

namespace pliant::assets {

/// Builds a closed mesh from poles and rings (see the file note). Labels are per band: every
/// triangle gets the label of the band that made it.
class RingMeshBuilder {
 public:
  /// `ring_size` points per ring (>= 3; checked by Build).
  explicit RingMeshBuilder(int ring_size) : ring_size_(ring_size) {}

  /// Starts the stack at a pole (m); call before the first ring.
  void StartPole(const Eigen::Vector3d& pole_m);
  /// Appends a ring of ring_size points (m); `label` goes to the band joining it to the previous
  /// ring or the start pole (ignored for the first ring without a start pole).
  void AddRing(const std::vector<Eigen::Vector3d>& ring_m, int label);
  /// Ends the stack at a pole (m) joined to the last ring with `label`.
  void EndPole(const Eigen::Vector3d& pole_m, int label);
  /// Ends the stack by joining the last ring to the first with `label` (no poles allowed).
  void CloseCycle(int label);

  /// Number of rings so far.
  int num_rings() const { return static_cast<int>(ring_labels_.size()); }

  /// Triangulates into `mesh` (MakeTriangleMesh: validated, normals computed) and writes one label
  /// per triangle to `labels` (may be null). Fails when the stack is not closed (two poles or a
  /// cycle), a ring has the wrong size, or a triangle is degenerate.
  core::Status Build(core::TriangleMesh* mesh, std::vector<int>* labels) const;

 private:
  int ring_size_;
  std::vector<Eigen::Vector3d> points_;  // rings, then poles appended by Build.
  std::vector<int> ring_labels_;         // label of the band ending at ring k.
  bool bad_ring_ = false;
  bool has_start_ = false;
  bool has_end_ = false;
  bool cyclic_ = false;
  Eigen::Vector3d start_m_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d end_m_ = Eigen::Vector3d::Zero();
  int end_label_ = 0;
  int cycle_label_ = 0;
};

/// Edge topology of a triangle mesh.
struct MeshTopology {
  int edges = 0;              ///< undirected edges.
  int boundary_edges = 0;     ///< edges used by one triangle.
  int nonmanifold_edges = 0;  ///< edges used by more than two triangles.
  int misoriented_edges = 0;  ///< edges used twice in the same direction.
  /// True when every undirected edge is used by exactly two triangles in opposite directions.
  bool closed_oriented() const {
    return boundary_edges == 0 && nonmanifold_edges == 0 && misoriented_edges == 0;
  }
};

/// Counts edges of `mesh` by use (an exact index-based check; positions are not compared).
MeshTopology ComputeMeshTopology(const core::TriangleMesh& mesh);

/// Signed volume (m^3) by the divergence theorem, sum of det(a, b, c) / 6 over triangles; positive
/// for a closed outward mesh.
double SignedVolume(const core::TriangleMesh& mesh);

/// pi, and metres per millimetre, for the generators' dimensions.
constexpr double kPi = 3.14159265358979323846;
constexpr double kMm = 1e-3;

/// Number of steps of at most `step` that cover `length` (both > 0), at least 1; a length that is
/// a whole number of steps up to 1e-9 of a step does not get an extra one.
inline int Steps(double length, double step) {
  return std::max(1, static_cast<int>(std::ceil(length / step - 1e-9)));
}

}  // namespace pliant::assets
