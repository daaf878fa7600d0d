#pragma once
/// \file rod_collision.h
/// Rod-against-scene collision for one tick: broad phase over objects (bounding spheres, as in the
/// seed), then per element capsule a BVH query of the object's triangles, giving up to
/// max_contacts_per_element contacts per (element, object) with closest features, penetration
/// depth, contact point on the rod (arc length) and a normal that varies continuously across
/// triangle edges and vertices (capsule_mesh_query.h). Temporal coherence between ticks keeps a
/// contact on the side it entered from (thin walls) and gives each persisting contact a stable key
/// (friction anchors in the contact solver); a swept test between last tick's and this tick's
/// element positions catches an element that crossed a surface within one tick (no tunnelling).
///
/// Model and state: CollisionBody is model data (built once per mesh); RodCollider holds the state
/// carried between ticks (previous node positions and object poses, last contacts in their
/// object's frame). Collide allocates nothing.
///
/// Design note. One tick, per object the rod's sphere reaches, per element whose capsule's sphere
/// reaches the object's (or that had a contact with it last tick):
///  1. The element's nodes go into the object frame (world <- object pose inverted): the mesh,
///     its BVH and its normals are never transformed. Contacts go back to the world at the end.
///  2. Narrow phase: QueryCapsuleMeshFeatures, every distinct local closest feature with depth
///     > -margin (one-sided for open surfaces).
///  3. Matching: each of last tick's contacts of this (object, element) takes the nearest feature
///     on its side (normal dot last normal > 0) whose mesh point lies within match radius =
///     element length + node displacement since last tick + max radius + margin of last tick's
///     (greedy in last tick's order). A matched feature keeps last tick's key.
///  4. Coherence (thin walls): a contact of last tick that penetrated (depth > 0) and found no
///     feature on its side (its wall's near face went out of reach, or only the far face is left)
///     persists as the entry-side plane through last tick's mesh point with last tick's normal,
///     measured at last tick's segment_t: depth = radius - (x - p).n, flag `persisted`, same key.
///     It lasts while depth > -margin and the projection of x on the plane stays within reach of
///     the mesh (the rod has not slid off the wall sideways). The rejected alternative, letting the
///     nearest face win as the seed does, pops a rod through a 1 mm wall once its axis passes the
///     mid-plane. A feature that a penetrating contact of last tick matches on its own plane
///     (normals within kDuplicateAngleRad, mesh point within kDuplicatePlaneM of that plane) but
///     with its axis point behind it (signed distance <= 0) measures its depth at the axis point
///     nearest the face, which underestimates the half-space depth once the element is wholly
///     behind the face (crossing it, capsule_mesh_query.h measures the deeper end): the plane
///     contact above replaces it when deeper (flag `persisted`, same key). Without it a rod driven
///     through a wall at 30 degrees lost two thirds of its tip contact's depth (1.5 mm to 0.33 mm)
///     the tick its last element passed wholly behind the near face.
///  5. Swept test (anti-tunnelling): for an (object, element) without a penetrating contact last
///     tick, the paths of points spaced <= 2 r along the axis (the nodes included; at most
///     kMaxSweptSamples) from last tick's to this tick's position are tested against the
///     triangles (FindTrianglesNearSegment with radius 0, then an exact crossing test). The
///     earliest front-to-back crossing (outside to inside of a closed mesh, front to back of an
///     open surface) acts as a contact of last tick on the crossed face's plane with the face
///     normal: a feature on its side takes its place (3), otherwise the plane contact of (4) with
///     depth = radius + distance past the plane; flag `swept`, new key.
///  6. The remaining features, nearest first, are new contacts (new keys) unless they repeat an
///     accepted contact of this (object, element) (same closest pair or tangent plane, as in
///     capsule_mesh_query.h) or contradict one: a normal opposing (dot < 0) a persisted or swept
///     contact, or a feature with its axis point inside (signed distance <= 0) opposing an accepted
///     contact that is also inside (the far face of a wall the axis is in).
///  7. Node contacts: a rod node belongs to two elements, and both capsules' queries can find it
///     as their closest point (a kinked rod's lowest node on a flat patch, a node over an edge),
///     while just off such a stretch one element finds the node (its end, t = 0 or 1) and the
///     other an interior point a little past it, slightly deeper: two penalty springs where the
///     surface has one local closest point, so the stiffness jumps from K to 2K on and off a node.
///     The rule is one spring per local minimum of the distance along the rod (as within one
///     element), applied to the end contacts at node e of elements e - 1 and e:
///     a. Coincident: an end contact of e whose axis point and mesh point lie within
///        kNodeMergeRelTolerance r (r the capsule radius at the node) of those of an end contact of
///        e - 1 at node e, normals within kNodeMergeAngleRad, is the same contact: one is kept
///        (stats merged_node_contacts), the one whose key persists from last tick; of two
///        persisting keys the older (smaller); of two new ones e - 1's. The node is then a local
///        minimum from both sides, so the kept contact is exempt from (b).
///     b. Redundant: an end contact at node e, not swept or persisted, is dropped (stats
///        redundant_node_contacts) when the other element has a contact with the same object
///        whose axis point is interior (farther than the merge distance from both its nodes),
///        whose normal is within kNodeRedundantAngleRad (45 degrees) and whose depth exceeds the
///        end contact's by more than s^2 / (2 kNodeFlatRadiusM) - kNodeDepthRelTolerance r, s the
///        axis distance from the node: the distance then keeps falling from the node into the
///        other element, so the node is not a local minimum along the rod. A new interior contact
///        takes the dropped one's persisting key.
///     Continuity: as the interior contact slides onto the node its depth tends to the node's
///     from above (by s^2 / 2R on a surface of curvature radius R < kNodeFlatRadiusM) and its
///     point and normal to the end contact's, and at the node the two coincide (a): the count
///     stays one through the node, and the contact keeps one key. Not dropped: an end contact
///     against the neighbour's end contact at that element's other node (a tilted rod lying on a
///     surface keeps one spring per touching node); one against an interior contact of equal
///     depth (an element parallel to a flat face: excess 0 against s^2 / 2 m, so both node
///     springs stay); swept and persisted contacts (they carry the entry side of a thin wall:
///     dropping one forgets it). The tolerance below round-off level is what separates a flat
///     face from a curved one; a surface flatter than kNodeFlatRadiusM keeps both springs (the
///     old 2K near a node). The merge and (b) for e's own end contacts are decided when the
///     contact is accepted, so a dropped contact takes no place among max_contacts_per_element;
///     (b) for e - 1's end contacts is decided once e's contacts are known and frees that one's
///     place in the tick's list (e - 1's own per-element count was already spent). The
///     consistent load mapping gives the same nodal load for t = 1 of e - 1 and t = 0 of e, so
///     which of two coincident contacts is kept does not change the force.
///  8. Capacities: max_contacts_per_element per (object, element), max_contacts per tick; what does
///     not fit is counted (dropped_element_contacts, dropped_contacts).
///  9. Force shading (RodCollisionOptions::force_shading, off by default; Morgenbesser &
///     Srinivasan 1996, "Force shading for haptic shape perception"): the contacts of steps 2-6
///     that the query found (not swept, not persisted) are written on the shaded plane through
///     their mesh point c: normal n_s = ShadedContactNormal (the vertex pseudo-normals of the
///     triangle's smooth corners, its face normal at sharp ones, interpolated at c's barycentric
///     coordinates), depth r(t) - n_s . (x - c); both solvers hold that plane for the tick. Why it
///     was tried: a tick's contact plane is fixed while the rod moves on it, and the exact normal
///     is constant on a facet and turns by the dihedral angle at an edge. In vessel_probe
///     (co-rotational, 20 elements) a probe tip pressed into a 7.5-degree crease of the vessel
///     wall found one facet's plane at one tick, slid across the crease along it (+-20 um), and
///     found the other facet's at the next, every tick; 4 122 of the 4 154 ticks that ran
///     recovery iterations were ticks in which a contact changed triangle. n_s is continuous
///     across an edge between smooth vertices, so the crease's two planes agree but for the
///     normal's change over the slide. A smooth vertex has every face within
///     kSmoothVertexAngleRad of its pseudo-normal (any two within the query's one-patch angle);
///     at a sharp vertex the face normal is kept, and an edge or vertex feature with a sharp end
///     keeps the exact rule, so box edges, cusps and cavity margins are unchanged, as is a flat
///     patch (to round-off). Not shaded: field contacts (their normal is the interpolated
///     gradient already), persisted planes (they keep the entry side) and swept contacts.
///     Measured (pliant run, every shipped scene x both models x 10/20/50 elements, 38 runs; docs/
///     PERFORMANCE.md): recovery ticks 28 775 -> 7 213, canal_niti's peak force at 20 elements
///     co-rotational 0.78 -> 0.42 N and its two faults gone; but vessel_probe co-rotational gains
///     an implausible-force fault at 10, 20 and 50 elements (a guidewire whose recovery moved it
///     a millimetre into walls the tick had not collided), the intermediate model between
///     collisions loses accuracy (a shaded plane kept for k ticks drifts off the facet it stands
///     on: ToolStep.CollideEveryTradesForceErrorForCollisionCalls fails), and the normal turns
///     faster than the exact rule's 2 |delta| / d bound near a vertex. Hence off until those are
///     solved. Rejected alternatives: a second contact at a concave crease (the query's one-patch
///     rule merges facets within 45 degrees, as it must on a finely meshed curved wall);
///     re-querying the mesh at every Newton iterate (a collision per iteration, and Newton then
///     cycles between the facets across the crease).
/// Continuity: a contact of (2) appears at depth -margin (0 with no margin) and its normal obeys
/// the bound of capsule_mesh_query.h; a persisted plane continues the depth of the flat face it
/// left. Limits: the sideways sweep is sampled, so a feature narrower than the sample spacing (2 r)
/// along the axis that passes between two samples within one tick is missed; a one-sided surface
/// gives a contact as soon as the axis comes in front of it (a rod passing around an open edge from
/// behind gets its contact at once, at depth up to r); a contact whose normal would turn by more
/// than 90 degrees within one tick (a rod whipped around a knife edge) is taken for a pass-through
/// and persists on its first side; the depth of an axis that pierces a face is r (the closest
/// points coincide), so it grows only once the element is wholly past the face.
/// Measured (tests/core/rod_collision_test.cpp, PLIANT_PRINT_TABLES=1): 1 um steps over a box
/// edge, an icosphere vertex and a box corner turn the normal by at most half the bound
/// 2 |delta| / d per step; a capsule of radius 0.25 mm driven through a 1 mm wall at 0.5 and
/// 2 mm per tick keeps its entry-side normal with depth r + distance past the near face.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "pliant/core/bounding_sphere.h"
#include "pliant/core/capsule_mesh_query.h"
#include "pliant/core/contact_material.h"
#include "pliant/core/distance_field.h"
#include "pliant/core/rod_model.h"
#include "pliant/core/rod_solution.h"
#include "pliant/core/status.h"
#include "pliant/core/triangle_bvh.h"
#include "pliant/core/triangle_mesh.h"

