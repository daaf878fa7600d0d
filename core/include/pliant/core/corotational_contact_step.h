#pragma once
/// \file corotational_contact_step.h
/// One haptic tick of a co-rotational (large-deflection) rod against the static objects of a
/// scene: the same Create / MakeOutput / Step / Reset verbs and the same output as RodContactStep
/// (rod_contact_step.h), so that the tool tick (tool_step.h) can run either model.
///
/// Each tick: move the last tick's shape (handle frame) to this tick's handle pose, collide its
/// capsules with the objects, then a fixed budget of Newton iterations (newton_iterations) on the
/// rod with the contacts as implicit penalty springs (their stiffness K + B/dt in the tangent, so the
/// iteration is stable at any ratio of contact to rod stiffness), re-factoring the tangent only every
/// refactor_every iterations (modified Newton across ticks: the seed's "re-factor less often"),
/// and inside a tick only when the last step contracted poorly.
/// Between collisions (collide_every > 1) contacts are kept against their tangent planes (the
/// intermediate model). The design note in the .cpp says what is linearised and what is exact.
///
/// Model and state: the rod is a borrowed model; everything else is state. Step() allocates
/// nothing, locks nothing, throws nothing.

#include <memory>
#include <vector>

#include "pliant/core/corotational_rod.h"
#include "pliant/core/force_filter.h"
#include "pliant/core/rod_collision.h"
#include "pliant/core/rod_contact.h"
#include "pliant/core/rod_contact_step.h"
#include "pliant/core/status.h"

namespace pliant::core {

/// Settings of a CorotationalContactStep.
struct CorotationalContactStepDef {
  /// Collision options (margin 0.1 mm as RodContactStepDef).
  RodCollisionOptions collision = [] {
    RodCollisionOptions o;
    o.margin_m = 1e-4;
    return o;
  }();
  int max_contacts = 256;     ///< capacity of a tick's contact list, >= 1.
  int newton_iterations = 2;  ///< Newton iterations per tick, >= 1 (the per-tick budget).
  /// Re-factor the tangent every k iterations, >= 1 (1: a fresh tangent at each tick's first
  /// step). Within a tick a factor also serves the next step while the last step cut the force
  /// residual at least fourfold (chord steps, kChordContraction in the .cpp).
  int refactor_every = 1;
  int collide_every = 1;      ///< collide every k ticks, >= 1; between, contacts on their planes.
  double tangential_stiffness_ratio = 1.0;  ///< K_t / K of the friction spring, > 0.
  double restick_speed_m_per_s = 1e-3;  ///< slip slower than this re-sticks (m/s), >= 0.
  /// A tick stops iterating early once the force residual (unit-scaled max norm, relative to the
  /// largest contact load or clamp reaction) is at most this, > 0. Below the round-off floor of
  /// the co-rotational residual (about 1e-12..1e-9, growing with the element count) it only means
  /// that the whole budget is always spent.
  double tolerance = 1e-11;
  /// Recovery (the guard against a shape that the budget leaves far from equilibrium): when the
  /// force residual after newton_iterations is still above recovery_residual, the tick iterates
  /// on up to max_newton_iterations in all (kContactFlagRecovered). A tick whose residual is
  /// then still above implausible_residual holds the last good force (kContactFlagHeld) and the
  /// next tick retries from the last good shape with every contact sticking; kMaxHeldTicks in a
  /// row, or a non-finite state, are implausible: zero force on that tick, the rod back to its
  /// last good shape (kContactFlagImplausible). On a tick that collides no node moves farther
  /// than collision.margin_m from the collided shape (kContactFlagTransit where a tick ends on
  /// that reach). See the design note.
  double recovery_residual = 1e-3;    ///< > 0.
  int max_newton_iterations = 12;     ///< >= 1; below newton_iterations it is newton_iterations.
  double implausible_residual = 0.25; ///< >= recovery_residual.
  /// Contact patch length (m), >= 0: contacts of one object closer than this along the rod share
  /// its stiffness (ContactLengthWeights, rod_collision.h), so a wall's stiffness per metre of
  /// rod does not grow with the element count; 0 = every contact the full stiffness (the seed's).
  double contact_patch_m = 0.5e-3;
  /// Step limit of each Newton iteration: the largest nodal spin increment (rad), > 0.
  double max_step_rotation_rad = 0.5;
  ForceFilterDef filter;      ///< handle force and moment smoothing.
};

/// Checks a definition; the error names the field and the rule.
Status ValidateCorotationalContactStepDef(const CorotationalContactStepDef& def);

/// A co-rotational rod and the scene's objects, stepped tick by tick.
class CorotationalContactStep {
 public:
  CorotationalContactStep();
  ~CorotationalContactStep();
  CorotationalContactStep(CorotationalContactStep&&) noexcept;
  CorotationalContactStep& operator=(CorotationalContactStep&&) noexcept;

