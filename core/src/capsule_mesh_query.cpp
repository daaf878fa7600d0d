#include "pliant/core/capsule_mesh_query.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

#include "pliant/core/triangle_bvh.h"

namespace pliant::core {
namespace {

// Closest point on triangle a, b, c to point x with the Voronoi region that holds it (Ericson 5.1.5,
// ClosestPtPointTriangle).
Eigen::Vector3d ClosestPointTriangle(const Eigen::Vector3d& x, const Eigen::Vector3d& a,
                                     const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                                     TriangleFeature* feature, int* index) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ax = x - a;
  // Vertex region a.
  const double d1 = ab.dot(ax), d2 = ac.dot(ax);
  if (d1 <= 0.0 && d2 <= 0.0) {
    *feature = TriangleFeature::kVertex;
    *index = 0;
    return a;
  }
  // Vertex region b.
  const Eigen::Vector3d bx = x - b;
  const double d3 = ab.dot(bx), d4 = ac.dot(bx);
  if (d3 >= 0.0 && d4 <= d3) {
    *feature = TriangleFeature::kVertex;
    *index = 1;
    return b;
  }
  // Edge region ab.
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
    *feature = TriangleFeature::kEdge;
    *index = 0;
    return a + (d1 / (d1 - d3)) * ab;
  }
  // Vertex region c.
  const Eigen::Vector3d cx = x - c;
  const double d5 = ab.dot(cx), d6 = ac.dot(cx);
  if (d6 >= 0.0 && d5 <= d6) {
    *feature = TriangleFeature::kVertex;
    *index = 2;
    return c;
  }
  // Edge region ac (local edge 2: c -> a).
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
    *feature = TriangleFeature::kEdge;
    *index = 2;
    return a + (d2 / (d2 - d6)) * ac;
  }
  // Edge region bc (local edge 1).
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    *feature = TriangleFeature::kEdge;
    *index = 1;
    return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  }
  // Face region.
  const double denom = 1.0 / (va + vb + vc);
  *feature = TriangleFeature::kFace;
  *index = 0;
  return a + ab * (vb * denom) + ac * (vc * denom);
}

// Closest points of segments p1-q1 and p2-q2 with their parameters s, t in [0, 1] (Ericson 5.1.9,
// ClosestPtSegmentSegment); both segments here have positive length.
void ClosestSegmentSegment(const Eigen::Vector3d& p1, const Eigen::Vector3d& q1,
                           const Eigen::Vector3d& p2, const Eigen::Vector3d& q2, double* s,
                           double* t) {
  const Eigen::Vector3d d1 = q1 - p1, d2 = q2 - p2, r = p1 - p2;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  const double c = d1.dot(r), b = d1.dot(d2);
  const double denom = a * e - b * b;
  // Parallel segments (denom 0) take s = 0; otherwise the closest point of the infinite lines.
  *s = denom > 0.0 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
  *t = (b * *s + f) / e;
  // Clamp t and recompute s for the clamped t.
  if (*t < 0.0) {
    *t = 0.0;
    *s = std::clamp(-c / a, 0.0, 1.0);
  } else if (*t > 1.0) {
    *t = 1.0;
    *s = std::clamp((b - c) / a, 0.0, 1.0);
  }
}

// Feature of a point with barycentric weights (wa, wb, wc) that are exactly zero on the boundary.
void FeatureOfBarycentric(double wa, double wb, double wc, TriangleFeature* feature, int* index) {
  const bool za = wa <= 0.0, zb = wb <= 0.0, zc = wc <= 0.0;
  if (za + zb + zc >= 2) {
    *feature = TriangleFeature::kVertex;
    *index = !za ? 0 : (!zb ? 1 : 2);
  } else if (zc) {
    *feature = TriangleFeature::kEdge;  // edge a-b
    *index = 0;
  } else if (za) {
    *feature = TriangleFeature::kEdge;  // edge b-c
    *index = 1;
  } else if (zb) {
    *feature = TriangleFeature::kEdge;  // edge c-a
    *index = 2;
  } else {
    *feature = TriangleFeature::kFace;
    *index = 0;
  }
}

}  // namespace

