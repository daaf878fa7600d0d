#pragma once
/// \file capsule_mesh_query.h
/// Narrow phase: a rod element as a tapered capsule (segment a-b, radius varying linearly from r_a at
/// a to r_b at b) against a triangle mesh.
///
/// Closest points of a segment and a triangle follow Ericson, "Real-Time Collision Detection" (2005):
/// if the segment crosses the triangle (5.3.6-style plane crossing plus barycentric inside test) the
/// distance is 0 at the crossing; otherwise the closest pair is the best of the two endpoints against
/// the triangle (5.1.5, ClosestPtPointTriangle) and the segment against the three edges (5.1.9,
/// ClosestPtSegmentSegment). That is exact: the distance of two disjoint convex polytopes is attained
/// on a pair of features of which one is a vertex or both are edges.
///
/// Contact normal rule (continuity across edges and vertices). With c the closest point on the mesh,
/// x the closest point on the segment, d = |x - c| and N the angle-weighted pseudo-normal of the
/// feature (face, edge or vertex) holding c:
///  - d > kTouchDistanceM: normal = s (x - c) / d with s = sign((x - c) . N) (Baerentzen & Aanaes
///    2005: s < 0 means x is inside a closed mesh); the normal points from the mesh to the side the
///    rod must go to leave it, and signed distance = s d. Since x - c moves continuously (the
///    difference of the closest points of two convex sets is 1-Lipschitz in a translation of one of
///    them), a translation by delta changes the normal by at most 2 |delta| / d while the closest
///    feature stays on one convex part of the surface.
///  - d <= kTouchDistanceM (the axis touches or crosses the surface): normal = N, and the signed
///    distance is that of the segment end point deepest behind the plane through c with normal N
///    (0 when neither end is behind it); the contact point moves to that end point. This continues
///    the closest-point depth of the end point through the surface (an end point at s > 0 in front
///    gives depth r - s by the first rule, at s < 0 behind the plane depth r - s by this one), so a
///    rod pushed end-on into a face feels K (r + depth) rather than a force capped at K r. The
///    normal can change between the pseudo-normals of adjacent features, by at most half the
///    dihedral angle of the edge; on a flat patch all of them agree.
/// Penetration depth = radius(t) - signed distance, with radius(t) = (1 - t) r_a + t r_b at the
/// closest parameter t. This is the capsule's exact depth for equal radii; for a tapered capsule the
/// deepest point may lie elsewhere on the segment and the depth is low by at most |r_b - r_a|.
///
/// Contacts per query. QueryCapsuleMesh reports the single closest feature of the mesh (found
/// through the BVH), one contact at most. QueryCapsuleMeshFeatures reports the distinct *local*
/// closest features that face different ways, so a rod in a groove or a canal gets one contact
/// per wall, by a few pruned closest-triangle searches instead of a scan of every triangle in reach:
///  1. The closest allowed triangle within reach = max(r_a, r_b) + margin of the axis
///     (TriangleBvh::FindClosestTriangleIf). The first search allows every triangle and finds the
///     global closest feature. Later searches exclude rejected triangles and every triangle whose
///     face normal lies within kSeparateNormalAngleRad of a kept contact's normal.
///  2. Local minimum: the distance of the segment to one triangle is a convex function, so every
///     local minimum of the distance to the surface is some triangle's minimum; that minimum (x, c)
///     is a local minimum of the whole surface iff no other triangle containing c comes closer
///     (a closer triangle through c gives a descent direction from c). A candidate whose c lies on
///     an edge or a vertex is rejected when a triangle sharing that edge (both vertex indices) or
///     vertex (its index) is closer by more than kDominanceToleranceM (the triangles through c come
///     from a point query of radius kDuplicatePointM). This needs a welded mesh, as the
///     pseudo-normals already do (triangle_mesh.h).
///  3. Distinct: a candidate that repeats a kept contact (both closest points within
///     kDuplicatePointM, or the same tangent plane: normals within kDuplicateAngleRad and mesh
///     points within kDuplicatePlaneM) is rejected, as is one not deep enough (penetration <=
///     -margin) or behind a one-sided surface.
/// At most kMaxFeatureQueries searches per call. A capsule sliding over a convex edge gives one
/// contact, on a flat grid one per element, in a V-groove whose wall normals differ by more than
/// kSeparateNormalAngleRad two. Cost: each search is pruned by the best distance, so a query
/// examines few triangles exactly (it grew with the triangles in reach when every candidate was
/// examined: 1.2 ms per element on a 1M-triangle torus, against tens of microseconds now). Inside
/// a tube, though, every wall triangle is within reach and the predicate cannot prune a BVH node,
/// so each of the searches walks them all again. The query therefore gathers the triangles in reach
/// once (one BVH walk on the box-box bound), each keyed by a lower bound of its distance (the
/// box-box and plane bounds, made safe against round-off: triangle_bvh.h, RoundOffSafeBound2), and
/// runs the first search during that walk (nearer child first, exact closest points only while the
/// key is below the best so far). The later searches share one heap of the candidates still
/// allowed, built when the second search starts: a top keyed by its exact distance is the answer,
/// a top keyed by a bound gets its exact distance and goes back, and a kept contact's cone leaves
/// the heap in one pass. Each triangle's exact closest points are computed once, on first use.
/// Ties: every search returns the allowed triangle with the smallest (squared distance, triangle
/// index) within reach, an order no traversal changes, and the separate BVH searches
/// (internal::QueryCapsuleMeshFeaturesReference, FindClosestTriangleIf<true>) use the same rule, so
/// the results equal theirs to the bit (tests/core/capsule_mesh_query_test.cpp, a grid with many
/// exact ties among them); the reference is also the fallback when the triangles in reach overflow
/// the scratch. The triangles sharing a candidate's edge or vertex (the local-minimum test) are
/// taken from the candidates. Measured (canal_niti, co-rotational, 20 elements, exact path; a
/// median element query in the canal's tight part gathers 559 candidates, computes 34 exact
/// distances and runs all 8 searches): the
/// collision's p99 777 -> 464 us and the tick's 874 -> 553 us in pliant_bench tick (medians of 3,
/// docs/PERFORMANCE.md), against the replayed record of the traversal this replaced (one unpruned
/// walk with the exact segment-box distance of every node in reach, then each search replayed
/// over the record). That record broke ties in tree
/// order; the tie rule changed which of two triangles at one distance (a shared edge or vertex)
/// names a contact, so the shipped traces changed at the last bit (the 5 scenario goldens that
/// moved were re-recorded, scores within 1.6 points).
/// Limits: two local minima whose normals differ by less than kSeparateNormalAngleRad (a rod
/// across two parallel ridges) give one contact, the closer; a triangle's status (excluded or
/// not) depends on the kept normals, so in a groove whose walls differ by about that angle a
/// second contact can appear or vanish at non-zero depth. Near a concave edge whose two walls both
/// reach the axis, the two contacts become one (the edge's pseudo-normal) only when the axis
/// touches the edge, so the summed force can step there; an element lying exactly parallel to a
/// flat patch gets one contact at one of its equidistant points, not at the middle of the overlap.
/// Alternative rejected: examining every triangle in reach (exact for any number of minima but
/// quadratic in the triangles in reach, which grow with mesh density), and the deepest contact per
/// connected patch (needs adjacency in the model).

