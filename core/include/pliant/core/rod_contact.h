#pragma once
/// \file rod_contact.h
/// Contact solve of the linear rod against the scene: penalty spring-damper contact (seed eqs. 5-7,
/// F = K x + B v along the normal) with Coulomb stick-slip friction, solved together with the rod so
/// that it is stable at any ratio of contact to rod stiffness.
///
/// Design note.
///
/// What. The rod is quasi-static and linear: K d = f_ext + sum_i J_i^T lambda_i, with d the nodal
/// unknowns in the assembly frame (linear_rod.h), lambda_i the force of contact i on the rod in its
/// contact frame (n, t1, t2) and J_i the map from d to the displacement of the contact point, the
/// element's cubic Hermite interpolation at segment_t. J_i^T is exactly the consistent point-load
/// mapping of rod_loads.h (ConsistentPointLoad), so contact loads and contact displacements are dual
/// and the rod sees contact forces exactly as it sees point loads. Eliminating d leaves a 3m x 3m
/// problem in the contact forces with the Delassus matrix W = J K^-1 J^T (Moreau 1988; the same W
/// as in compliance-based haptic rendering, Duriez et al. 2006, IEEE TVCG 12(1)):
///
///   pen_i(lambda)  = c_i - (W lambda)_{i,n}                              (normal gap, m)
///   u_i(lambda)    = e_i + (W lambda)_{i,t}                              (tangential slip, m)
///   lambda_{i,n}   = max(0, K pen_i + B (pen_i - max(0, pen_i^prev)) / dt)   (seed eq. 7, implicit)
///   lambda_{i,t}   = -K_t u_i   while |lambda_{i,t}| <= mu_s lambda_{i,n}    (stick)
///   lambda_{i,t}   = mu_d lambda_{i,n} * (direction of the stick trial)      (slip)
///
/// With k_n = K + B/dt the normal law is lambda_n = max(0, k_n pen - (B/dt) pen^prev): the damping
/// enters the compliance as 1/(K + B/dt). Together (W + diag(1/k_n, 1/K_t, 1/K_t)) lambda = r plus
/// the projections: a linear complementarity problem with friction whose matrix is SPD for any
/// K > 0 (W is PSD; the penalty compliance makes it definite). It is solved by projected block
/// Gauss-Seidel over the contacts (one exact 3 x 3 solve per contact and sweep, then the projection
/// onto the friction disk by radial return, Wriggers 2006, Computational Contact Mechanics, sec.
/// 5.2), warm-started from last tick's forces by contact key. As K grows the problem tends to the
/// rigid-contact limit W lambda = c, which PGS still solves: one contact converges in 2 sweeps
/// (1 warm-started) at any ratio 1e-3..1e6. Coupled contacts converge at the rate of Gauss-Seidel,
/// W12^2 / (W11 W22) per sweep for two (0.78 for a cantilever's mid-length and tip contacts in the
/// rigid limit: about 120 sweeps to the 1e-13 tolerance), so the sweeps are polished: from the
/// third sweep, every second one is followed by one solve of the equations that the current
/// state of each contact implies (released, sticking: all three rows, sliding along its current
/// direction: the normal row), kept when it holds every held contact pressed: a dense LU in the
/// held contacts' forces up to 60 unknowns, above it the same equations in the rod's unknowns,
/// K plus each held contact as a spring on its element's two nodes, block tridiagonal whatever
/// the number of contacts (70 contacts of a pressed cantilever: 6 sweeps, against 200 without
/// it and 0.68 mN off; rod_contact_test.cpp). With the right
/// states that is the fixed point, and the next sweep confirms it under the sweeps' own tolerance;
/// a sliding direction still moving is corrected by the next sweep and polish. Measured: the two
/// cantilever contacts in 4 sweeps at every ratio (117-121 unpolished at K/k_rod >= 1e3); in
/// `pliant run` the ticks with a contact-solve warning (`client_warning`, PGS out of sweeps among
/// them) fell from 2 892 to 59 for canal_niti (linear, 50 elements), from 1 055 to 36 for
/// vessel_probe (50 elements) and from 292 to 0 for vessel_probe (20 elements), with the same
/// forces where both converged (canal_niti at 20 elements: mean force in contact 0.0982841747 N
/// both). At most kMaxPolishes (30) polishes a tick.
///
/// The shape collision ran on. Call Predict() first: it solves the rod with this tick's pose,
/// external loads and LAST tick's contact forces (the predicted shape d*) and stores d*. The
/// collider runs on that shape and reports pen_i* at the point x_i*. Solve() then linearises about
/// d*: pen_i(lambda) = pen_i* - n_i . (displacement of the point from d* to d(lambda)), i.e.
/// c_i = pen_i* + n_i . J_i (d* - d_ext) with d_ext = K^-1 f_ext, exact for a plane and first order
/// for a curved surface (the normal and the closest point are those of d*). A contact that
/// disappeared from the list simply drops out of the sum; its old force is not assumed.
///
/// Friction. A tangential spring K_t = tangential_stiffness_ratio * K from a stick anchor (a world
/// point, taken at x_i* when the contact appears): the stick trial force is K_t times the tangential
/// offset of the contact point from the anchor. Stick while |lambda_t| <= mu_s lambda_n; when the
/// trial exceeds it the contact breaks away, the force becomes mu_d lambda_n along the trial
/// direction and the anchor moves so that the spring carries exactly that force. Break-away is
/// latched for the rest of the tick (so PGS cannot cycle between stick and slip). A slipping contact
/// re-sticks (mu_s again next tick) as soon as the spring alone holds it or its anchor moved slower
/// than restick_speed_m_per_s this tick.
///
/// Damping acts only while penetrating: the rate uses max(0, previous penetration), so no force acts
/// at pen <= 0 (seed eq. 7 would pull at negative depth). A contact without history (new key) is
/// taken to have crossed the surface during this tick (previous penetration 0); the collider's margin
/// gives approaching contacts a history.
///
/// Delassus matrix. For rods with at most dense_max_unknowns unknowns (default 600: 100 elements of
/// 6 DOF, 2.9 MB) Create() precomputes the dense compliance K^-1 once (one solve per unit vector),
/// and a tick's W costs m^2 products of (3 x B)(B x B)(B x 3) blocks from the two nodes of each
/// element, with no solve. Above it, storing K^-1 grows as N^2 (288 MB at 1000 elements), so W is
/// built column by column: 3 solves with the cached factor per contact, O(m N B) per tick.
///
/// Rejected alternative: the seed's staggered scheme (forces from the penetration of the last
/// shape, then one rod solve), kept as ContactScheme::kStaggered for comparison. It is an explicit
/// fixed-point iteration lambda_{k+1} = K (c - W lambda_k) whose error is multiplied by -K W per
/// tick: it converges only while K is below the rod's stiffness at the contact (1/W) and diverges
/// (an ever growing, then clipped, oscillation) above it, which is the normal case for a stiff tooth
/// against a thin file.
///
/// Limits: objects are taken as static (anchors are world points); the linear rod only.
///
/// Solve() and Predict() allocate nothing, lock nothing and throw nothing. Bad numbers (NaN depth,
/// normal or pose, bad material, element out of range) give zero force on the affected contact
/// (or all of them) and a flag, and are counted in the state's warnings.

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