SegmentTriangleClosest ClosestSegmentTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& q,
                                              const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                              const Eigen::Vector3d& c) {
  SegmentTriangleClosest best;
  const Eigen::Vector3d d = q - p;
  const Eigen::Vector3d n = (b - a).cross(c - a);

  // Crossing: the segment meets the triangle's plane at t in [0, 1] inside the triangle (signed
  // sub-triangle areas along n all >= 0).
  const double denom = n.dot(d);
  if (denom != 0.0) {
    const double t = n.dot(a - p) / denom;
    if (t >= 0.0 && t <= 1.0) {
      const Eigen::Vector3d x = p + t * d;
      const double wa = n.dot((c - b).cross(x - b));
      const double wb = n.dot((a - c).cross(x - c));
      const double wc = n.dot((b - a).cross(x - a));
      if (wa >= 0.0 && wb >= 0.0 && wc >= 0.0) {
        best.point_on_triangle_m = x;
        best.point_on_segment_m = x;
        best.segment_t = t;
        best.distance_m = 0.0;
        FeatureOfBarycentric(wa, wb, wc, &best.feature, &best.feature_index);
        return best;
      }
    }
  }

  // No crossing: the best of endpoint-triangle and segment-edge pairs.
  double best_d2 = std::numeric_limits<double>::infinity();
  auto consider = [&](const Eigen::Vector3d& on_seg, double t, const Eigen::Vector3d& on_tri,
                      TriangleFeature feature, int index) {
    const double d2 = (on_seg - on_tri).squaredNorm();
    if (d2 < best_d2) {
      best_d2 = d2;
      best.point_on_segment_m = on_seg;
      best.point_on_triangle_m = on_tri;
      best.segment_t = t;
      best.feature = feature;
      best.feature_index = index;
    }
  };
  // Endpoints against the triangle.
  TriangleFeature feature;
  int index;
  Eigen::Vector3d y = ClosestPointTriangle(p, a, b, c, &feature, &index);
  consider(p, 0.0, y, feature, index);
  if (d.squaredNorm() > 0.0) {
    y = ClosestPointTriangle(q, a, b, c, &feature, &index);
    consider(q, 1.0, y, feature, index);
    // Segment against each edge k (corner k to corner k + 1).
    const Eigen::Vector3d corner[3] = {a, b, c};
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d& e0 = corner[k];
      const Eigen::Vector3d& e1 = corner[(k + 1) % 3];
      double s, u;
      ClosestSegmentSegment(p, q, e0, e1, &s, &u);
      const Eigen::Vector3d on_edge = e0 + u * (e1 - e0);
      if (u <= 0.0) {
        consider(p + s * d, s, on_edge, TriangleFeature::kVertex, k);
      } else if (u >= 1.0) {
        consider(p + s * d, s, on_edge, TriangleFeature::kVertex, (k + 1) % 3);
      } else {
        consider(p + s * d, s, on_edge, TriangleFeature::kEdge, k);
      }
    }
  }
  best.distance_m = std::sqrt(best_d2);
  return best;
}

SegmentTriangleClosest ClosestSegmentMeshTriangle(const TriangleMesh& mesh, int triangle,
                                                  const Eigen::Vector3d& p,
                                                  const Eigen::Vector3d& q) {
  const Eigen::Vector3i& tri = mesh.triangles[triangle];
  return ClosestSegmentTriangle(p, q, mesh.vertices_m[tri[0]], mesh.vertices_m[tri[1]],
                                mesh.vertices_m[tri[2]]);
}