#include <Eigen/Core>
#include <vector>

#include "pliant/core/triangle_mesh.h"

namespace pliant::core {

class TriangleBvh;

/// Distance (m) below which a segment counts as touching the surface and the feature pseudo-normal
/// replaces the direction x - c. 1e-12 m is a million times below the smallest dental radius (10 um)
/// and far above round-off of millimetre coordinates (~1e-19 m).
constexpr double kTouchDistanceM = 1e-12;

/// Which feature of a triangle holds a closest point.
enum class TriangleFeature {
  kFace,    ///< interior of the triangle.
  kEdge,    ///< interior of edge k, from corner k to corner (k + 1) mod 3.
  kVertex,  ///< corner k.
};

/// Closest points of a segment p-q and a triangle.
struct SegmentTriangleClosest {
  Eigen::Vector3d point_on_triangle_m = Eigen::Vector3d::Zero();  ///< closest point on the triangle (m).
  Eigen::Vector3d point_on_segment_m = Eigen::Vector3d::Zero();   ///< closest point on the segment (m).
  double segment_t = 0.0;   ///< point_on_segment = p + segment_t (q - p), segment_t in [0, 1].
  double distance_m = 0.0;  ///< |point_on_segment - point_on_triangle| (m), >= 0.
  TriangleFeature feature = TriangleFeature::kFace;  ///< feature holding point_on_triangle.
  int feature_index = 0;  ///< kEdge: edge 0..2; kVertex: corner 0..2; kFace: 0.
};

/// Exact closest points of segment p-q (m) and triangle a, b, c (m, non-degenerate). A segment that
/// crosses or touches the triangle gives distance 0 and the crossing point on both. A degenerate
/// segment (p == q) is a point query with segment_t = 0.
SegmentTriangleClosest ClosestSegmentTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& q,
                                              const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                              const Eigen::Vector3d& c);

