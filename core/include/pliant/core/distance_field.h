#pragma once
/// \file distance_field.h
/// A narrow-band signed distance field baked from a closed collision mesh: the cheap alternative to
/// exact capsule-triangle queries inside lumens (a file in a root canal, a guidewire in a vessel),
/// where every wall triangle lies within reach of the rod and the exact query walks them all
/// (docs/PERFORMANCE.md, "A distance field inside lumens"). A speed/accuracy option of a scene
/// (`simulation.collision`), never a replacement of the exact path; `pliant tune` measures its error
/// against the converged exact reference.
///
/// Design note. Samples sit on a regular grid of spacing `voxel_m` (object frame), grouped in
/// blocks of kDistanceFieldBlock^3 cells; a block is stored only where some point of it lies within
/// `band_m` of the surface, so memory grows with the surface area, not the volume. Each block keeps
/// its (kDistanceFieldBlock + 1)^3 corner samples (neighbours share their face samples, stored
/// twice), so a cell is interpolated from one block. Per sample: the signed distance (negative
/// inside the closed mesh; the sign of the closest feature's pseudo-normal, as the exact query uses),
/// the unit gradient of that distance (the direction from the closest point, or the pseudo-normal
/// on the surface) and the closest triangle (for zone scoring). A query interpolates distance and
/// gradient trilinearly: both are continuous in the query point, so a contact's normal turns
/// smoothly as the rod slides over facets, where the exact closest feature's normal jumps at each
/// facet bisector. The error of a trilinear distance near a wall of curvature radius R is about
/// voxel^2 / (8 R) (2.1 um for 50 um voxels in a 0.15 mm canal); tests/core/distance_field_test.cpp
/// measures it on a sphere against the closed form. Outside every block a query reports nothing.
/// Inside a block but beyond the band it reads beyond the band (less the interpolation error): the
/// bake clamps samples farther than band + voxel sqrt 3 to that distance with their neighbour's
/// sign instead of searching (any cell with such a corner lies beyond the band, the distance being
/// 1-Lipschitz), so no contact can start there while the band holds the rod's contact reach
/// (FieldOptionsForRod; a tool step checks it). A rod deeper inside a wall than the band is past
/// anything the contact law can recover from; the collider's coherence keeps last tick's plane.
/// Rejected alternative: OpenVDB's meshToLevelSet (Debian libopenvdb-dev). It builds the same band
/// faster, but brings TBB threads and a large header cost into core (DESIGN: no threads there), and
/// the query needs gradients and closest triangles OpenVDB does not keep; the bake here is the
/// BVH's own closest-point query per sample, exact to round-off within band + voxel sqrt 3.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "pliant/core/parallel_for.h"
#include "pliant/core/rod_model.h"
#include "pliant/core/status.h"
#include "pliant/core/triangle_bvh.h"
#include "pliant/core/triangle_mesh.h"