Eigen::Vector3d FeaturePseudoNormal(const TriangleMesh& mesh, int triangle,
                                    TriangleFeature feature, int feature_index) {
  switch (feature) {
    case TriangleFeature::kFace: return mesh.face_normals[triangle];
    case TriangleFeature::kEdge: return mesh.edge_normals[3 * triangle + feature_index];
    case TriangleFeature::kVertex:
      return mesh.vertex_normals[mesh.triangles[triangle][feature_index]];
  }
  return mesh.face_normals[triangle];
}

namespace {

// Contact from closest points already computed for `triangle` (the normal rule of the header).
ContactPoint ContactFromClosest(const TriangleMesh& mesh, int triangle, const Capsule& capsule,
                                const SegmentTriangleClosest& closest) {
  ContactPoint cp;
  cp.point_on_mesh_m = closest.point_on_triangle_m;
  cp.point_on_segment_m = closest.point_on_segment_m;
  cp.segment_t = closest.segment_t;
  cp.distance_m = closest.distance_m;
  cp.triangle = triangle;
  cp.feature = closest.feature;
  cp.feature_index = closest.feature_index;
  const Eigen::Vector3d pseudo =
      FeaturePseudoNormal(mesh, triangle, closest.feature, closest.feature_index);
  if (closest.distance_m > kTouchDistanceM) {
    // Away from the surface: the closest-point direction, flipped when the pseudo-normal says the
    // axis point is inside.
    const Eigen::Vector3d dir =
        (closest.point_on_segment_m - closest.point_on_triangle_m) / closest.distance_m;
    const bool inside = dir.dot(pseudo) < 0.0;
    cp.normal = inside ? Eigen::Vector3d(-dir) : dir;
    cp.signed_distance_m = inside ? -closest.distance_m : closest.distance_m;
  } else {
    // The axis touches or crosses the surface at the feature: the normal is the feature's
    // pseudo-normal (the face normal for a face) and the depth that of the end point behind the
    // plane through the crossing with that normal (the capsule's deepest point against that
    // half-space). This continues the closest-point depth r - s of the end point through s = 0;
    // measuring at the crossing itself (distance 0, depth r) would cap the force of a rod pushed
    // end-on into a surface at K r.
    const double s_a = pseudo.dot(capsule.a_m - closest.point_on_triangle_m);
    const double s_b = pseudo.dot(capsule.b_m - closest.point_on_triangle_m);
    const bool use_a = s_a < s_b;
    const double s = std::min(0.0, use_a ? s_a : s_b);
    cp.normal = pseudo;
    cp.signed_distance_m = s;
    if (s < 0.0) {
      cp.segment_t = use_a ? 0.0 : 1.0;
      cp.point_on_segment_m = use_a ? capsule.a_m : capsule.b_m;
      cp.point_on_mesh_m = cp.point_on_segment_m - s * pseudo;
    }
  }
  const double radius = (1.0 - cp.segment_t) * capsule.radius_a_m + cp.segment_t * capsule.radius_b_m;
  cp.penetration_depth_m = radius - cp.signed_distance_m;
  return cp;
}

}  // namespace

ContactPoint CapsuleTriangleContact(const TriangleMesh& mesh, int triangle,
                                    const Capsule& capsule) {
  return ContactFromClosest(mesh, triangle, capsule,
                            ClosestSegmentMeshTriangle(mesh, triangle, capsule.a_m, capsule.b_m));
}

int QueryCapsuleMesh(const TriangleMesh& mesh, const TriangleBvh& bvh, const Capsule& capsule,
                     int max_contacts, ContactPoint* out, int* count) {
  *count = 0;
  // Closest feature within the larger radius (nothing farther can touch the capsule).
  const double reach = std::max(capsule.radius_a_m, capsule.radius_b_m);
  int triangle = -1;
  SegmentTriangleClosest closest;
  if (!bvh.FindClosestTriangle(mesh, capsule.a_m, capsule.b_m, reach, &triangle, &closest)) {
    return 0;
  }
  // A contact only when the capsule penetrates.
  const ContactPoint cp = ContactFromClosest(mesh, triangle, capsule, closest);
  if (!(cp.penetration_depth_m > 0.0)) return 0;
  if (max_contacts >= 1) {
    out[0] = cp;
    *count = 1;
  }
  return 1;
}