/// Closest points of segment p-q and triangle `triangle` of `mesh`.
SegmentTriangleClosest ClosestSegmentMeshTriangle(const TriangleMesh& mesh, int triangle,
                                                  const Eigen::Vector3d& p,
                                                  const Eigen::Vector3d& q);

/// The angle-weighted pseudo-normal (unit) of the feature `feature`/`feature_index` of `triangle`.
/// Requires ComputeMeshNormals to have run on `mesh`.
Eigen::Vector3d FeaturePseudoNormal(const TriangleMesh& mesh, int triangle,
                                    TriangleFeature feature, int feature_index);

/// A tapered capsule: the segment a-b swept by a sphere of radius (1 - t) radius_a + t radius_b.
struct Capsule {
  Eigen::Vector3d a_m = Eigen::Vector3d::Zero();  ///< segment start (m).
  Eigen::Vector3d b_m = Eigen::Vector3d::Zero();  ///< segment end (m).
  double radius_a_m = 0.0;  ///< radius at a (m), >= 0.
  double radius_b_m = 0.0;  ///< radius at b (m), >= 0.
};

/// One capsule-mesh contact (see the file comment for the normal rule).
struct ContactPoint {
  Eigen::Vector3d point_on_mesh_m = Eigen::Vector3d::Zero();     ///< closest point on the mesh (m).
  Eigen::Vector3d point_on_segment_m = Eigen::Vector3d::Zero();  ///< closest point on the axis (m).
  /// Parameter of point_on_segment along a-b, in [0, 1]; arc length = s_a + segment_t |b - a|.
  double segment_t = 0.0;
  double distance_m = 0.0;         ///< unsigned axis-to-surface distance (m), >= 0.
  double signed_distance_m = 0.0;  ///< distance_m, negative when the axis point is inside (m).
  double penetration_depth_m = 0.0;  ///< radius(segment_t) - signed_distance_m (m), > 0 in contact.
  /// Unit contact normal: the direction in which the rod leaves the mesh (dimensionless).
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  int triangle = -1;  ///< index of the triangle holding point_on_mesh.
  TriangleFeature feature = TriangleFeature::kFace;  ///< feature of `triangle` holding the point.
  int feature_index = 0;  ///< edge or corner 0..2 of `triangle` (0 for kFace).
};

/// Contact of `capsule` with triangle `triangle` of `mesh` by the normal rule of this file, whether or
/// not it penetrates (penetration_depth_m may be <= 0).
ContactPoint CapsuleTriangleContact(const TriangleMesh& mesh, int triangle, const Capsule& capsule);

/// The closest feature of `mesh` to the capsule's axis within max(radius_a, radius_b), as one contact
/// when its penetration depth is > 0. Writes min(found, max_contacts) contacts to `out` (capacity
/// max_contacts >= 0) and that number to `*count`; returns the number found (0 or 1), so a return
/// above max_contacts means the buffer was too small. Allocates nothing. `bvh` must be built from
/// `mesh`, and the mesh's normals computed.
int QueryCapsuleMesh(const TriangleMesh& mesh, const TriangleBvh& bvh, const Capsule& capsule,
                     int max_contacts, ContactPoint* out, int* count);

/// Distance (m) by which another triangle through a candidate's closest point must be closer to
/// drop the candidate as not a local minimum. Far above the round-off of a distance in
/// metre-scale coordinates (~1e-16 m) and small enough that a candidate kept by a near-tie lies
/// within kDuplicatePointM or kDuplicateAngleRad of the true minimum (file comment, step 3): the
/// two closest points then differ by about sqrt(2 d kDominanceToleranceM) and the normals by
/// sqrt(2 kDominanceToleranceM / d), for any distance d up to 0.5 mm and down to 0.2 um
/// respectively.
constexpr double kDominanceToleranceM = 1e-15;
/// Most closest-triangle searches of one QueryCapsuleMeshFeatures call (kept + rejected).
constexpr int kMaxFeatureQueries = 8;
/// Later searches skip triangles whose face normal is within this angle (rad) of a kept contact's
/// normal (45 degrees): the walls of a groove or canal differ by more, the facets of one smooth
/// patch under a 1 mm element by less.
constexpr double kSeparateNormalAngleRad = 0.7853981633974483;
/// cos(kSeparateNormalAngleRad).
constexpr double kSeparateNormalCos = 0.7071067811865476;
/// Two contacts with both closest points this close (m) are one feature.
constexpr double kDuplicatePointM = 1e-9;
/// Two contacts whose normals differ by less than this angle (rad) and whose mesh points lie in
/// one plane (kDuplicatePlaneM) are one feature. Facets of anatomy meshes differ by far more
/// (> 1e-2 rad); 1e-4 rad changes a contact force's direction by 0.01 %.
constexpr double kDuplicateAngleRad = 1e-4;
/// Off-plane distance (m) below which two mesh points count as lying in one tangent plane.
constexpr double kDuplicatePlaneM = 1e-9;