#include "pliant/core/contact_material.h"
#include "pliant/core/linear_rod.h"
#include "pliant/core/rod_collision.h"
#include "pliant/core/rod_loads.h"
#include "pliant/core/rod_solution.h"
#include "pliant/core/status.h"

namespace pliant::core {

/// How contact forces and the rod are solved.
enum class ContactScheme {
  kImplicit,   ///< together: PGS on (W + penalty compliance) (default).
  kStaggered,  ///< the seed's: forces from the collided penetration, then a rod solve.
};

/// How the Delassus matrix W = J K^-1 J^T is formed.
enum class DelassusMode {
  kAuto,             ///< kDense up to RodContactOptions::dense_max_unknowns, else kSolvePerContact.
  kDense,            ///< dense K^-1 precomputed at Create().
  kSolvePerContact,  ///< 3 solves with the cached factor per contact and tick.
};

/// Options of the contact solve (fixed at Create()).
struct RodContactOptions {
  int max_contacts = 256;  ///< capacity of a tick's contact list, >= 1 (as RodCollisionOptions).
  ContactScheme scheme = ContactScheme::kImplicit;
  DelassusMode delassus = DelassusMode::kAuto;
  int dense_max_unknowns = 600;  ///< kAuto: dense K^-1 up to this many rod unknowns, >= 0.
  int max_sweeps = 200;          ///< PGS sweeps per tick, >= 1; running out is counted.
  /// PGS stops when no force component changed by more than this times the largest force
  /// component in a sweep (> 0), or by more than 1e-9 N whatever the largest (the .cpp says
  /// why). Linear convergence at rate rho leaves about tol rho/(1-rho).
  double relative_tolerance = 1e-13;
  double tangential_stiffness_ratio = 1.0;  ///< K_t / K of the friction spring, > 0.
  double restick_speed_m_per_s = 1e-3;      ///< slip slower than this re-sticks (m/s), >= 0.
  bool warm_start = true;  ///< start PGS from last tick's forces of the same contact keys.
  /// Contact patch length (m), >= 0: contacts of one object closer than this along the rod share
  /// its stiffness (ContactLengthWeights, rod_collision.h); 0 = each the full stiffness.
  double contact_patch_m = 0.5e-3;
  double contact_blend_m = 1e-4;  ///< depth over which a neighbour's share phases in (m), > 0.
};

/// Checks options: the error names the field and the rule.
Status ValidateRodContactOptions(const RodContactOptions& options);

/// What a contact did this tick.
enum class ContactPhase {
  kSeparated,  ///< no force (gap open, or the penalty law gave <= 0).
  kSticking,   ///< force inside the friction disk (or frictionless and pressed).
  kSlipping,   ///< on the disk edge, |lambda_t| = mu_d lambda_n; the anchor moved.
  kRejected,   ///< bad input: zero force, see RodContactResult::flags.
};

/// Force and state of one contact after the solve, world frame.
struct ContactForce {
  std::uint64_t key = 0;                                   ///< RodContact::key.
  Eigen::Vector3d force_n = Eigen::Vector3d::Zero();        ///< on the rod (N).
  double normal_force_n = 0.0;                              ///< lambda_n >= 0 (N).
  Eigen::Vector3d tangential_force_n = Eigen::Vector3d::Zero();  ///< friction on the rod (N).
  double penetration_m = 0.0;  ///< at the solved shape, linearised (m); > 0 penetrating.
  /// Rate used by the damper, (pen - max(0, previous pen)) / dt (m/s).
  double penetration_rate_m_per_s = 0.0;
  Eigen::Vector3d point_m = Eigen::Vector3d::Zero();  ///< contact point on the solved rod (m).
  ContactPhase phase = ContactPhase::kSeparated;
};

/// Bits of RodContactResult::flags.
enum RodContactFlag : std::uint32_t {
  kContactFlagBadContact = 1u << 0,   ///< a contact had NaN/Inf, a bad element, t or normal.
  kContactFlagBadMaterial = 1u << 1,  ///< a contact's object index or material was invalid.
  kContactFlagBadTick = 1u << 2,      ///< pose, external loads or dt invalid: all forces zero.
  kContactFlagNotConverged = 1u << 3,  ///< PGS used max_sweeps without meeting the tolerance.
  kContactFlagOverflow = 1u << 4,     ///< more contacts than max_contacts; the rest ignored.
  kContactFlagNotPredicted = 1u << 5,  ///< Solve() without Predict() at this pose: predicted here.
  /// Co-rotational: the residual after the tick's Newton budget was above recovery_residual and
  /// the tick iterated on (up to max_newton_iterations); the force is that of the final shape.
  kContactFlagRecovered = 1u << 6,
  /// The tick's state was implausible (residual still growing or above implausible_residual after
  /// every recovery iteration, or the raw handle force over the scene's physical bound): the force
  /// is zero on this tick, the rod restarts from its last good shape. The safety layer treats it
  /// as a fault (kSafetyImplausibleForce).
  kContactFlagImplausible = 1u << 7,
  /// Co-rotational: recovery did not bring the residual below implausible_residual (finite): the
  /// last good tick's raw force is held for this tick and the rod restarts from its shape. At
  /// most kMaxHeldTicks in a row; the next is implausible.
  kContactFlagHeld = 1u << 8,
  /// Co-rotational, a colliding tick: the rod's Newton path reached the collision's reach twice in
  /// a row (a node as far from the shape the collider looked at as the margin, or the smaller
  /// reach the trust region left) and the tick ended there, not in balance; the next tick
  /// collides the shape it reached and goes on. The force is that shape's.
  kContactFlagTransit = 1u << 9,
};

/// Consecutive held ticks (kContactFlagHeld) before the guard declares the state implausible.
inline constexpr int kMaxHeldTicks = 10;

/// Warning counters carried in the state (every recovered error is counted).
struct RodContactWarnings {
  long bad_contacts = 0;     ///< contacts rejected for bad geometry numbers.
  long bad_materials = 0;    ///< contacts rejected for a bad object index or material.
  long bad_ticks = 0;        ///< ticks with a bad pose, external load or dt.
  long not_converged = 0;    ///< ticks where PGS ran out of sweeps.
  long overflowed = 0;       ///< contacts ignored beyond max_contacts.
  long not_predicted = 0;    ///< Solve() calls without a matching Predict().
  long recovered = 0;        ///< co-rotational ticks that iterated past their budget (kContactFlagRecovered).
  long implausible = 0;      ///< ticks flagged kContactFlagImplausible (zero force, restart).
  long held = 0;             ///< co-rotational ticks flagged kContactFlagHeld (last force held, restart).
  long transit = 0;          ///< co-rotational ticks flagged kContactFlagTransit (ended at the collision's reach).
};

/// Output of a tick. Made by RodContactModel::MakeResult() (capacities reserved).
struct RodContactResult {
  std::vector<ContactForce> contacts;  ///< one per input contact (up to max_contacts), same order.
  RodSolution rod;                     ///< the rod with external and contact loads applied.
  /// What the device renders: force and moment the rod applies to the handle at the clamp point,
  /// world (N, N m); equals -rod.reaction_force_n / -rod.reaction_moment_nm.
  Eigen::Vector3d handle_force_n = Eigen::Vector3d::Zero();
  Eigen::Vector3d handle_moment_nm = Eigen::Vector3d::Zero();
  int sweeps = 0;             ///< PGS sweeps made (0 for the staggered scheme).
  bool converged = true;      ///< PGS met the tolerance.
  double max_force_change_n = 0.0;  ///< largest force change in the last sweep (N).
  /// Complementarity residual at the end (m): max over contacts of |min(A_nn lambda_n, w_n)| (A_nn
  /// the contact's normal compliance, w_n the normal gap surplus) and, for sticking contacts, the
  /// tangential equation's residual. 0 for the staggered scheme.
  double residual_m = 0.0;
  std::uint32_t flags = 0;    ///< RodContactFlag bits of this tick.
};

/// Per-tick state (forces, anchors and penetrations of last tick's contacts by key; the predicted
/// shape; scratch). Made by RodContactModel::MakeState(). Move-only.
class RodContactState {
 public:
  RodContactState();
  ~RodContactState();
  RodContactState(RodContactState&&) noexcept;
  RodContactState& operator=(RodContactState&&) noexcept;