namespace pliant::core {

/// Cells per block side.
constexpr int kDistanceFieldBlock = 8;

/// Resolution of a baked field.
struct DistanceFieldOptions {
  double voxel_m = 1e-4;  ///< grid spacing (m), in [1e-6, 1e-2].
  double band_m = 3e-4;   ///< distances kept on both sides of the surface (m), >= voxel_m, <= 0.05.
  /// Most samples a bake may store (memory: 20 bytes each); a finer voxel or wider band over a
  /// larger mesh is an error naming the count, not an allocation failure.
  long max_samples = 40'000'000;
};

/// Same resolution (voxel and band; max_samples is a limit of the bake, not of the field).
inline bool SameFieldResolution(const DistanceFieldOptions& a, const DistanceFieldOptions& b) {
  return a.voxel_m == b.voxel_m && a.band_m == b.band_m;
}

/// The options of a scene's "field_voxel": that spacing and a band of 0.3 mm or two voxels,
/// whichever is wider. A rod widens it further (FieldOptionsForRod).
inline DistanceFieldOptions FieldOptionsForVoxel(double voxel_m) {
  DistanceFieldOptions o;
  o.voxel_m = voxel_m;
  o.band_m = voxel_m * 2.0 > o.band_m ? voxel_m * 2.0 : o.band_m;
  return o;
}

/// The largest contact radius of `rod` (m): the wider end of a tapered circle, sqrt(A / pi) for
/// an explicit section (RodModel's rule).
double RodMaxContactRadius(const RodDef& rod);

/// `requested` with its band widened to the rod's contact reach (largest radius plus the
/// collision margin): a contact starts where the axis comes within that reach of a wall, so every
/// such axis point must lie in the band (beyond the band the bake keeps only clamped values and
/// the blocks stop). Why it matters: the 0.035 in guidewire's radius is 0.445 mm; with the former
/// fixed 0.3 mm band its contacts began only where a stored block happened to reach.
DistanceFieldOptions FieldOptionsForRod(const DistanceFieldOptions& requested, const RodDef& rod,
                                        double margin_m);

/// What Sample returns at a point.
struct DistanceSample {
  double distance_m = 0.0;  ///< signed distance to the surface (m), negative inside.
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< unit, the way out (interpolated gradient).
  int triangle = -1;  ///< closest triangle of the nearest grid sample.
  /// d normal / d p (1/m), when asked for: the derivative of the interpolated, normalised gradient
  /// within the cell (the wall's curvature as the field resolves it; zero along a flat wall).
  Eigen::Matrix3d normal_jacobian = Eigen::Matrix3d::Zero();
  /// d distance / d p, when asked for: the gradient of the interpolated distance, which departs
  /// from `normal` where the stored gradients disagree (near a medial surface it is much shorter).
  Eigen::Vector3d distance_gradient = Eigen::Vector3d::Zero();
};

/// A baked field (model data, object frame). Queries read it and allocate nothing.
class DistanceField {
 public:
  /// Bakes the field of the closed, welded `mesh` (with normals: ComputeMeshNormals) and its `bvh`.
  /// Fails naming the option for a voxel or band out of range or a sample count above max_samples.
  /// Allocates; O(samples x BVH point query). Each z-slab of blocks is one work item of
  /// `parallel_for` (the caller's threads; empty: in order here): the blocks are independent and
  /// the slabs are joined in order, so the field is the same to the bit on any number of threads.
  static Status Bake(const TriangleMesh& mesh, const TriangleBvh& bvh,
                     const DistanceFieldOptions& options, DistanceField* out,
                     const ParallelFor& parallel_for = {});

  /// The interpolated distance and normal at `p` (object frame, m); false where `p` lies outside
  /// the stored blocks (beyond the band inside a block it reads beyond the band: the design note).
  /// With `jacobian`, also out->normal_jacobian and out->distance_gradient (about twice the cost).
  bool Sample(const Eigen::Vector3d& p, DistanceSample* out, bool jacobian = false) const;

  double voxel_m() const { return voxel_m_; }
  double band_m() const { return band_m_; }
  int num_blocks() const { return static_cast<int>(block_origin_.size()); }
  long num_samples() const { return static_cast<long>(sample_.size()); }
  /// Bytes held by the samples and the block index.
  long memory_bytes() const;
  bool empty() const { return sample_.empty(); }

 private:
  static constexpr int kSide = kDistanceFieldBlock + 1;
  static constexpr int kPerBlock = kSide * kSide * kSide;

  double voxel_m_ = 0.0;
  double band_m_ = 0.0;
  Eigen::Vector3d origin_m_ = Eigen::Vector3d::Zero();  ///< grid point (0, 0, 0) (m).
  Eigen::Vector3i blocks_ = Eigen::Vector3i::Zero();    ///< blocks along x, y, z.
  std::vector<std::int32_t> block_index_;  ///< per block cell: its stored block, or -1.
  std::vector<Eigen::Vector3i> block_origin_;  ///< first cell of each stored block.
  /// One grid sample: the signed distance (m) and the unit gradient, interleaved so that a corner
  /// is one 16-byte load rather than one from each of two arrays (the canal's field tick p50 went
  /// 16.7 -> 12.3 us with it, docs/PERFORMANCE.md).
  struct Packed {
    float distance, gx, gy, gz;
  };
  std::vector<Packed> sample_;  ///< kPerBlock per stored block.
  std::vector<std::int32_t> triangle_;  ///< kPerBlock per stored block.
};

}  // namespace pliant::core