namespace pliant::core {

/// A collision body (model data): mesh with normals in the object frame, its BVH and bounding
/// sphere, and whether it is closed (two-sided, inside/outside by pseudo-normal sign) or an open
/// surface (one-sided: contact only from the side the face normals point to).
struct CollisionBody {
  TriangleMesh mesh;       ///< object frame (m), normals computed.
  TriangleBvh bvh;         ///< built from mesh.
  BoundingSphere sphere;   ///< around mesh, object frame.
  bool closed = true;      ///< false: open surface, one-sided contact.
  /// (num_vertices) 1 where every face at the vertex lies within kSmoothVertexAngleRad of its
  /// pseudo-normal (a smooth vertex, shaded by it: design note, 9), else 0. Filled by
  /// MakeCollisionBody; a body without it (wrong size) is not shaded.
  std::vector<unsigned char> smooth_vertex;
};

/// A vertex is smooth when every face at it lies within this angle (rad, 22.5 degrees) of the
/// vertex pseudo-normal: then any two of its faces lie within kSeparateNormalAngleRad, the angle
/// within which the capsule query treats facets as one patch.
constexpr double kSmoothVertexAngleRad = 0.5 * kSeparateNormalAngleRad;
/// cos(kSmoothVertexAngleRad).
constexpr double kSmoothVertexCos = 0.9238795325112867;

/// The shaded normal (object frame, unit) at `point_on_mesh_m` (object frame, on `triangle`) for
/// the closest feature `feature`/`feature_index` (design note, 9): the triangle's corner normals
/// (a smooth corner's vertex pseudo-normal, a sharp corner's face normal) interpolated at the
/// point's barycentric coordinates (clamped to the triangle) and normalised. Returns false, and
/// leaves `normal` alone, where the exact rule stays: an edge with a sharp end, a sharp vertex,
/// a body without smooth_vertex, or an index out of range.
bool ShadedContactNormal(const CollisionBody& body, int triangle, TriangleFeature feature,
                         int feature_index, const Eigen::Vector3d& point_on_mesh_m,
                         Eigen::Vector3d* normal);

/// Builds the BVH and sphere of `mesh` (passed MakeTriangleMesh) into `out`. Allocates.
Status MakeCollisionBody(TriangleMesh mesh, bool closed, CollisionBody* out);

/// A body placed in the world for a run.
struct CollisionObject {
  const CollisionBody* body = nullptr;  ///< not owned; must outlive the collider's use.
  Pose pose;                            ///< world <- object (rotation, position_m).
  ContactMaterial material;
  /// The body's baked distance field (not owned, object frame), or null. Used when the collider's
  /// method is kDistanceField; a null field (an open body) keeps the exact query.
  const DistanceField* field = nullptr;
};

/// How the collider finds an element's contacts.
enum class CollisionMethod {
  kExact,          ///< exact capsule-triangle features (QueryCapsuleMeshFeatures, this file's note).
  kDistanceField,  ///< samples along the axis in the object's DistanceField (distance_field.h).
};

/// "exact", "distance_field".
const char* CollisionMethodName(CollisionMethod method);

/// The rod's capsules this tick, world frame.
struct RodCapsules {
  std::vector<Eigen::Vector3d> node_position_m;  ///< (num_nodes) deformed node positions, world (m).
  std::vector<double> radius_a_m;  ///< (num_elements) radius at the element's first node (m).
  std::vector<double> radius_b_m;  ///< (num_elements) radius at the element's second node (m).
  std::vector<double> node_arc_length_m;  ///< (num_nodes) rest arc length of each node (m).
};

/// Capsule radii and arc lengths of a rod model: node radii interpolated linearly from the elements'
/// mid-length radii (exact for a linear taper), ends extrapolated and kept > 0. Positions are set to
/// the rest shape in the handle frame. Allocates.
RodCapsules MakeRodCapsules(const RodModel& model);

/// One rod-object contact, world frame.
struct RodContact {
  int object = -1;         ///< index into the objects passed to Collide.
  int element = -1;        ///< rod element 0..num_elements-1.
  double segment_t = 0.0;  ///< local coordinate on the element, [0, 1].
  double arc_length_m = 0.0;  ///< rest arc length of the contact point from the clamp (m).
  Eigen::Vector3d point_on_rod_m = Eigen::Vector3d::Zero();   ///< on the element axis, world (m).
  Eigen::Vector3d point_on_mesh_m = Eigen::Vector3d::Zero();  ///< on the surface, world (m).
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  ///< unit, world: the way out of the mesh.
  /// radius - signed distance along `normal` (m): > 0 penetrating, in (-margin, 0] a near contact.
  double penetration_depth_m = 0.0;
  int triangle = -1;  ///< triangle of the body's mesh holding point_on_mesh.
  TriangleFeature feature = TriangleFeature::kFace;
  int feature_index = 0;
  /// Stable while the contact persists from tick to tick (same object, element and surface patch);
  /// a new contact gets a new key. Never 0.
  std::uint64_t key = 0;
  /// Its side was decided by the swept (anti-tunnelling) test this tick: the element crossed a
  /// face since last tick (design note, 5).
  bool swept = false;
  /// An entry-side plane contact kept by temporal coherence (design note, 4): normal from last
  /// tick, point_on_mesh on that plane, `triangle` the one nearest to it.
  bool persisted = false;
  /// -1 from the exact query; from the distance-field path 0 for the nearest wall and 1 for the
  /// far side's probe (RodCollider::CollideElementField). A contact step may re-sample a side-0
  /// contact's field at its current axis point instead of keeping its plane.
  int field_side = -1;
};

/// Most points along an element whose paths the swept test follows.
constexpr int kMaxSweptSamples = 16;
/// Most sample points per element of the distance-field path (RodCollider::CollideElementField).
constexpr int kMaxFieldSamples = 8;

/// Distance, relative to the capsule radius at the node, within which two contacts of adjacent
/// elements at their shared node (axis points and mesh points) are one contact (design note, 7).
/// Both are computed from the same node, so a true duplicate differs by round-off (~1e-16 of the
/// coordinates, ~1e-18 m for millimetre scenes); 1e-6 r (0.25 nm for the 0.25 mm explorer) is a
/// hundred million times above that, and merging two contacts that far apart moves the contact
/// point by at most 1e-6 r, a force change of at most K 1e-6 r (0.5 nN at K = 2000 N/m).
constexpr double kNodeMergeRelTolerance = 1e-6;
/// Least merge distance (m), for a capsule of radius 0: above round-off of metre-scale coordinates.
constexpr double kNodeMergeMinDistanceM = 1e-15;
/// Two node contacts whose normals differ by less than this angle (rad) may merge (design note,
/// 7): the same closest pair gives the same normal to round-off (at worst ~1e-18 m / 1e-12 m =
/// 1e-6 rad at the touch distance of capsule_mesh_query.h), while two walls of a groove or the
/// facets meeting at an edge differ by far more (> 1e-2 rad on anatomy meshes); 1e-4 rad turns a
/// force by 0.01 %.
constexpr double kNodeMergeAngleRad = 1e-4;
/// Largest angle (rad) between an end contact's normal and that of the interior contact of the
/// neighbouring element that makes it redundant (design note, 7b): 45 degrees. The interior
/// contact that slides onto the node turns toward the end contact's normal continuously (to
/// 1e-4 rad when they coincide); two faces of a wedge of 90 degrees or more (a groove's walls, the
/// far face of a wall) are distinct contacts and both stay.
constexpr double kNodeRedundantAngleRad = 0.78539816339744831;  // pi / 4
/// Radius of curvature (m) above which a surface counts as flat for the node rule (design note,
/// 7b): an interior contact at axis distance s from the node must be deeper than the node's end
/// contact by more than s^2 / (2 kNodeFlatRadiusM). A surface curving with radius R (or an edge
/// crossed at angle theta at axis distance g: R = g / sin^2 theta) has that excess s^2 / (2 R) at
/// every s, so it passes whenever R < 1 m (every anatomy feature; an edge crossed at more than
/// ~1 degree); an element lying parallel to a flat face has excess 0 (round-off) at s up to the
/// element length, and keeps its node springs.
constexpr double kNodeFlatRadiusM = 1.0;
/// Depth round-off allowance, relative to the capsule radius at the node, of the node rule
/// (design note, 7b): depths of millimetre scenes carry ~1e-17 m of round-off; 1e-9 r (0.25 pm
/// for the explorer) is ten thousand times that, and changes a force by K 1e-9 r (0.5 pN).
constexpr double kNodeDepthRelTolerance = 1e-9;

/// Options of RodCollider.
struct RodCollisionOptions {
  int max_contacts_per_element = 4;  ///< contacts kept per (element, object), >= 1.
  int max_contacts = 256;            ///< capacity of the whole tick's contact list, >= 1.
  /// Also report near contacts down to penetration -margin_m (m), >= 0: the contact solver needs
  /// them where contact forces elsewhere push the rod in.
  double margin_m = 0.0;
  bool swept_test = true;  ///< anti-tunnelling swept test between ticks.
  bool coherence = true;   ///< keep entry-side normals of persisting contacts.
  /// Triangles examined per swept path, and through one closest point in the capsule query's
  /// local-minimum test, >= 1 (fixed scratch buffers). A swept 2 mm element of radius 0.25 mm
  /// over a 5,600-triangle molar crown reaches a few tens.
  int max_candidate_triangles = 512;
  /// The exact query, or the distance field where an object has one (design note of
  /// RodCollider::CollideElementField).
  CollisionMethod method = CollisionMethod::kExact;
  /// Write the exact query's contacts on their shaded planes (design note, 9): a measured
  /// option, off by default. Off: the exact closest-feature normal and depth.
  bool force_shading = false;
};

/// Counters of one Collide call.
struct RodCollisionStats {
  int objects = 0;           ///< objects in the scene.
  int objects_queried = 0;   ///< of them, whose sphere the rod's sphere reached.
  int element_queries = 0;   ///< capsule-mesh queries made.
  int contacts = 0;          ///< contacts returned.
  int swept_contacts = 0;    ///< of them, from the swept test.
  int persisted_contacts = 0;  ///< of them, with a normal kept by coherence.
  /// Duplicate contacts of two adjacent elements at their shared node merged into one (design
  /// note, 7): not in `contacts`.
  int merged_node_contacts = 0;
  /// End contacts at a node dropped as redundant given a deeper interior contact of the element
  /// on the node's other side (design note, 7b): not in `contacts`.
  int redundant_node_contacts = 0;
  int dropped_contacts = 0;  ///< found but beyond max_contacts (raise the capacity).
  /// Found but beyond max_contacts_per_element for their (object, element).
  int dropped_element_contacts = 0;
  /// Triangles of a swept path (or through a closest point) beyond max_candidate_triangles: not
  /// examined. Raise the capacity when > 0.
  int candidate_overflow = 0;
  /// The input did not match Reset or held a non-finite position: nothing was computed.
  bool rejected_input = false;
};

/// Collision state carried between ticks.
class RodCollider {
 public:
  /// Sizes the state for `num_elements` (1..kMaxRodElements) elements and `num_objects` (>= 0)
  /// objects; forgets the history (keys restart at 1). Allocates; fails, naming the field, for
  /// bad sizes or options.
  Status Reset(int num_elements, int num_objects, const RodCollisionOptions& options);

