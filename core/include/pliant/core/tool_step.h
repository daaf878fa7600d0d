#pragma once
/// \file tool_step.h
/// The tool tick of DESIGN.md, steps 2-6, for either rod model: an instrument (RodDef) compiled
/// once into a linear (factor once) or co-rotational rod, the scene's objects, and a Step() that
/// takes the handle pose and returns the handle force. The approximation knobs that trade accuracy
/// for time (collide less often, re-factor less often, fewer Newton iterations) are fields of
/// ToolStepDef, so the same script can be run with and without them and the force error measured.

#include <memory>
#include <vector>

#include "pliant/core/corotational_contact_step.h"
#include "pliant/core/linear_rod.h"
#include "pliant/core/parallel_for.h"
#include "pliant/core/rod_collision.h"
#include "pliant/core/rod_contact_step.h"
#include "pliant/core/rod_model.h"
#include "pliant/core/status.h"

namespace pliant::core {

/// Which rod model the tick runs.
enum class ToolModelKind {
  kLinear,        ///< small deflection, factor once (linear_rod.h, rod_contact.h).
  kCorotational,  ///< large deflection (corotational_contact_step.h).
};

/// "linear", "corotational".
const char* ToolModelKindName(ToolModelKind kind);

/// Settings of the tool tick, with documented defaults.
struct ToolStepDef {
  ToolModelKind model = ToolModelKind::kLinear;
  LinearSolverKind solver = LinearSolverKind::kBlockCholesky;  ///< linear model's factorisation.
  int elements = 0;       ///< overrides the rod's element count when > 0.
  int collide_every = 1;  ///< full collision every k ticks, >= 1; between, contacts on their planes.
  int newton_iterations = 2;  ///< co-rotational: Newton iterations per tick, >= 1.
  int refactor_every = 1;     ///< co-rotational: tangent re-factored every k iterations, >= 1.
  double margin_m = 1e-4;     ///< collision margin (m), >= 0.
  int max_contacts = 256;     ///< contact capacity per tick, >= 1.
  ContactScheme scheme = ContactScheme::kImplicit;  ///< linear model's contact scheme.
  double tangential_stiffness_ratio = 1.0;          ///< friction spring K_t / K, > 0.
  ForceFilterDef filter;  ///< handle force smoothing (dt_s is set from the servo rate).
  /// Contact patch length (m), >= 0: the line-contact correction of both models
  /// (ContactLengthWeights, rod_collision.h); 0 = a full spring per contact (the seed's).
  double contact_patch_m = 0.5e-3;
  /// The guard's bound on the raw handle force (N), >= 0; 0 = none. A tick whose raw force is
  /// above it is implausible: zero force, kContactFlagImplausible, the rod restarted (the
  /// co-rotational one from its last good shape). The servo client sets it from
  /// PhysicalForceBound.
  double force_bound_n = 0.0;
  /// Exact capsule-triangle queries, or the distance field of each closed body (rod_collision.h,
  /// distance_field.h): a speed/accuracy option for lumens, measured by `pliant tune`.
  CollisionMethod collision = CollisionMethod::kExact;
  /// The field's resolution, for bodies whose object carries no field yet (Create bakes those).
  DistanceFieldOptions field;
  /// Exact contacts on shaded planes (rod_collision.h, design note 9): a measured option, off.
  bool force_shading = false;
};

/// The largest handle force a scene can physically produce (N): the contact stiffness times the
/// deepest penetration a hand can reach, plus the rod's own reaction. A hand pushing with at most
/// `max_hand_force_n` into a penalty wall of stiffness K reaches the depth F_hand / K, where the
/// wall pushes back with K * F_hand / K = F_hand whatever K (several contacts in equilibrium with
/// the handle carry at most what the hand pushes, in sum); the rod adds its own clamp reaction
/// at the largest deflection it can take, that of a cantilever bent through its whole length,
/// 3 E I_max / L^2 (I_max the stiffest section). Quasi-static: the rod has no inertia, so the
/// handle force is the contact forces' resultant. A raw force above this bound is not a force a
/// trainee can meet in the scene; it is a numerical fault (docs/ACCURACY.md).
double PhysicalForceBound(const RodModel& rod, double max_hand_force_n);

/// Checks a definition; the error names the field and the rule.
Status ValidateToolStepDef(const ToolStepDef& def);

/// An instrument in a scene, stepped tick by tick. Move-only.
class ToolStep {
 public:
  ToolStep();
  ~ToolStep();
  ToolStep(ToolStep&&) noexcept;
  ToolStep& operator=(ToolStep&&) noexcept;

  /// Compiles `rod` (with def.elements when > 0), builds the model `def` asks for and the contact
  /// step for `objects` (bodies must outlive this). `dt_s` (s) is the servo period the filter and the
  /// contact dampers use. With def.collision kDistanceField, an object of a closed body without a
  /// field gets one baked here with def.field, its band widened to the rod's contact reach
  /// (FieldOptionsForRod), and owned by the step (a second for a tooth; pass objects whose `field`
  /// is set to share one bake, haptics::PrepareDistanceFields). A given field whose band is
  /// narrower than that reach is an error naming the object. A bake runs its work items on
  /// `parallel_for` (empty: here, in order; the same field either way). Allocates.
  static Status Create(const RodDef& rod, std::vector<CollisionObject> objects,
                       const ToolStepDef& def, double dt_s, ToolStep* out,
                       const ParallelFor& parallel_for = {});

  /// Output with every capacity reserved. Allocates.
  RodContactStepOutput MakeOutput() const;
  /// One tick at handle pose `handle` (world <- handle). Allocation-free, never throws.
  void Step(const Pose& handle, RodContactStepOutput* out);
  /// Forgets the state (rest shape, no contacts, filters at zero).
  void Reset();

  /// Ticks the guard found implausible (kContactFlagImplausible: the model's own guard or the
  /// force bound) since Create() / Reset().
  long implausible_ticks() const;

  /// Changes the collision interval during a run (the budget governor of the servo client),
  /// k >= 1. Allocation-free.
  void set_collide_every(int k);
  /// Changes the co-rotational tangent's re-factoring interval during a run, k >= 1 (no effect on
  /// the linear model, whose factor never changes). Allocation-free.
  void set_refactor_every(int k);

  const RodModel& rod_model() const;
  const ToolStepDef& def() const;
  double dt_s() const;
  /// Ticks since Create() / Reset(), and of them the ticks that ran the full collision.
  long ticks() const;
  long full_updates() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace pliant::core