/// Options of QueryCapsuleMeshFeatures.
struct CapsuleQueryOptions {
  /// Also report contacts down to penetration depth -margin_m (m), >= 0 (near contacts).
  double margin_m = 0.0;
  /// Open surface: drop contacts whose axis point lies behind the surface (signed distance < 0),
  /// so contact comes only from the side the face normals point to.
  bool one_sided = false;
};

/// One candidate triangle of QueryCapsuleMeshFeatures (file comment, "Cost"): an entry of the heap
/// its closest-triangle searches share. Internal to the query; it lives in the scratch so that the
/// query allocates nothing.
struct CapsuleQueryCandidate {
  /// A lower bound of the squared axis-triangle distance (m^2): the box-box and plane bounds made
  /// safe against round-off, or (exact = 1) the squared distance itself.
  double key2 = 0.0;
  int triangle = -1;  ///< the triangle (ties of key2 go to the lower index).
  int slot = -1;      ///< its entry in the candidate arrays.
  /// 1 once key2 is the exact squared distance. Not the same as the candidate's closest points
  /// being known: the local-minimum test computes them for a candidate still keyed by its bound.
  int exact = 0;
};

/// Default capacity of the gathered candidates (triangles within reach of one element). A
/// 1.25 mm element of the NiTi file (20 elements) in the 21,504-triangle procedural canal tooth
/// (canal_niti) gathers up to 987 (median 556 over the queries with any; pliant run canal_niti,
/// 20 elements, co-rotational, the scripted stylus).
constexpr int kDefaultCandidateTriangles = 2048;

/// Fixed-capacity buffers of QueryCapsuleMeshFeatures, sized once by Reserve (the only call that
/// allocates); a query uses their sizes as capacities.
struct CapsuleQueryScratch {
  std::vector<int> triangles;  ///< triangles through one closest point (the local-minimum test).
  /// The searches' heap of the triangles within reach (max_candidates entries).
  std::vector<CapsuleQueryCandidate> heap;
  std::vector<int> candidate_triangles;  ///< triangle of each candidate (max_candidates).
  /// Closest points of the capsule's axis and each candidate, computed on first use (max_candidates).
  std::vector<SegmentTriangleClosest> candidate_closest;
  std::vector<unsigned char> candidate_known;  ///< 1 once candidate_closest holds the entry.
  /// Room for `max_triangles` (>= 1) triangles through a point (a vertex's valence is far lower)
  /// and `max_candidates` (>= 0) triangles within reach of one element; a query with more falls back
  /// to separate BVH searches, with the same results. Allocates.
  void Reserve(int max_triangles, int max_candidates = kDefaultCandidateTriangles);
};

/// The distinct local closest features of `mesh` to `capsule` with penetration depth > -margin
/// (file comment: searches, local minima, distinct features), the global closest first, so out[0]
/// is QueryCapsuleMesh's contact when that one penetrates. Writes min(found, max_contacts)
/// contacts to `out` (capacity max_contacts >= 1) and that number to `*count`, and returns the
/// number found (the search stops once max_contacts are written). When the triangles in reach
/// exceed the scratch's candidate capacity the query runs the separate searches, whose point query
/// keeps at most scratch->triangles.size() triangles through a closest point: the ones beyond it
/// are not examined and their number goes to `*overflow` (may be null; 0 otherwise).
/// Allocates nothing. `bvh` must be built from `mesh`, the mesh's normals computed.
int QueryCapsuleMeshFeatures(const TriangleMesh& mesh, const TriangleBvh& bvh,
                             const Capsule& capsule, const CapsuleQueryOptions& options,
                             CapsuleQueryScratch* scratch, int max_contacts, ContactPoint* out,
                             int* count, int* overflow);

namespace internal {

/// QueryCapsuleMeshFeatures by up to kMaxFeatureQueries separate pruned BVH searches
/// (FindClosestTriangleIf<true>), without the gathered candidates; same contract and same results. The
/// query's fallback when the triangles in reach overflow the scratch, and the tests' reference.
/// Uses only scratch->triangles. Allocates nothing.
int QueryCapsuleMeshFeaturesReference(const TriangleMesh& mesh, const TriangleBvh& bvh,
                                      const Capsule& capsule, const CapsuleQueryOptions& options,
                                      CapsuleQueryScratch* scratch, int max_contacts,
                                      ContactPoint* out, int* count, int* overflow);

}  // namespace internal

}  // namespace pliant::core
