#include "pliant/core/distance_field.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "pliant/core/capsule_mesh_query.h"

namespace pliant::core {

double RodMaxContactRadius(const RodDef& rod) {
  const SectionDef& s = rod.section;
  if (s.kind == SectionDef::Kind::kExplicit) return s.area_m2 > 0.0 ? std::sqrt(s.area_m2 / M_PI) : 0.0;
  return std::max(s.radius_base_m, s.radius_tip_m);
}

DistanceFieldOptions FieldOptionsForRod(const DistanceFieldOptions& requested, const RodDef& rod,
                                        double margin_m) {
  DistanceFieldOptions o = requested;
  const double reach = RodMaxContactRadius(rod) + std::max(0.0, margin_m);
  if (std::isfinite(reach) && reach > o.band_m) o.band_m = reach;
  return o;
}

Status DistanceField::Bake(const TriangleMesh& mesh, const TriangleBvh& bvh,
                           const DistanceFieldOptions& options, DistanceField* out,
                           const ParallelFor& parallel_for) {
  auto bad = [](const std::string& field, const std::string& rule, double got) {
    return Status::Error("distance field: \"" + field + "\" " + rule + " (got " +
                         std::to_string(got) + ")");
  };
  const double h = options.voxel_m;
  if (!(std::isfinite(h) && h >= 1e-6 && h <= 1e-2)) return bad("voxel", "must be in [1e-6, 1e-2] m", h);
  const double band = options.band_m;
  if (!(std::isfinite(band) && band >= h && band <= 0.05))
    return bad("band", "must be in [voxel, 0.05] m", band);
  if (mesh.triangles.empty() || bvh.nodes().empty() ||
      mesh.face_normals.size() != mesh.triangles.size() ||
      mesh.edge_normals.size() != 3 * mesh.triangles.size() ||
      mesh.vertex_normals.size() != mesh.vertices_m.size()) {
    return Status::Error("distance field: the mesh needs triangles, a BVH and normals");
  }

  // The grid: the mesh's box grown by the band and one cell.
  Eigen::Vector3d lo = mesh.vertices_m[0], hi = mesh.vertices_m[0];
  for (const Eigen::Vector3d& v : mesh.vertices_m) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  lo.array() -= band + h;
  hi.array() += band + h;
  Eigen::Vector3i blocks;
  double top_cells = 1.0;
  for (int k = 0; k < 3; ++k) {
    const double cells = std::ceil((hi[k] - lo[k]) / h);
    blocks[k] = static_cast<int>(std::ceil(cells / kDistanceFieldBlock));
    top_cells *= blocks[k];
  }
  if (top_cells > 5e7) return bad("voxel", "gives more than 5e7 blocks over the mesh's box", h);

  DistanceField f;
  f.voxel_m_ = h;
  f.band_m_ = band;
  f.origin_m_ = lo;
  f.blocks_ = blocks;
  f.block_index_.assign(static_cast<std::size_t>(top_cells), -1);
  const double block_m = kDistanceFieldBlock * h;
  const double half_diagonal = 0.5 * std::sqrt(3.0) * block_m;
  // Samples farther than `clamp` from the surface are not searched for: any cell with such a
  // corner lies entirely beyond the band (the signed distance is 1-Lipschitz and a cell's diagonal
  // is h sqrt 3), so whatever is stored there above the band interpolates to beyond the band. They
  // hold +-clamp with their neighbour's sign and gradient. Why the neighbour's sign holds: the
  // neighbour is h away and |d| > clamp > h, so a sign change would need |d| <= h.
  const double clamp = band + std::sqrt(3.0) * h;

  // 1. The blocks kept, per z-slab: a block is kept when some point of it may lie within the
  //    band (its centre's closest triangle within band + half its diagonal). Counted before any
  //    sample is stored, so that max_samples bounds the memory as the bake's first check.
  struct KeptBlock {
    std::size_t cell = 0;           // index in block_index_
    Eigen::Vector3i first;          // first cell
    Eigen::Vector3d centre;         // (m)
    double centre_distance = 0.0;   // |d| at the centre (m)
  };
  struct Slab {
    std::vector<KeptBlock> kept;
    std::size_t first_sample = 0;  // of its first kept block in the field's arrays
  };
  std::vector<Slab> slabs(blocks.z());
  RunItems(parallel_for, blocks.z(), [&](int bz) {
    Slab& slab = slabs[bz];
    for (int by = 0; by < blocks.y(); ++by) {
      for (int bx = 0; bx < blocks.x(); ++bx) {
        const Eigen::Vector3d centre = lo + block_m * Eigen::Vector3d(bx + 0.5, by + 0.5, bz + 0.5);
        int tri = -1;
        SegmentTriangleClosest closest;
        if (!bvh.FindClosestTriangle(mesh, centre, centre, band + half_diagonal, &tri, &closest)) continue;
        KeptBlock k;
        k.cell = (static_cast<std::size_t>(bz) * blocks.y() + by) * blocks.x() + bx;
        k.first = Eigen::Vector3i(bx * kDistanceFieldBlock, by * kDistanceFieldBlock, bz * kDistanceFieldBlock);
        k.centre = centre;
        k.centre_distance = closest.distance_m;
        slab.kept.push_back(k);
      }
    }
  });
  long kept_blocks = 0;
  for (const Slab& slab : slabs) kept_blocks += static_cast<long>(slab.kept.size());
  if (kept_blocks * kPerBlock > options.max_samples) {
    return bad("voxel", "needs more than max_samples = " + std::to_string(options.max_samples) +
                            " samples for this band",
               h);
  }

  // 2. The blocks numbered in z, then y, then x order (the order of a bake on one thread), and
  //    the field's arrays sized once: each slab writes its blocks' samples in place.
  const std::size_t total = static_cast<std::size_t>(kept_blocks) * kPerBlock;
  f.sample_.resize(total);
  f.triangle_.resize(total);
  f.block_origin_.reserve(static_cast<std::size_t>(kept_blocks));
  for (Slab& slab : slabs) {
    slab.first_sample = f.block_origin_.size() * kPerBlock;
    for (const KeptBlock& kb : slab.kept) {
      f.block_index_[kb.cell] = static_cast<int>(f.block_origin_.size());
      f.block_origin_.push_back(kb.first);
    }
  }

  // 3. The samples of each kept block, per slab. A sample reads only its own block's earlier
  //    samples, so the slabs are independent, and each writes only its own range of the arrays.
  RunItems(parallel_for, blocks.z(), [&](int bz) {
    const Slab& slab = slabs[bz];
    // Per sample of the current block: a lower bound of |d| (exact where searched), an upper bound
    // (infinity for a clamped sample), the sign and the gradient.
    std::vector<double> lower(kPerBlock), upper(kPerBlock);
    for (std::size_t j = 0; j < slab.kept.size(); ++j) {
      const KeptBlock& kb = slab.kept[j];
      const Eigen::Vector3d& centre = kb.centre;
      const Eigen::Vector3i& first = kb.first;
      const std::size_t block_base = slab.first_sample + j * kPerBlock;
      for (int z = 0; z < kSide; ++z) {
        for (int y = 0; y < kSide; ++y) {
          for (int x = 0; x < kSide; ++x) {
            const int local = (z * kSide + y) * kSide + x;
            const Eigen::Vector3d p = lo + h * (first + Eigen::Vector3i(x, y, z)).cast<double>();
            // The neighbour searched before this sample (h away), or the block centre.
            const int adj = x > 0 ? local - 1 : y > 0 ? local - kSide : z > 0 ? local - kSide * kSide : -1;
            const double adj_lower = adj >= 0 ? lower[adj] : kb.centre_distance;
            const double adj_upper = adj >= 0 ? upper[adj] : kb.centre_distance;
            const double sep = adj >= 0 ? h : (p - centre).norm();
            if (adj >= 0 && adj_lower - sep > clamp) {
              // Far from the surface by the neighbour's bound alone: clamped without a search.
              lower[local] = adj_lower - sep;
              upper[local] = std::numeric_limits<double>::infinity();
              Packed q = f.sample_[block_base + adj];
              q.distance = q.distance < 0.0f ? static_cast<float>(-clamp) : static_cast<float>(clamp);
              f.sample_[block_base + local] = q;
              f.triangle_[block_base + local] = f.triangle_[block_base + adj];
              continue;
            }
            // The unsigned distance is 1-Lipschitz: the search is bounded by the neighbour's
            // distance plus their separation, and by the clamp distance.
            // The block's first sample is searched in full: its sign has no neighbour to copy.
            const double lipschitz = (adj_upper + sep) * (1.0 + 1e-9) + 1e-12;
            const double reach = adj >= 0 ? std::min(clamp, lipschitz) : lipschitz;
            int t = -1;
            SegmentTriangleClosest c;
            double sd = 0.0;
            Eigen::Vector3d g = Eigen::Vector3d::UnitZ();
            if (bvh.FindClosestTriangle(mesh, p, p, reach, &t, &c)) {
              lower[local] = upper[local] = c.distance_m;
              const Eigen::Vector3d pseudo = FeaturePseudoNormal(mesh, t, c.feature, c.feature_index);
              if (c.distance_m > kTouchDistanceM) {
                const Eigen::Vector3d dir = (p - c.point_on_triangle_m) / c.distance_m;
                const bool inside = dir.dot(pseudo) < 0.0;
                g = inside ? Eigen::Vector3d(-dir) : dir;
                sd = inside ? -c.distance_m : c.distance_m;
              } else {
                g = pseudo;
              }
            } else if (adj >= 0 && reach >= clamp) {
              // Nothing within the clamp distance: clamped, the neighbour's sign and gradient.
              lower[local] = clamp;
              upper[local] = std::numeric_limits<double>::infinity();
              const std::size_t a = block_base + static_cast<std::size_t>(adj);
              sd = f.sample_[a].distance < 0.0f ? -clamp : clamp;
              g = Eigen::Vector3d(f.sample_[a].gx, f.sample_[a].gy, f.sample_[a].gz);
              t = f.triangle_[a];
            } else {
              // Unreachable by the bound above (round-off aside); reads as outside the band.
              lower[local] = reach;
              upper[local] = std::numeric_limits<double>::infinity();
              sd = reach;
            }
            f.sample_[block_base + local] = {static_cast<float>(sd), static_cast<float>(g.x()),
                                             static_cast<float>(g.y()), static_cast<float>(g.z())};
            f.triangle_[block_base + local] = t;
          }
        }
      }
    }
  });

  *out = std::move(f);
  return Status::Ok();
}

bool DistanceField::Sample(const Eigen::Vector3d& p, DistanceSample* out, bool jacobian) const {
  if (sample_.empty()) return false;
  const Eigen::Vector3d g = (p - origin_m_) / voxel_m_;
  int cell[3];
  double frac[3];
  for (int k = 0; k < 3; ++k) {
    if (!(g[k] >= 0.0)) return false;  // also NaN
    const double c = std::floor(g[k]);
    if (c >= static_cast<double>(blocks_[k]) * kDistanceFieldBlock) return false;
    cell[k] = static_cast<int>(c);
    frac[k] = g[k] - c;
  }
  const int bx = cell[0] / kDistanceFieldBlock, by = cell[1] / kDistanceFieldBlock,
            bz = cell[2] / kDistanceFieldBlock;
  const int index =
      block_index_[(static_cast<std::size_t>(bz) * blocks_.y() + by) * blocks_.x() + bx];
  if (index < 0) return false;
  const int lx = cell[0] - bx * kDistanceFieldBlock, ly = cell[1] - by * kDistanceFieldBlock,
            lz = cell[2] - bz * kDistanceFieldBlock;
  const std::size_t base =
      static_cast<std::size_t>(index) * kPerBlock + (static_cast<std::size_t>(lz) * kSide + ly) * kSide + lx;
  constexpr std::size_t kDy = kSide, kDz = kSide * kSide;
  const std::size_t corner[8] = {base,           base + 1,           base + kDy,       base + kDy + 1,
                                 base + kDz,     base + kDz + 1,     base + kDz + kDy, base + kDz + kDy + 1};
  const double fx = frac[0], fy = frac[1], fz = frac[2];
  const double w[8] = {(1 - fx) * (1 - fy) * (1 - fz), fx * (1 - fy) * (1 - fz),
                       (1 - fx) * fy * (1 - fz),       fx * fy * (1 - fz),
                       (1 - fx) * (1 - fy) * fz,       fx * (1 - fy) * fz,
                       (1 - fx) * fy * fz,             fx * fy * fz};
  double d = 0.0;
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  int nearest = 0;
  for (int c = 0; c < 8; ++c) {
    const std::size_t s = corner[c];
    const Packed& q = sample_[s];
    d += w[c] * q.distance;
    n += w[c] * Eigen::Vector3d(q.gx, q.gy, q.gz);
    if (w[c] > w[nearest]) nearest = c;
  }
  // With `jacobian`: d d / d p and d g / d p of d = sum_c w_c d_c, g = sum_c w_c g_c, from the
  // trilinear weights' derivatives (1 / voxel per unit fraction).
  Eigen::Matrix3d dg = Eigen::Matrix3d::Zero();
  if (jacobian) {
    Eigen::Vector3d dd = Eigen::Vector3d::Zero();
    const double inv_h = 1.0 / voxel_m_;
    for (int c = 0; c < 8; ++c) {
      const int cx = c & 1, cy = (c >> 1) & 1, cz = (c >> 2) & 1;
      const double wx = cx ? fx : 1 - fx, wy = cy ? fy : 1 - fy, wz = cz ? fz : 1 - fz;
      const Eigen::Vector3d dw((cx ? inv_h : -inv_h) * wy * wz, (cy ? inv_h : -inv_h) * wx * wz,
                               (cz ? inv_h : -inv_h) * wx * wy);
      const Packed& q = sample_[corner[c]];
      dd += q.distance * dw;
      dg += Eigen::Vector3d(q.gx, q.gy, q.gz) * dw.transpose();
    }
    out->distance_gradient = dd;
  }
  const double len = n.norm();
  if (len > 1e-6) {
    n /= len;
    // The normalisation's (I - n n^T) / |g|.
    if (jacobian) out->normal_jacobian = (Eigen::Matrix3d::Identity() - n * n.transpose()) * dg / len;
  } else {
    if (jacobian) out->normal_jacobian.setZero();
    // Gradients that cancel (a medial surface between two walls): the nearest sample's.
    const std::size_t s = corner[nearest];
    n = Eigen::Vector3d(sample_[s].gx, sample_[s].gy, sample_[s].gz).normalized();
  }
  out->distance_m = d;
  out->normal = n;
  out->triangle = triangle_[corner[nearest]];
  return true;
}

long DistanceField::memory_bytes() const {
  return static_cast<long>(sample_.size() * sizeof(Packed) +
                           triangle_.size() * sizeof(std::int32_t) +
                           block_index_.size() * sizeof(std::int32_t) +
                           block_origin_.size() * sizeof(Eigen::Vector3i));
}

}  // namespace pliant::core