namespace {

// True when triangle `other` contains the feature (edge or vertex) of `tri` that holds a closest
// point: both vertex indices of the edge, or the vertex index (a welded mesh).
bool SharesFeature(const Eigen::Vector3i& tri, TriangleFeature feature, int index,
                   const Eigen::Vector3i& other) {
  auto has = [&other](int v) { return other[0] == v || other[1] == v || other[2] == v; };
  switch (feature) {
    case TriangleFeature::kFace: return false;
    case TriangleFeature::kEdge: return has(tri[index]) && has(tri[(index + 1) % 3]);
    case TriangleFeature::kVertex: return has(tri[index]);
  }
  return false;
}

// Step 3 of the file comment: `b` repeats the kept contact `a` (same closest pair or same plane).
bool SameFeature(const ContactPoint& a, const ContactPoint& b) {
  if ((a.point_on_mesh_m - b.point_on_mesh_m).norm() <= kDuplicatePointM &&
      (a.point_on_segment_m - b.point_on_segment_m).norm() <= kDuplicatePointM) {
    return true;
  }
  // cos(angle) to second order (the fourth-order term is 4e-18).
  constexpr double kCosDuplicate = 1.0 - 0.5 * kDuplicateAngleRad * kDuplicateAngleRad;
  return a.normal.dot(b.normal) >= kCosDuplicate &&
         std::abs((b.point_on_mesh_m - a.point_on_mesh_m).dot(a.normal)) <= kDuplicatePlaneM;
}

}  // namespace

namespace internal {

int QueryCapsuleMeshFeaturesReference(const TriangleMesh& mesh, const TriangleBvh& bvh,
                                      const Capsule& capsule, const CapsuleQueryOptions& options,
                                      CapsuleQueryScratch* scratch, int max_contacts,
                                      ContactPoint* out, int* count, int* overflow) {
  *count = 0;
  if (overflow != nullptr) *overflow = 0;
  const int capacity = static_cast<int>(scratch->triangles.size());
  if (capacity <= 0) return 0;
  int* ring = scratch->triangles.data();
  const double reach = std::max(capsule.radius_a_m, capsule.radius_b_m) + options.margin_m;

  // Contacts kept so far (their normals define the excluded cones) and triangles rejected.
  Eigen::Vector3d kept_normals[kMaxFeatureQueries];
  int rejected[kMaxFeatureQueries];
  int num_kept_normals = 0, num_rejected = 0;
  auto allowed = [&](int t) {
    for (int r = 0; r < num_rejected; ++r) {
      if (rejected[r] == t) return false;
    }
    const Eigen::Vector3d& n = mesh.face_normals[t];
    for (int k = 0; k < num_kept_normals; ++k) {
      if (n.dot(kept_normals[k]) > kSeparateNormalCos) return false;
    }
    return true;
  };

  int kept = 0, written = 0;
  for (int query = 0; query < kMaxFeatureQueries; ++query) {
    // 1. The closest allowed triangle within reach (pruned BVH search; the first is the global
    //    closest feature, QueryCapsuleMesh's).
    int tri = -1;
    SegmentTriangleClosest closest;
    if (!bvh.FindClosestTriangleIf<true>(mesh, capsule.a_m, capsule.b_m, reach, allowed, &tri,
                                         &closest)) {
      break;
    }
    const ContactPoint ci = ContactFromClosest(mesh, tri, capsule, closest);
    // 2. A local minimum: no triangle through its edge or vertex is closer (the triangles
    //    containing the closest point, from a point query of radius kDuplicatePointM).
    bool reject = false;
    if (ci.feature != TriangleFeature::kFace) {
      const Eigen::Vector3i& ti = mesh.triangles[tri];
      const int found = bvh.FindTrianglesNearSegment(closest.point_on_triangle_m,
                                                     closest.point_on_triangle_m,
                                                     kDuplicatePointM, capacity, ring);
      if (found > capacity && overflow != nullptr) *overflow += found - capacity;
      for (int j = 0; j < std::min(found, capacity) && !reject; ++j) {
        const int other = ring[j];
        if (other == tri || !SharesFeature(ti, ci.feature, ci.feature_index, mesh.triangles[other])) {
          continue;
        }
        const SegmentTriangleClosest co =
            ClosestSegmentMeshTriangle(mesh, other, capsule.a_m, capsule.b_m);
        reject = co.distance_m < ci.distance_m - kDominanceToleranceM;
      }
    }
    // 3. Depth, side and distinctness.
    reject = reject || !(ci.penetration_depth_m > -options.margin_m) ||
             (options.one_sided && ci.signed_distance_m < 0.0);
    for (int k = 0; k < written && !reject; ++k) reject = SameFeature(out[k], ci);
    if (reject) {
      rejected[num_rejected++] = tri;
      continue;
    }
    if (written < max_contacts) out[written++] = ci;
    ++kept;
    kept_normals[num_kept_normals++] = ci.normal;
    if (written >= max_contacts) break;
  }
  *count = written;
  return kept;
}

}  // namespace internal

