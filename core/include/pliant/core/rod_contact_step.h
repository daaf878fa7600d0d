#pragma once
/// \file rod_contact_step.h
/// One haptic tick of a linear rod against the static objects of a scene, steps 3-6 of DESIGN.md:
///
///   Predict (rod at this tick's pose with last tick's contact forces)
///     -> Collide (capsules of the predicted shape against the objects)
///     -> Solve (contact forces and rod together, rod_contact.h)
///     -> Filter (handle force and moment, force_filter.h).
///
/// Design note. The collider runs on the predicted shape rather than on the unloaded rod because
/// the unloaded rod can be deep inside the anatomy when the trainee presses (a thin wall would then
/// be measured from the wrong side); the predicted shape is within one tick's change of the
/// solution, so the closest features and normals found there are those of the solved shape to
/// first order, and the solve's linearisation about it is exact for flat patches. The collider's
/// margin reports contacts that are about to close, so that a contact has history (penetration
/// rate for the damper, a friction anchor) from its first penetrating tick. The alternative of
/// iterating collide-solve several times per tick doubles the cost for a second-order gain.
///
/// Model and state: RodContactStep holds both (the rod and meshes are borrowed models; collider,
/// contact state and filters are state); Step() allocates nothing, locks nothing, throws nothing.

#include <Eigen/Core>
#include <vector>

#include "pliant/core/force_filter.h"
#include "pliant/core/linear_rod.h"
#include "pliant/core/rod_collision.h"
#include "pliant/core/rod_contact.h"
#include "pliant/core/rod_loads.h"
#include "pliant/core/status.h"

namespace pliant::core {

/// Settings of a RodContactStep.
struct RodContactStepDef {
  /// Collision options; max_contacts is overwritten with contact.max_contacts. A margin of 0.1 mm
  /// covers 0.1 m/s of approach per tick at 1 kHz.
  RodCollisionOptions collision = [] {
    RodCollisionOptions o;
    o.margin_m = 1e-4;
    return o;
  }();
  RodContactOptions contact;  ///< contact solve.
  ForceFilterDef filter;      ///< handle force and moment smoothing (kNone for the raw reaction).
  /// Run the collider every k ticks, >= 1 (1: every tick). On the ticks between, the contacts of
  /// the last collision stay on their tangent planes (point on the mesh and normal fixed, the
  /// objects are static) and only their depth is re-measured on the predicted shape: the local
  /// intermediate model of the budget (docs/ACCURACY.md measures its force error).
  int collide_every = 1;
};

/// What one tick produced.
struct RodContactStepOutput {
  std::vector<RodContact> contacts;  ///< found on the predicted shape (capacity reserved).
  RodCollisionStats collision;       ///< collider counters.
  RodContactResult solve;            ///< contact forces, rod solution, raw handle force.
  RodSolution predicted;             ///< the predicted shape the collider ran on.
  bool full_update = true;           ///< the collider ran this tick (false: tangent-plane contacts).
  /// Cost of the tick's parts (wall time, ns; for the benchmark's cost per part): the collision
  /// (0 on a tick without), and the rest of the step (prediction, contact set-up, the solve, the
  /// filter). Measured with the steady clock; nothing depends on them.
  std::int64_t collision_ns = 0;
  std::int64_t solve_ns = 0;
  Eigen::Vector3d handle_force_n = Eigen::Vector3d::Zero();    ///< filtered, world (N).
  Eigen::Vector3d handle_moment_nm = Eigen::Vector3d::Zero();  ///< filtered, world (N m).
};

/// A linear rod, its contact model and the scene's objects, stepped tick by tick.
class RodContactStep {
 public:
  /// Builds the contact model of `rod` (which must outlive this), the collider for `objects`
  /// (bodies must outlive this; every material valid) and the filters. Allocates.
  static Status Create(const LinearRod& rod, std::vector<CollisionObject> objects,
                       const RodContactStepDef& def, RodContactStep* out);

  /// Output with every capacity reserved. Allocates.
  RodContactStepOutput MakeOutput() const;

  /// One tick at handle pose `handle` with `external_loads` (world, num_nodes entries) and time
  /// step `dt_s` (s). Allocation-free.
  void Step(const Pose& handle, const NodalLoads& external_loads, double dt_s,
            RodContactStepOutput* out);

  /// Forgets contacts, anchors and filter state (a new run at the same scene).
  void Reset();

  /// Changes the collision interval during a run (the budget governor), k >= 1 (smaller values
  /// are taken as 1). The next collision comes at most k ticks after the last one.
  void set_collide_every(int k) { def_.collide_every = k < 1 ? 1 : k; }
  int collide_every() const { return def_.collide_every; }

  const std::vector<CollisionObject>& objects() const { return objects_; }
  const RodContactModel& contact_model() const { return contact_; }
  const RodContactState& contact_state() const { return state_; }
  const RodCapsules& capsules() const { return capsules_; }

 private:
  const LinearRod* rod_ = nullptr;
  std::vector<CollisionObject> objects_;
  std::vector<ContactMaterial> materials_;
  RodContactStepDef def_;
  RodContactModel contact_;
  RodContactState state_;
  RodCollider collider_;
  RodCapsules capsules_;
  ForceFilter force_filter_, moment_filter_;
  int since_collision_ = 0;  // ticks since the last collision (collide when it reaches collide_every)
};

/// Re-measures `contacts` (from an earlier collision) on the capsules `rod` against their tangent
/// planes: the point on the rod moves to the capsule axis at the same element and segment_t, and
/// the depth becomes radius(t) - normal . (point on rod - point on mesh). Keys, normals and mesh
/// points are kept. Allocation-free; shared by the linear and co-rotational steps.
void UpdateContactsOnTangentPlanes(const RodCapsules& rod, std::vector<RodContact>* contacts);

}  // namespace pliant::core