  /// Collides `rod` against `objects` (as many as Reset was given, each with a body). Writes the
  /// contacts (at most options.max_contacts; grouped by object, then element) to `contacts`, fills
  /// `stats` (may be null) and remembers this tick for the next. Allocates nothing once
  /// `contacts` has capacity for options.max_contacts (the first call reserves it: keep the same
  /// vector across ticks). A rod or object list that does not match Reset, a missing body, a
  /// non-finite position or pose, or a negative radius gives no contacts, sets
  /// stats->rejected_input and forgets the history.
  void Collide(const std::vector<CollisionObject>& objects, const RodCapsules& rod,
               std::vector<RodContact>* contacts, RodCollisionStats* stats);

  /// Options given to Reset.
  const RodCollisionOptions& options() const { return options_; }

 private:
  /// A contact remembered for the next tick, in its object's frame.
  struct Memory {
    int object = -1;
    int element = -1;
    std::uint64_t key = 0;
    Eigen::Vector3d point_on_mesh_m = Eigen::Vector3d::Zero();  ///< object frame (m).
    Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();          ///< object frame.
    double segment_t = 0.0;
    double penetration_depth_m = 0.0;
    bool node_merged = false;  ///< kept in a node merge (design note, 7a): not dropped by 7b.
    int side = 0;  ///< distance-field contact: 0 the nearest wall, 1 the far side's.
    bool field = false;  ///< from the distance-field path.
  };
  /// A contact accepted for the current (object, element), object frame, before it is written.
  struct Pending {
    ContactPoint cp;
    std::uint64_t key = 0;  ///< 0: new contact.
    bool swept = false;
    bool persisted = false;
    bool node_merged = false;  ///< kept in a node merge (design note, 7a).
    int side = 0;  ///< distance-field contact: 0 the nearest wall, 1 the far side's.
    bool field = false;  ///< from the distance-field path.
  };