void CapsuleQueryScratch::Reserve(int max_triangles, int max_candidates) {
  triangles.assign(std::max(max_triangles, 0), 0);
  const int n = std::max(max_candidates, 0);
  heap.assign(n, CapsuleQueryCandidate());
  candidate_triangles.assign(n, -1);
  candidate_closest.assign(n, SegmentTriangleClosest());
  candidate_known.assign(n, 0);
}

namespace {

// The plane bound of FindClosestTriangleIf for triangle t (m^2): the squared distance of the nearer
// segment end to the triangle's plane when both ends lie on one side of it, else -1 (no bound).
double PlaneBound2(const TriangleMesh& mesh, int t, const Eigen::Vector3d& a,
                   const Eigen::Vector3d& b) {
  if (mesh.face_normals.empty()) return -1.0;
  const Eigen::Vector3d& n = mesh.face_normals[t];
  const Eigen::Vector3d& p0 = mesh.vertices_m[mesh.triangles[t][0]];
  const double sa = n.dot(a - p0), sb = n.dot(b - p0);
  if (!(sa * sb > 0.0)) return -1.0;
  const double plane = std::min(std::abs(sa), std::abs(sb));
  return plane * plane;
}

// Heap order of the candidates: the smallest (key, triangle) on top.
struct CandidateAfter {
  bool operator()(const CapsuleQueryCandidate& x, const CapsuleQueryCandidate& y) const {
    return x.key2 > y.key2 || (x.key2 == y.key2 && x.triangle > y.triangle);
  }
};

// Closest points of the axis and candidate `slot`, computed once per query call.
const SegmentTriangleClosest& CandidateClosest(const TriangleMesh& mesh, const Capsule& capsule,
                                               int slot, CapsuleQueryScratch* scratch) {
  SegmentTriangleClosest& c = scratch->candidate_closest[slot];
  if (!scratch->candidate_known[slot]) {
    c = ClosestSegmentMeshTriangle(mesh, scratch->candidate_triangles[slot], capsule.a_m,
                                   capsule.b_m);
    scratch->candidate_known[slot] = 1;
  }
  return c;
}

// Gathers the triangles whose own box lies within limit2 of the box of the capsule's axis (the
// box-box bound, nodes and triangles alike) into the candidate arrays, scratch->heap[slot] holding
// each one's key: a lower bound of its squared distance (the larger of the box-box and plane
// bounds, made safe against round-off); those whose key exceeds limit2 are left out. On the way
// it runs the first search (every triangle allowed): nearer child first, a candidate's exact
// distance computed only while its key does not exceed the best so far, so `*first` is the
// candidate with the smallest (squared distance, triangle index) within reach2, or -1. Returns
// false when the candidates overflow the scratch.
bool GatherCandidates(const TriangleMesh& mesh, const TriangleBvh& bvh, const Capsule& capsule,
                      double reach2, double limit2, CapsuleQueryScratch* scratch,
                      int* num_candidates, int* first) {
  *num_candidates = 0;
  *first = -1;
  const std::vector<TriangleBvhNode>& nodes = bvh.nodes();
  if (nodes.empty()) return true;
  const std::vector<int>& order = bvh.triangle_order();
  const std::vector<Eigen::Vector3d>& tri_lower = bvh.triangle_lower_m();
  const std::vector<Eigen::Vector3d>& tri_upper = bvh.triangle_upper_m();
  const Eigen::Vector3d& a = capsule.a_m;
  const Eigen::Vector3d& b = capsule.b_m;
  const Eigen::Vector3d seg_lower = a.cwiseMin(b), seg_upper = a.cwiseMax(b);
  auto box_bound2 = [&](const Eigen::Vector3d& lower, const Eigen::Vector3d& upper) {
    return internal::BoxBoxDistanceSquared(seg_lower, seg_upper, lower, upper);
  };
  const int capacity = static_cast<int>(scratch->heap.size());
  CapsuleQueryCandidate* keys = scratch->heap.data();
  double best2 = reach2;
  int best = -1, best_triangle = -1;
  int n = 0;
  int stack[TriangleBvh::kMaxDepth + 1];
  int top = 0;
  if (box_bound2(nodes[0].lower_m, nodes[0].upper_m) > limit2) return true;
  stack[top++] = 0;
  while (top > 0) {
    const int index = stack[--top];
    const TriangleBvhNode& node = nodes[index];
    if (node.count == 0) {
      // The farther child pushed first, so the nearer one is popped next.
      const int left = index + 1, right = node.first;
      const double dl = box_bound2(nodes[left].lower_m, nodes[left].upper_m);
      const double dr = box_bound2(nodes[right].lower_m, nodes[right].upper_m);
      const bool left_nearer = dl <= dr;
      if ((left_nearer ? dr : dl) <= limit2) stack[top++] = left_nearer ? right : left;
      if ((left_nearer ? dl : dr) <= limit2) stack[top++] = left_nearer ? left : right;
      continue;
    }
    for (int i = node.first; i < node.first + node.count; ++i) {
      const double box2 = box_bound2(tri_lower[i], tri_upper[i]);
      if (box2 > limit2) continue;
      const int t = order[i];
      const double key2 = internal::RoundOffSafeBound2(std::max(box2, PlaneBound2(mesh, t, a, b)));
      if (key2 > limit2) continue;
      if (n >= capacity) return false;
      keys[n] = CapsuleQueryCandidate{key2, t, n, 0};
      scratch->candidate_triangles[n] = t;
      scratch->candidate_known[n] = 0;
      if (key2 <= best2) {
        const SegmentTriangleClosest& c = CandidateClosest(mesh, capsule, n, scratch);
        const double d2 = c.distance_m * c.distance_m;
        if (d2 <= reach2 && (best < 0 || d2 < best2 || (d2 == best2 && t < best_triangle))) {
          best2 = d2;
          best = n;
          best_triangle = t;
        }
      }
      ++n;
    }
  }
  *num_candidates = n;
  *first = best;
  return true;
}

// The heap of the later searches, built when the second search starts: the candidates still
// allowed, keyed by their exact squared distance where it is known (those beyond reach2 left out)
// and by their bound otherwise. Compacts scratch->heap in place (an entry only moves down) and
// returns its size.
template <typename Allowed>
int BuildHeap(double reach2, int num_candidates, Allowed&& allowed, CapsuleQueryScratch* scratch) {
  CapsuleQueryCandidate* heap = scratch->heap.data();
  int size = 0;
  for (int slot = 0; slot < num_candidates; ++slot) {
    if (!allowed(heap[slot].triangle)) continue;
    double key2 = heap[slot].key2;
    int exact = 0;
    if (scratch->candidate_known[slot]) {
      const double d = scratch->candidate_closest[slot].distance_m;
      key2 = d * d;
      exact = 1;
      if (key2 > reach2) continue;
    }
    CapsuleQueryCandidate& entry = heap[size++];
    entry.triangle = heap[slot].triangle;
    entry.slot = slot;
    entry.key2 = key2;
    entry.exact = exact;
  }
  std::make_heap(heap, heap + size, CandidateAfter());
  return size;
}

// FindClosestTriangleIf<true>(mesh, a, b, sqrt(reach2), allowed) on the heap: the allowed
// candidate with the smallest (squared distance, triangle index) within reach2, or -1. Best first:
// the top is taken when its key is its exact distance (every other key is a lower bound of its
// own, so none can come before it); a top keyed by a bound gets its exact distance and goes back.
// The set of allowed triangles only shrinks from one search of a query to the next (rejected
// triangles and excluded cones only grow), so a candidate that fails the predicate or lies beyond
// reach leaves the heap for the rest of the query; the one returned stays on top for the next
// search to test again (an accepted triangle may be allowed there, and is then rejected as a
// repeat, as in the separate searches).
template <typename Allowed>
int HeapSearch(const TriangleMesh& mesh, const Capsule& capsule, double reach2, Allowed&& allowed,
               CapsuleQueryScratch* scratch, int* heap_size) {
  CapsuleQueryCandidate* heap = scratch->heap.data();
  while (*heap_size > 0) {
    CapsuleQueryCandidate& top = heap[0];
    if (top.key2 > reach2) {
      *heap_size = 0;  // every key is above reach2, so is every distance
      return -1;
    }
    if (!allowed(top.triangle)) {
      std::pop_heap(heap, heap + (*heap_size)--, CandidateAfter());
      continue;
    }
    if (top.exact) return top.slot;
    const SegmentTriangleClosest& c = CandidateClosest(mesh, capsule, top.slot, scratch);
    const double d2 = c.distance_m * c.distance_m;
    std::pop_heap(heap, heap + *heap_size, CandidateAfter());
    if (d2 > reach2) {
      --*heap_size;
      continue;
    }
    CapsuleQueryCandidate& back = heap[*heap_size - 1];
    back.key2 = d2;
    back.exact = 1;
    std::push_heap(heap, heap + *heap_size, CandidateAfter());
  }
  return -1;
}

// Drops from the heap every candidate whose face normal lies within kSeparateNormalAngleRad of
// `normal` (a newly kept contact's: those triangles are excluded from every later search), in one
// pass and one re-heapify rather than one pop each as they come to the top.
void ExcludeCone(const TriangleMesh& mesh, const Eigen::Vector3d& normal,
                 CapsuleQueryScratch* scratch, int* heap_size) {
  CapsuleQueryCandidate* heap = scratch->heap.data();
  int size = 0;
  for (int i = 0; i < *heap_size; ++i) {
    if (!(mesh.face_normals[heap[i].triangle].dot(normal) > kSeparateNormalCos)) {
      heap[size++] = heap[i];
    }
  }
  if (size == *heap_size) return;
  *heap_size = size;
  std::make_heap(heap, heap + size, CandidateAfter());
}

}  // namespace

