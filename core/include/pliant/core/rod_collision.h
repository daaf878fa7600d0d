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
/// carried between ticks (previous node positions, last contacts). Collide allocates nothing.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "pliant/core/bounding_sphere.h"
#include "pliant/core/capsule_mesh_query.h"
#include "pliant/core/contact_material.h"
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
};

/// Builds the BVH and sphere of `mesh` (passed MakeTriangleMesh) into `out`. Allocates.
Status MakeCollisionBody(TriangleMesh mesh, bool closed, CollisionBody* out);

/// A body placed in the world for a run.
struct CollisionObject {
  const CollisionBody* body = nullptr;  ///< not owned; must outlive the collider's use.
  Pose pose;                            ///< world <- object (rotation, position_m).
  ContactMaterial material;
};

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
  bool swept = false;      ///< found by the swept (anti-tunnelling) test this tick.
  bool persisted = false;  ///< normal kept from last tick (entry side) by temporal coherence.
};

/// Options of RodCollider.
struct RodCollisionOptions {
  int max_contacts_per_element = 4;  ///< contacts kept per (element, object), >= 1.
  int max_contacts = 256;            ///< capacity of the whole tick's contact list, >= 1.
  /// Also report near contacts down to penetration -margin_m (m), >= 0: the contact solver needs
  /// them where contact forces elsewhere push the rod in.
  double margin_m = 0.0;
  bool swept_test = true;  ///< anti-tunnelling swept test between ticks.
  bool coherence = true;   ///< keep entry-side normals of persisting contacts.
};

/// Counters of one Collide call.
struct RodCollisionStats {
  int objects = 0;           ///< objects in the scene.
  int objects_queried = 0;   ///< of them, whose sphere the rod's sphere reached.
  int element_queries = 0;   ///< capsule-mesh queries made.
  int contacts = 0;          ///< contacts returned.
  int swept_contacts = 0;    ///< of them, from the swept test.
  int persisted_contacts = 0;  ///< of them, with a normal kept by coherence.
  int dropped_contacts = 0;  ///< found but beyond max_contacts (raise the capacity).
};

/// Collision state carried between ticks.
class RodCollider {
 public:
  /// Sizes the state for `num_elements` elements and `num_objects` objects; forgets the history.
  /// Allocates; fails for bad options.
  Status Reset(int num_elements, int num_objects, const RodCollisionOptions& options);

  /// Collides `rod` against `objects` (as many as Reset was given). Writes the contacts (at most
  /// options.max_contacts) to `contacts` (its capacity was reserved by Reset: Collide resizes it
  /// within that capacity and allocates nothing), fills `stats` (may be null) and remembers this
  /// tick for the next.
  void Collide(const std::vector<CollisionObject>& objects, const RodCapsules& rod,
               std::vector<RodContact>* contacts, RodCollisionStats* stats);

  /// Options given to Reset.
  const RodCollisionOptions& options() const { return options_; }

 private:
  struct ElementMemory;  // defined in rod_collision.cpp
  RodCollisionOptions options_;
  int num_elements_ = 0;
  int num_objects_ = 0;
  bool has_previous_ = false;
  std::vector<Eigen::Vector3d> previous_nodes_m_;
  std::vector<RodContact> previous_contacts_;
  std::vector<int> scratch_;
  std::uint64_t next_key_ = 1;
};

}  // namespace pliant::core