  /// Builds the state of `rod` (which must outlive this), the collider for `objects` (bodies must
  /// outlive this; every material valid) and the filters. Allocates.
  static Status Create(const CorotationalRod& rod, std::vector<CollisionObject> objects,
                       const CorotationalContactStepDef& def, CorotationalContactStep* out);

  /// Output with every capacity reserved (the same struct as the linear step's). Allocates.
  RodContactStepOutput MakeOutput() const;

  /// One tick at handle pose `handle` with time step `dt_s` (s, > 0). Fills out->predicted (last
  /// tick's shape at this pose, what the collider ran on), out->contacts (found there, or kept
  /// from the last collision with their depth on the tangent plane), out->collision (zero counters
  /// on ticks without collision), out->solve (one ContactForce per contact at the final shape, the
  /// rod solution, the raw handle force = -reaction, flags) and the filtered handle force and
  /// moment. In out->solve: sweeps = Newton iterations taken, converged = the force residual met
  /// `tolerance`, rod.residual = normwise backward error of the final shape with its contact
  /// loads, rod.factorizations = this tick's, residual_m = max_force_change_n = 0 (the penalty law
  /// holds exactly at every evaluation), rod.condition_estimate = 0 (not estimated in the tick).
  /// A non-finite pose, a rotation off orthonormal by more than 1e-6, or a dt that is not finite
  /// and > 0 gives zero force at once (filters reset), kContactFlagBadTick and forgets the contact
  /// history; a singular tangent keeps the shape and sets kContactFlagNotConverged.
  /// Allocation-free.
  void Step(const Pose& handle, double dt_s, RodContactStepOutput* out);

  /// Returns the rod to rest and forgets contacts and filter state.
  void Reset();

  /// The guard's restart (also used by the tool tick when the raw force leaves the scene's
  /// physical bound): the rod back to its last good shape (the end of the last tick whose
  /// residual was at most recovery_residual; rest before any), the contact history and the
  /// filters forgotten. Allocation-free.
  void RestoreLastGood();

  /// Changes the collision interval during a run (the budget governor), k >= 1 (smaller values
  /// are taken as 1). Allocation-free.
  void set_collide_every(int k);
  /// Changes the tangent's re-factoring interval during a run, k >= 1. Allocation-free.
  void set_refactor_every(int k);

  /// Tangent factorisations since Create() / Reset() (for the budget report).
  long factorizations() const;

  /// Force residual of the last tick's final shape: unit-scaled max norm (moment rows over the
  /// rod length) relative to the largest contact load or clamp reaction; 0 before the first tick.
  double residual() const;
  /// Counters of recovered errors since Create() (bad ticks, bad contacts, overflows, failed
  /// factorisations as not_converged).
  const RodContactWarnings& warnings() const;
  /// The rod's configuration (handle frame) after the last tick.
  const CorotationalState& rod_state() const;
  const CorotationalRod& rod() const;
  const std::vector<CollisionObject>& objects() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace pliant::core