  void CollideElement(const CollisionObject& object, int object_index, int element,
                      const RodCapsules& rod, int prev_begin, int prev_end,
                      std::vector<RodContact>* contacts, RodCollisionStats* stats);
  /// The distance-field counterpart of CollideElement. Design note: sample points x at t = k / n,
  /// k = 1..n along the element (k = 0 too for element 0; element e's k = 0 is element e - 1's
  /// k = n, the shared node, so no node contact is counted twice), n the element's rest length over
  /// its smaller radius, rounded up, at most kMaxFieldSamples. A sample whose interpolated distance
  /// d is below its radius r plus the margin is a contact with the field's normal n, depth r - d
  /// and mesh point x - d n. A field knows only the nearest wall of a point, and inside a lumen the
  /// far wall matters as much: a rod pressed on one side must see the near contact on the other,
  /// or the solve pushes it through that wall and the next tick bounces it back (measured: a
  /// period-2 flip of the NiTi file's tip across a 0.3 mm canal, 5.8 N, without it). So each sample
  /// also probes the capsule's far surface point y = x + r n: where the field there points
  /// against n and d(y) < margin, a second contact with normal m(y), depth -d(y) (the far wall's
  /// penetration of that point; to first order r - gap along m). Keys persist per (object,
  /// element, t, side) while the sample stays in contact, so friction anchors survive; the rest
  /// length fixes n, so a sample keeps its t. Coherence: a sample whose axis point was inside the
  /// solid last tick (depth > r), or that left the band, keeps last tick's plane (`persisted`),
  /// as the exact path keeps an entry-side normal: past the medial surface of a thin wall the
  /// nearest surface is the far one, and its normal would push the rod through. No swept test: a rod moving micrometres a tick cannot pass a wall thicker than
  /// two voxels between ticks; thinner features are not resolved (docs/ACCURACY.md).
  void CollideElementField(const CollisionObject& object, int object_index, int element,
                           const RodCapsules& rod, int prev_begin, int prev_end,
                           std::vector<RodContact>* contacts, RodCollisionStats* stats);
  /// Step 8 of the design note: pending_ to the world (contacts) and to memory (current_).
  void WritePending(const CollisionObject& object, int object_index, int element,
                    const RodCapsules& rod, std::vector<RodContact>* contacts,
                    RodCollisionStats* stats);