  /// Counters of recovered errors since the state was made.
  const RodContactWarnings& warnings() const;
  /// Forgets the contact history (forces, anchors, penetrations) and the prediction.
  void Forget();

  struct Data;

 private:
  friend class RodContactModel;
  std::unique_ptr<Data> data_;
};

/// The contact model of a factored linear rod: options and, in the dense mode, K^-1. Immutable
/// after Create(). Keeps a pointer to the rod, which must outlive it.
class RodContactModel {
 public:
  RodContactModel();
  ~RodContactModel();
  RodContactModel(RodContactModel&&) noexcept;
  RodContactModel& operator=(RodContactModel&&) noexcept;

  /// Validates the options and builds the model (the dense compliance when used). Allocates.
  static Status Create(const LinearRod& rod, const RodContactOptions& options,
                       RodContactModel* out);

  /// State sized for this model. Allocates. A state may be passed to any model made from the same
  /// rod with the same max_contacts (e.g. to switch scheme in the middle of a run); a state of
  /// another size makes Solve() a bad tick.
  RodContactState MakeState() const;
  /// Result with every capacity reserved. Allocates.
  RodContactResult MakeResult() const;

  /// The shape the collider must run on: the rod at `handle` under `external_loads` (world, num_nodes
  /// entries) and last tick's contact forces (dead loads at their element and segment_t). Stores it
  /// in `state` for Solve(). `predicted` must be sized. False (and a bad-tick warning) when the pose
  /// or the loads are not finite. Allocation-free.
  bool Predict(const Pose& handle, const NodalLoads& external_loads, RodContactState* state,
               RodSolution* predicted) const;

  /// One tick: contact forces for `contacts` (world, found on the predicted shape) with
  /// materials[contact.object], time step `dt_s` (s, > 0), then the rod solution with those forces.
  /// Remembers forces, anchors and penetrations by key for the next tick. Allocation-free.
  void Solve(const Pose& handle, const NodalLoads& external_loads,
             const std::vector<RodContact>& contacts, const std::vector<ContactMaterial>& materials,
             double dt_s, RodContactState* state, RodContactResult* result) const;

  const RodContactOptions& options() const;
  /// True when W comes from the dense K^-1 (false: solves per contact).
  bool dense_compliance() const;
  const LinearRod& rod() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

/// Displacement (world, m) of the point at local coordinate `t` of element `element` given the
/// nodal unknowns `d` of a LinearRod in the assembly frame (LinearRodWorkspace::d after a solve):
/// the element's Hermite interpolation, J d, the transpose of ConsistentPointLoad. For tests and
/// tools.
Eigen::Vector3d ContactPointDisplacement(const LinearRod& rod, const Pose& handle, int element,
                                         double t, const Eigen::VectorXd& d);

}  // namespace pliant::core