int QueryCapsuleMeshFeatures(const TriangleMesh& mesh, const TriangleBvh& bvh,
                             const Capsule& capsule, const CapsuleQueryOptions& options,
                             CapsuleQueryScratch* scratch, int max_contacts, ContactPoint* out,
                             int* count, int* overflow) {
  *count = 0;
  if (overflow != nullptr) *overflow = 0;
  if (scratch->triangles.empty()) return 0;
  const double reach = std::max(capsule.radius_a_m, capsule.radius_b_m) + options.margin_m;
  const double reach2 = reach * reach;

  // Gather the candidates once, with the bound widened by far more than round-off (relative
  // 1e-9, absolute 1e-12 m): the searches test reach themselves, and the widening guarantees that
  // every triangle through a candidate's closest point (distance <= reach) is gathered for the
  // local-minimum test. Too many triangles in reach: the separate searches (same results).
  const double limit = reach * (1.0 + 1e-9) + 1e-12;
  const std::size_t capacity = scratch->heap.size();
  int num_candidates = 0, first = -1;
  if (scratch->candidate_triangles.size() != capacity ||
      scratch->candidate_closest.size() != capacity ||
      scratch->candidate_known.size() != capacity ||
      !GatherCandidates(mesh, bvh, capsule, reach2, limit * limit, scratch, &num_candidates,
                        &first)) {
    return internal::QueryCapsuleMeshFeaturesReference(mesh, bvh, capsule, options, scratch,
                                                       max_contacts, out, count, overflow);
  }
  int heap_size = -1;  // the heap is built when the second search starts

  // Contacts kept so far (their normals define the excluded cones) and triangles rejected, as in
  // the reference.
  Eigen::Vector3d kept_normals[kMaxFeatureQueries];
  int rejected[kMaxFeatureQueries];
  int num_kept_normals = 0, num_rejected = 0;
  auto allowed = [&](int t) {
    for (int r = 0; r < num_rejected; ++r) {
      if (rejected[r] == t) return false;
    }
    const Eigen::Vector3d& n = mesh.face_normals[t];
    for (int k = 0; k < num_kept_normals; ++k) {
      if (n.dot(kept_normals[k]) > kSeparateNormalCos) return false;
    }
    return true;
  };

  int kept = 0, written = 0;
  for (int query = 0; query < kMaxFeatureQueries; ++query) {
    // 1. The closest allowed triangle within reach (the gather's search first, then the heap's).
    int slot = first;
    if (query > 0) {
      if (heap_size < 0) heap_size = BuildHeap(reach2, num_candidates, allowed, scratch);
      slot = HeapSearch(mesh, capsule, reach2, allowed, scratch, &heap_size);
    }
    if (slot < 0) break;
    const int tri = scratch->candidate_triangles[slot];
    const SegmentTriangleClosest closest = scratch->candidate_closest[slot];
    const ContactPoint ci = ContactFromClosest(mesh, tri, capsule, closest);
    // 3 (first, since it is cheap; the order of the tests does not change which candidates are
    //    rejected). Depth and side.
    bool reject = !(ci.penetration_depth_m > -options.margin_m) ||
                  (options.one_sided && ci.signed_distance_m < 0.0);
    // 2. A local minimum: no triangle through its edge or vertex is closer. Those triangles
    //    contain the closest point, at distance <= reach, so they are among the gathered ones.
    if (!reject && ci.feature != TriangleFeature::kFace) {
      const Eigen::Vector3i& ti = mesh.triangles[tri];
      for (int j = 0; j < num_candidates && !reject; ++j) {
        const int other = scratch->candidate_triangles[j];
        if (other == tri || !SharesFeature(ti, ci.feature, ci.feature_index, mesh.triangles[other])) {
          continue;
        }
        const SegmentTriangleClosest& co = CandidateClosest(mesh, capsule, j, scratch);
        reject = co.distance_m < ci.distance_m - kDominanceToleranceM;
      }
    }
    // 3. Distinctness.
    for (int k = 0; k < written && !reject; ++k) reject = SameFeature(out[k], ci);
    if (reject) {
      rejected[num_rejected++] = tri;
      continue;
    }
    if (written < max_contacts) out[written++] = ci;
    ++kept;
    kept_normals[num_kept_normals++] = ci.normal;
    if (written >= max_contacts) break;
    if (heap_size >= 0) ExcludeCone(mesh, ci.normal, scratch, &heap_size);
  }
  *count = written;
  return kept;
}

}  // namespace pliant::core