  RodCollisionOptions options_;
  int num_elements_ = 0;
  int num_objects_ = 0;
  bool has_previous_ = false;
  std::vector<Eigen::Vector3d> previous_nodes_m_;  ///< world, last tick.
  std::vector<Pose> previous_poses_;                ///< object poses, last tick.
  BoundingSphere previous_rod_sphere_;
  std::vector<Memory> previous_;  ///< last tick's contacts, sorted by (object, element).
  std::vector<Memory> current_;   ///< this tick's, becomes previous_.
  CapsuleQueryScratch scratch_;
  std::vector<int> swept_triangles_;
  std::vector<ContactPoint> features_;
  std::vector<int> feature_source_;  ///< per feature: matched source index, -1 none.
  std::vector<Memory> sources_;      ///< last tick's contacts of one element + the swept entry.
  std::vector<Pending> pending_;
  std::uint64_t next_key_ = 1;
  std::uint64_t first_new_key_ = 1;  ///< next_key_ when this Collide began: keys >= it are new.
};

/// Contact length weights (the line-contact correction of the penalty law). A penalty spring
/// per contact makes a wall's stiffness against a rod lying along it grow with the number of
/// elements that touch it: K per element, so K / h per metre of rod, and the force of the same
/// press doubles when the element count doubles (measured: canal_niti, co-rotational, 39 N at
/// 100 elements where 20 to 50 elements give 0.7 to 0.8 N). With a contact patch length P, each
/// contact's spring is K w_i, w_i = (min(g_left, P) + min(g_right, P)) / (2 P), where g is the
/// rest arc-length distance to the nearest other contact of the same object on the same side of
/// the rod (normals within 60 degrees) on that side of it, P when there is none: an isolated
/// contact (a tip on a cusp) keeps w = 1 and the authored K; contacts spaced h < P along a wall
/// share it, K h / P each, K / P per metre whatever the element count. A neighbour counts in
/// proportion to how far it presses, s = clamp(depth / blend_m, 0, 1) (the collider's depth):
/// g_eff = g + (1 - s) (P - g) for g < P, so a neighbour appearing at the margin changes the
/// weight continuously, not by a jump. `weights` is resized to contacts.size() (capacity reserved:
/// no allocation), each in [1e-3, 1]; `patch_m` <= 0 gives every weight 1. With `order` (capacity
/// reserved to max_contacts: no allocation) the contacts are put in arc-length order first and
/// each one looks only at the neighbours within P of it: O(m k) for k contacts within a patch
/// (with the distance field's 70-90 contacts in canal_niti the tick's p99 went 161 -> 143 us);
/// the weights are the same to the bit (a minimum over the same neighbours). Without it O(m^2).
void ContactLengthWeights(const std::vector<RodContact>& contacts, double patch_m, double blend_m,
                          std::vector<double>* weights, std::vector<int>* order);
void ContactLengthWeights(const std::vector<RodContact>& contacts, double patch_m, double blend_m,
                          std::vector<double>* weights);

}  // namespace pliant::core
