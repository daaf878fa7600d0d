// One haptic tick of the co-rotational rod against the scene (corotational_contact_step.h).
//
// Design note.
//
// What. Quasi-static equilibrium of the co-rotational rod (corotational_rod.h) with penalty
// contacts, solved together in one Newton iteration (implicit penalty):
//
//   r(u) = sum_i G_i(u)^T F_i(u) - f_int(u) = 0,
//   pen_i(u) = c_i - n_i . x_i(u),           x_i = (1 - t) x_e + t x_{e+1}     (capsule axis)
//   lambda_i = max(0, k_n pen_i - (B/dt) max(0, pen_i^prev)),   k_n = K + B/dt  (seed eq. 7)
//   F_i = lambda_i n_i + F_t,i   (Coulomb stick-slip, as rod_contact.h)
//
// The contact point x_i is the point at segment_t on the element's chord: the capsule axis the
// collider measured, so that at the shape it collided the gap equals the collider's depth exactly
// (c_i = pen* + n . x*). Its force goes to the nodes through the consistent point-load map G_i
// (rod_loads.h, ConsistentPointLoad) on the CURRENT chord and chord length, as AccumulateLoads
// does for the co-rotational model: the linear RodContactStep uses the same map on the rest
// chord, so both models agree at small deflection, and with the current chord length the nodal
// loads have exactly the force and the moment of F_i at x_i (force and moment balance of the
// handle against the contacts hold to the residual). The tangent gets the exact derivative of
// the contact term in u at fixed chords, -d(G^T F)/du = G^T A J with J = d x_i / du =
// [(1-t) I, 0, t I, 0] and A = -dF/dx (k_n n n^T; stick: + K_t (I - n n^T); slip: the radial
// return's derivative), so Newton is Newton for any contact stiffness: an implicit penalty is
// stable at any ratio K / k_rod (the staggered scheme's error is multiplied by -K/k_rod per tick).
// G^T A J is unsymmetric; the tangent is factored by block LU anyway. Left out of the tangent:
// the change of G with the chord direction (lambda / l against k_n: a rate change of Newton, not
// a change of the answer). A contact couples only its element's two nodes, so the tangent stays
// block tridiagonal.
//
// Why the chord point and not the element's Hermite curve: the collider's capsules are chords;
// a Hermite point would put the gap a sag of order l theta / 8 away from what was measured.
// G^T is the dual of J only to first order in the local element rotations (G^T = J^T + the
// Hermite bending terms), which costs nothing at convergence: the answer is the root of r(u).
//
// Budget. newton_iterations full steps per tick from last tick's shape (the shape carried in the
// handle frame: the collider runs on it at this tick's pose, DESIGN.md step 3). The tangent is
// re-factored every refactor_every iterations, counted across ticks (modified Newton), and also
// whenever the set of pressed contacts differs from the one in the factor: a stiff contact missing
// from a reused factor would be an explicit penalty, the unstable staggered scheme again. Each
// tick ends with one more evaluation (forces only) of the updated shape, so the reported forces,
// residual and contact states belong to the shape that is output; the next tick starts from that
// evaluation (internal forces in the handle frame do not depend on the pose) unless it re-factors.
//
// Reach (issue 13). On a tick that collides, no node moves farther than the collision margin from
// the shape the collider looked at: a Newton step that would take one beyond is shortened to end on
// that sphere. Why: the collider reports every wall within radius + margin of the collided
// capsules, so within the margin the contact set is complete, and beyond it the rod meets walls
// nobody told it about. Without the bound, recovery iterations in a lumen moved the rod up to 4 mm
// in one tick (the step limit is 5 % of the rod per iteration), the next collision found it deep
// in walls it had not seen, and Newton from there often did not recover: vessel_navigation without
// friction at 120 elements (the scripted stylus) jumped to 15 contacts 1.6 mm deep, held 10 ticks
// and faulted; vessel_probe at 240 elements faulted on 5 119 ticks; with force shading on,
// vessel_probe faulted at 10, 20 and 50 elements (docs/PERFORMANCE.md). A step shortened once and
// followed by one that comes back inside is Newton overshooting, and goes on. A second shortened
// step in a row ends the tick in transit (kContactFlagTransit: not in balance; no recovery, no
// hold): the next tick collides the shape it reached, so a rod that snaps through moves at most a
// margin a tick (0.1 mm: 0.1 m/s) with its contacts known.
//
// A transit can alternate: contact planes fixed for the tick overshoot a curved wall (the file's
// tip in the canal's rounded end went +-0.1 mm sideways every tick, a period-2 cycle at a residual
// of 1). So the reach is a trust region across ticks: halved (down to kMinReachScale) when a
// transit's way turns back against the last one's (the nodes' moves have a negative sum of dot
// products), doubled back up to the margin on any other colliding tick. The cycle then damps to a
// converged tick (canal_niti shaded, 20 elements: 290 warned ticks against 1 484 with a fixed
// reach; 541 with the held tick's stick retry as well, as merged; 567 since the capsule query's
// lowest-index ties, capsule_mesh_query.h).
// kMaxTransitTicks in a row lift the bound for one tick. Every dental scene's rod moves less than
// 0.05 mm within a tick, so the bound never acts there (their traces are unchanged to the bit);
// between collisions the intermediate model keeps its planes and the bound does not apply (the
// motion there is the handle's). With margin 0 there is no reach to keep to, and no bound.
//
// Between collisions (collide_every > 1) the contacts of the last collision are kept with their
// world plane (point_on_mesh, normal) and element/segment_t, and the depth is that of the tangent
// plane at the current shape (objects are static): the intermediate model. Exact for a flat patch.
//
// Distance-field contacts of the nearest wall (RodContact::field_side 0) are not kept on their plane:
// each evaluation re-samples the field at the contact's current axis point (gap r - d(x), normal
// the interpolated gradient), and the tangent takes the field's exact derivative, k_n n (dd/dx)^T
// - lambda dn/dx. Why: inside a lumen the nearest wall's normal turns by about the axis offset
// over the clearance, so planes fixed per tick are the staggered scheme again along the wall (a
// period-2 swing of 30 degrees in canal_niti). Far-side and coherence-kept contacts keep planes.
//
// Friction (rod_contact.h's law): a tangential spring K_t = ratio K from a world anchor set where
// the contact first appears; stick while |F_t| <= mu_s lambda_n, else slip at mu_d lambda_n with
// the break-away latched for the rest of the tick (Newton cannot cycle between the two), and the
// anchor moved at the end of the tick so that the spring carries the slip force.
//
// Rejected alternatives. The staggered scheme (forces from last tick's shape, then a rod solve):
// unstable above K = k_rod. A compliance (Delassus) solve as for the linear rod: W = J K_t^-1 J^T
// needs solves with the factor per contact and per iteration and is exact only for a linear rod;
// with the tangent changing every iteration the stiffness form is simpler and as cheap.

#include "contact_history.h"
#include "pliant/core/corotational_contact_step.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>
#include <utility>

#include "pliant/core/distance_field.h"
#include "pliant/core/rotation.h"

namespace pliant::core {
namespace {

using Matrix3d = Eigen::Matrix3d;
using Vector3d = Eigen::Vector3d;
using Matrix12d = Eigen::Matrix<double, 12, 12>;
using Matrix12x3d = Eigen::Matrix<double, 12, 3>;

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

// Finite, and a rotation to 1e-6 (orthonormal columns, det > 0).
bool PoseOk(const Pose& p) {
  if (!p.rotation.allFinite() || !p.position_m.allFinite()) return false;
  const double orth = (p.rotation.transpose() * p.rotation - Matrix3d::Identity()).cwiseAbs().maxCoeff();
  return orth <= 1e-6 && p.rotation.determinant() > 0.0;
}

// Backward error at which Newton stops: round-off (as CorotationalRod::Solve's accept floor).
constexpr double kRoundOffBackwardError = 1e-13;
// An unbalanced force below this (N) is converged whatever the load: a nanonewton, six orders
// below the device's force resolution.
constexpr double kAbsoluteResidualForceN = 1e-9;
// The guard's residual test is relative to the load, which is tiny as a contact fades: a relative
// residual above implausible_residual is implausible only when the unbalanced force itself is
// above this (N), a tenth of the smallest force steps a hand resolves at the fingertip (about
// 10 % of a 0.1 N reference, the Weber fraction of force, Jones 1989).
constexpr double kImplausibleResidualForceN = 0.01;
// Step limit on nodal translations, as a fraction of the rod length (with max_step_rotation_rad).
constexpr double kMaxStepTranslationOverLength = 0.05;
// Halvings of one recovery step before the next Newton step is taken anyway.
constexpr int kMaxBacktracks = 3;
// Recovery iterations taken as full steps before backtracking may start.
constexpr int kFreeRecoveryIterations = 4;
// Chord steps inside a tick (issue 13). A factor taken earlier in this tick, for the same pressed
// set, serves the next step too when the last step cut the force residual to at most this
// fraction: one tangent assembly and factorisation instead of one per iteration (pliant_bench
// rod at 20 nodes: a Newton iteration with a fresh tangent 26.7 us, with the old factor 7.4 us). Why it holds: over one tick the shape moves by
// one handle step, so the tangent changes little and a chord step contracts about as a Newton
// step does, which the last step's contraction shows; where it does not (a contact switching,
// the rod snapping through), the step before contracted poorly and a fresh factor is taken as
// before. Measured on cavity_molar, co-rotational, 20 elements: after each 23 um encoder step
// of the simulated device the first Newton step cuts the residual 0.63 -> 0.13 (ratio 0.21) and
// the chord after it 0.13 -> 3.9e-4 (3e-3), where a fresh tangent reached 4.8e-7; the tick's
// cost p99 86 -> 66 us, the forces within 1e-6 of their rms tick by tick (docs/ACCURACY.md). 0.5 added
// recovery ticks (8 -> 14); 0.1 left the jump ticks unchanged (0.21 > 0.1). Recovery keeps fresh
// factors (its steps cross contact switches), and so does the tick after a recovery: with chords
// there too the shipped vessel_navigation-bad script, which recovers on 1 571 ticks where the
// guidewire's contacts flip between lumen facets, ran into 10 held ticks in a row and one
// implausible_force fault at 4.17 s. refactor_every still bounds a factor's age across ticks.
constexpr double kChordContraction = 0.25;
// Transit ticks (the design note's Reach) in a row before one tick runs without the bound: 0.1 s,
// 10 mm of travel at the default 0.1 mm margin, farther than any shipped rod snaps.
constexpr int kMaxTransitTicks = 100;
// The smallest reach, as a fraction of the margin, that halving on reversals goes down to (1.6 um at
// the default 0.1 mm margin: below the simulated device's 23 um encoder step).
constexpr double kMinReachScale = 1.0 / 64.0;

// A contact remembered from last tick, by key.
struct Record {
  std::uint64_t key = 0;
  Vector3d anchor_w = Vector3d::Zero();  // friction anchor, world (m)
  double penetration = 0.0;              // at the end of the tick (m)
  bool slipping = false;
};

// Per-contact data of a tick.
struct Slot {
  bool valid = false;
  int element = 0;
  double t = 0.0;
  // World data (fixed for the tick): the plane pen(x) = plane_w - n_w . x, the anchor.
  Vector3d n_w = Vector3d::UnitZ();
  double plane_w = 0.0;
  Vector3d anchor_w = Vector3d::Zero();
  // Material and history.
  double k_n = 0.0, b_hat = 0.0, k_t = 0.0, mu_s = 0.0, mu_d = 0.0;
  double pen_prev = 0.0;  // max(0, last tick's penetration)
  bool slipping_prev = false;
  bool latched = false;  // broke away this tick
  bool active = false;   // carries a normal force (pressed; or frozen on, see Impl::freeze)
  bool frozen_on = false;  // pressed when the active set was frozen
  // Handle frame, this tick.
  Vector3d n_h = Vector3d::UnitZ();
  double plane_h = 0.0;
  Vector3d anchor_h = Vector3d::Zero();
  // A nearest-wall contact of the distance field, re-sampled at each evaluation (see Impl::
  // EvaluateContacts): the field, object <- handle, the capsule radius at t, and the last sample's
  // d n / d x (handle frame) while it holds.
  const DistanceField* field = nullptr;
  Matrix3d to_object = Matrix3d::Identity();
  Vector3d to_object_m = Vector3d::Zero();
  double radius = 0.0;
  bool resampled = false;
  Matrix3d curvature_h = Matrix3d::Zero();
  Vector3d distance_gradient_h = Vector3d::Zero();  // d distance / d x of the last sample
  // Last evaluation.
  Vector3d x_h = Vector3d::Zero();  // contact point (m)
  double pen = 0.0;
  double lambda_n = 0.0;
  Vector3d force_h = Vector3d::Zero();       // total, on the rod (N)
  Vector3d tangential_h = Vector3d::Zero();  // friction part (N)
  bool on_cone = false;                      // slipping in the last evaluation
  Matrix3d a = Matrix3d::Zero();             // -dF/dx (N/m)
};

}  // namespace

struct CorotationalContactStep::Impl {
  const CorotationalRod* rod = nullptr;
  CorotationalContactStepDef def;
  std::vector<CollisionObject> objects;
  RodCollider collider;
  RodCapsules capsules;
  ForceFilter force_filter, moment_filter;
  CorotationalState state;
  std::vector<RodContact> contacts;  // of the last collision (world)
  bool have_collision = false;
  int since_collision = 0;  // ticks since the last collision
  long tick = 0;
  long factorizations = 0;
  std::uint64_t factor_signature = 0;  // pressed contacts in the current factor
  double residual = 0.0;
  double residual_force_n = 0.0;  // the last evaluation's unit-scaled max residual (N)
  // Recovery's last resort against Newton cycling across contact switches: the pressed set is
  // frozen (a contact pressed then keeps its spring even at a negative gap, one that was not stays
  // off), which makes the tick's problem smooth; set per tick.
  bool freeze = false;
  // A held tick's retry: every pressed contact sticks on its spring, without the Coulomb cone
  // (see Step, the held tick). Set per tick.
  bool stick_only = false;
  bool last_recovered = false;  // the last tick ran recovery iterations
  int restarts_in_row = 0;        // consecutive implausible ticks (the second restarts from rest)
  int held_in_row = 0;            // consecutive held ticks
  int transit_in_row = 0;         // consecutive transit ticks (the design note's Reach)
  double reach_scale = 1.0;       // the reach over the margin, in [kMinReachScale, 1] (Reach)
  // Node positions (handle frame): the shape the collider looked at this tick, and each node's
  // way from its collided position in the last transit tick.
  std::vector<Vector3d> collided_position, last_transit_move;
  Vector3d last_force = Vector3d::Zero(), last_moment = Vector3d::Zero();  // last accepted raw (N, N m)
  RodContactWarnings warnings;
  // Contacts of this tick and the history by key (prev sorted through `order`).
  std::vector<Slot> slots;
  std::vector<Record> prev, next;
  std::vector<int> order;
  int num_prev = 0;
  std::vector<double> weights;  // contact length weights (ContactLengthWeights)
  double resample_gap_m = 0.0;  // a quarter of the collision margin (EvaluateContacts)
  std::vector<int> weight_order;  // ContactLengthWeights' scratch
  NodalLoads contact_loads;  // nodal equivalents of the contact forces, handle frame
  const std::vector<LoadDef> no_loads{};  // the step applies no loads but the contacts'
  // The evaluation of the current shape (forces only, no contacts) kept for the next iteration.
  bool cached = false;
  Eigen::VectorXd cached_residual;
  Eigen::Matrix<double, 6, 1> cached_clamp = Eigen::Matrix<double, 6, 1>::Zero();
  // The last good shape (end of the last tick with a residual <= recovery_residual), handle frame.
  // A tick's shape becomes good only when the next tick starts without a restart in between (the
  // tool tick's force bound may still reject the tick after Step() returned): it is a candidate
  // until then.
  bool have_good = false, have_candidate = false;
  std::vector<Vector3d> good_displacement, good_position;
  std::vector<Eigen::Quaterniond, Eigen::aligned_allocator<Eigen::Quaterniond>> good_rotation;
  std::vector<Vector3d> candidate_displacement, candidate_position;
  std::vector<Eigen::Quaterniond, Eigen::aligned_allocator<Eigen::Quaterniond>> candidate_rotation;

  int Find(std::uint64_t key) const {
    return internal::FindRecordByKey(prev, order, num_prev, key);
  }

  void Forget() {
    num_prev = 0;
    have_collision = false;
    since_collision = 0;
    contacts.clear();
  }

  // Gap, normal force and friction of every contact at the current node positions. Returns a
  // signature of the pressed set (for the factor reuse rule).
  std::uint64_t EvaluateContacts();
  // Adds the contact forces to the residual (and their stiffness to the tangent when `tangent`);
  // the chords must be those of the current shape (after Evaluate()). Returns the force residual.
  double AddContacts(bool tangent);
  // Evaluate() of the current shape (or its cached copy) plus the contacts.
  double EvaluateAll(bool tangent);
  // The stop rule: the force residual at the tolerance, or the backward error at round-off, or
  // the unbalanced force itself below kAbsoluteResidualForceN (at rest the load and the
  // displacements vanish, so both relative measures degenerate: a hooked explorer's kinked rest
  // shape carries round-off internal forces of about 1e-10 N, relative residual ~1, and every
  // tick ran the whole recovery).
  bool Converged(double rho) const {
    return rho <= def.tolerance || state.backward_error <= kRoundOffBackwardError ||
           residual_force_n <= kAbsoluteResidualForceN;
  }
  void BadTick(RodContactStepOutput* out);
  // The guard: back to the last good shape (rest before any), history and filters forgotten.
  void Restore();
  // An implausible tick: zero force at once, the rod restored; `handle` fills the output's rod.
  void Implausible(const Pose& handle, RodContactStepOutput* out);
};

Status ValidateCorotationalContactStepDef(const CorotationalContactStepDef& d) {
  const std::string w = "co-rotational contact step: ";
  if (d.max_contacts < 1) {
    return Status::Error(w + "\"max_contacts\" must be >= 1 (got " + std::to_string(d.max_contacts) +
                         ")");
  }
  if (d.newton_iterations < 1) {
    return Status::Error(w + "\"newton_iterations\" must be >= 1 (got " +
                         std::to_string(d.newton_iterations) + ")");
  }
  if (d.refactor_every < 1) {
    return Status::Error(w + "\"refactor_every\" must be >= 1 (got " +
                         std::to_string(d.refactor_every) + ")");
  }
  if (d.collide_every < 1) {
    return Status::Error(w + "\"collide_every\" must be >= 1 (got " +
                         std::to_string(d.collide_every) + ")");
  }
  if (!std::isfinite(d.tangential_stiffness_ratio) || !(d.tangential_stiffness_ratio > 0.0)) {
    return Status::Error(w + "\"tangential_stiffness_ratio\" must be finite and > 0 (got " +
                         Num(d.tangential_stiffness_ratio) + ")");
  }
  if (!std::isfinite(d.restick_speed_m_per_s) || d.restick_speed_m_per_s < 0.0) {
    return Status::Error(w + "\"restick_speed_m_per_s\" must be finite and >= 0 (got " +
                         Num(d.restick_speed_m_per_s) + ")");
  }
  if (!std::isfinite(d.tolerance) || !(d.tolerance > 0.0)) {
    return Status::Error(w + "\"tolerance\" must be finite and > 0 (got " + Num(d.tolerance) + ")");
  }
  if (!std::isfinite(d.recovery_residual) || !(d.recovery_residual > 0.0)) {
    return Status::Error(w + "\"recovery_residual\" must be finite and > 0 (got " +
                         Num(d.recovery_residual) + ")");
  }
  if (d.max_newton_iterations < 1) {
    return Status::Error(w + "\"max_newton_iterations\" must be >= 1 (got " +
                         std::to_string(d.max_newton_iterations) + ")");
  }
  if (!std::isfinite(d.implausible_residual) || !(d.implausible_residual >= d.recovery_residual)) {
    return Status::Error(w + "\"implausible_residual\" must be finite and >= recovery_residual (got " +
                         Num(d.implausible_residual) + ")");
  }
  if (!std::isfinite(d.contact_patch_m) || d.contact_patch_m < 0.0) {
    return Status::Error(w + "\"contact_patch_m\" must be finite and >= 0 (got " +
                         Num(d.contact_patch_m) + ")");
  }
  if (!std::isfinite(d.max_step_rotation_rad) || !(d.max_step_rotation_rad > 0.0)) {
    return Status::Error(w + "\"max_step_rotation_rad\" must be finite and > 0 (got " +
                         Num(d.max_step_rotation_rad) + ")");
  }
  return Status::Ok();
}

CorotationalContactStep::CorotationalContactStep() = default;
CorotationalContactStep::~CorotationalContactStep() = default;
CorotationalContactStep::CorotationalContactStep(CorotationalContactStep&&) noexcept = default;
CorotationalContactStep& CorotationalContactStep::operator=(CorotationalContactStep&&) noexcept =
    default;

Status CorotationalContactStep::Create(const CorotationalRod& rod,
                                       std::vector<CollisionObject> objects,
                                       const CorotationalContactStepDef& def,
                                       CorotationalContactStep* out) {
  if (Status st = ValidateCorotationalContactStepDef(def); !st.ok()) return st;
  // 1. Objects: a body each and a valid material.
  for (size_t i = 0; i < objects.size(); ++i) {
    if (objects[i].body == nullptr) {
      return Status::Error("co-rotational contact step: object " + std::to_string(i) +
                           " has no body");
    }
    const Status st = ValidateContactMaterial(objects[i].material);
    if (!st.ok()) {
      return Status::Error("co-rotational contact step: object " + std::to_string(i) + ": " +
                           st.message());
    }
  }
  // 2. Collider (same capacity as the contact list), filters, rod state and scratch.
  auto impl = std::make_unique<Impl>();
  impl->rod = &rod;
  impl->def = def;
  impl->def.collision.max_contacts = def.max_contacts;
  const RodModel& model = rod.model();
  Status st = impl->collider.Reset(model.num_elements, static_cast<int>(objects.size()),
                                   impl->def.collision);
  if (!st.ok()) return st;
  st = ForceFilter::Create(def.filter, &impl->force_filter);
  if (!st.ok()) return st;
  st = ForceFilter::Create(def.filter, &impl->moment_filter);
  if (!st.ok()) return st;
  impl->state = rod.MakeState();
  impl->capsules = MakeRodCapsules(model);
  impl->contacts.reserve(def.max_contacts);
  impl->slots.assign(def.max_contacts, Slot());
  impl->prev.assign(def.max_contacts, Record());
  impl->next.assign(def.max_contacts, Record());
  impl->order.assign(def.max_contacts, 0);
  impl->weights.reserve(def.max_contacts);
  impl->weight_order.reserve(def.max_contacts);
  impl->resample_gap_m = 0.25 * std::max(impl->def.collision.margin_m, 1e-6);
  impl->contact_loads.Resize(model.num_nodes);
  impl->cached_residual.setZero(6 * model.num_elements);
  impl->good_displacement = impl->state.displacement_m;
  impl->good_position = impl->state.position_m;
  impl->good_rotation = impl->state.rotation;
  impl->candidate_displacement = impl->state.displacement_m;
  impl->candidate_position = impl->state.position_m;
  impl->candidate_rotation = impl->state.rotation;
  impl->collided_position = impl->state.position_m;
  impl->last_transit_move = impl->state.position_m;
  impl->objects = std::move(objects);
  out->impl_ = std::move(impl);
  return Status::Ok();
}

RodContactStepOutput CorotationalContactStep::MakeOutput() const {
  RodContactStepOutput out;
  const int nodes = impl_->rod->model().num_nodes;
  out.contacts.reserve(impl_->def.max_contacts);
  out.solve.contacts.reserve(impl_->def.max_contacts);
  out.solve.rod.Resize(nodes);
  out.predicted.Resize(nodes);
  return out;
}

std::uint64_t CorotationalContactStep::Impl::EvaluateContacts() {
  const CorotationalState& s = state;
  std::uint64_t signature = 0;
  const int count = static_cast<int>(contacts.size());
  for (int i = 0; i < count; ++i) {
    Slot& c = slots[i];
    if (!c.valid) continue;
    // 1. Point on the chord, gap, normal force.
    c.x_h = (1.0 - c.t) * s.position_m[c.element] + c.t * s.position_m[c.element + 1];
    // Only contacts near pressing are re-sampled: one the last plane puts more than a quarter of
    // the margin away cannot press within the step, and its force is zero either way (most of a
    // canal's 70-90 contacts are such margin contacts; re-sampling them all: the canal_niti tick's
    // p50 20.4 us, against 17.0 us like this, co-rotational, 20 elements).
    if (c.field != nullptr && c.plane_h - c.n_h.dot(c.x_h) > -resample_gap_m) {
      // The wall as the field has it at this iterate, not the plane of the collided shape: inside
      // a lumen the wall's normal turns fast with the axis point (by about the offset over the gap
      // left between rod and wall), and planes fixed per tick then move the rod along themselves
      // until the next tick's normal pushes it back. Measured in canal_niti at 20 elements: the
      // nearest-wall normals swung 30 degrees in a period-2 cycle, and 397 of 10 001 ticks ran
      // recovery iterations. Kept to the plane last found where the axis is inside the solid
      // (d <= 0: the nearest surface is untrustworthy past a wall's medial surface) or outside the
      // blocks.
      // The derivatives only for a contact that presses (a few of them): a second, full sample.
      // A contact that pressed at the last evaluation most likely presses again: its one sample
      // takes the derivatives at once (Sample returns the same distance and normal with them).
      DistanceSample ds;
      const Vector3d x_o = c.to_object * c.x_h + c.to_object_m;
      // (`active` is still the last evaluation's here; Step resets it for each tick's first.)
      const bool with_derivatives = c.active || (freeze && c.frozen_on);
      if (c.field->Sample(x_o, &ds, with_derivatives) && ds.distance_m > 0.0) {
        c.n_h = c.to_object.transpose() * ds.normal;
        c.plane_h = c.radius - ds.distance_m + c.n_h.dot(c.x_h);
        c.resampled = true;
        if (c.k_n * (c.radius - ds.distance_m) - c.b_hat > 0.0 || (freeze && c.frozen_on)) {
          if (!with_derivatives) c.field->Sample(x_o, &ds, true);
          c.curvature_h = c.to_object.transpose() * ds.normal_jacobian * c.to_object;
          c.distance_gradient_h = c.to_object.transpose() * ds.distance_gradient;
        } else {
          c.curvature_h.setZero();
          c.distance_gradient_h = c.n_h;
        }
      } else {
        c.resampled = false;
      }
    } else {
      c.resampled = false;
    }
    c.pen = c.plane_h - c.n_h.dot(c.x_h);
    const double ln = c.k_n * c.pen - c.b_hat;
    c.on_cone = false;
    c.tangential_h.setZero();
    c.active = freeze ? c.frozen_on : ln > 0.0;
    if (!c.active) {
      c.lambda_n = 0.0;
      c.force_h.setZero();
      c.a.setZero();
      continue;
    }
    c.lambda_n = ln;
    const Matrix3d nn = c.n_h * c.n_h.transpose();
    if (c.resampled) {
      // A re-sampled wall: -d(lambda n)/dx = k_n n (d d/dx)^T - lambda dn/dx, the exact derivative
      // of the interpolated field. The gap's own gradient, not n: near a lumen's medial surface the
      // stored gradients disagree and d changes far slower than along n (with n n^T Newton crept
      // there by 0.57-0.73 a step). The curvature term: a concave wall stiffens the rod toward the
      // lumen's axis; left out, Newton overshoots along the wall as the fixed planes did.
      c.a = c.k_n * c.n_h * c.distance_gradient_h.transpose() - ln * c.curvature_h;
    } else {
      c.a = c.k_n * nn;
    }
    // 2. Friction: stick trial from the anchor, radial return onto the disk when outside.
    if (c.mu_s > 0.0 && ln > 0.0) {
      const Vector3d d = c.x_h - c.anchor_h;
      const Vector3d trial = -c.k_t * (d - c.n_h.dot(d) * c.n_h);
      const double tt = trial.norm();
      const double limit = (c.latched || c.slipping_prev) ? c.mu_d : c.mu_s;
      if (tt <= limit * ln || stick_only) {
        c.tangential_h = trial;
        c.a += c.k_t * (Matrix3d::Identity() - nn);
      } else {
        c.latched = true;
        c.on_cone = true;
        const Vector3d dir = trial / tt;
        c.tangential_h = c.mu_d * ln * dir;
        // -d(mu_d lambda_n dir)/dx: the normal force's change along dir, and dir's turning.
        c.a += c.mu_d * c.k_n * dir * c.n_h.transpose() +
               (c.mu_d * ln * c.k_t / tt) * (Matrix3d::Identity() - nn - dir * dir.transpose());
      }
    }
    c.force_h = ln * c.n_h + c.tangential_h;
    // 3. The pressed set and each one's friction phase: keys mixed in order (the golden-ratio
    //    constant of splitmix64).
    signature = (signature ^ (2 * contacts[i].key + (c.on_cone ? 1 : 0))) * 0x9E3779B97F4A7C15ull + 1;
  }
  return signature;
}

double CorotationalContactStep::Impl::AddContacts(bool tangent) {
  CorotationalState& s = state;
  const RodModel& model = rod->model();
  contact_loads.SetZero();
  // 1. Nodal equivalents G^T F on the current chord, and the stiffness G^T A J.
  const int count = static_cast<int>(contacts.size());
  for (int i = 0; i < count; ++i) {
    const Slot& c = slots[i];
    if (!c.valid || !c.active) continue;
    const int e = c.element;
    const Vector3d& e1 = s.chord[e];
    const double l = s.chord_length[e], t = c.t;
    const double x2 = t * t, x3 = x2 * t;
    const double n1 = 1.0 - 3.0 * x2 + 2.0 * x3, n2 = l * (t - 2.0 * x2 + x3);
    const double n3 = 3.0 * x2 - 2.0 * x3, n4 = l * (x3 - x2);
    const Matrix3d axial = e1 * e1.transpose();
    const Matrix3d transverse = Matrix3d::Identity() - axial;
    const Matrix3d skew = (Matrix3d() << 0.0, -e1.z(), e1.y(), e1.z(), 0.0, -e1.x(), -e1.y(),
                           e1.x(), 0.0)
                              .finished();
    // G (12 x 3): (f1, m1, f2, m2) per unit force, ConsistentPointLoad's map in matrix form.
    Matrix12x3d g;
    g.block<3, 3>(0, 0) = (1.0 - t) * axial + n1 * transverse;
    g.block<3, 3>(3, 0) = n2 * skew;
    g.block<3, 3>(6, 0) = t * axial + n3 * transverse;
    g.block<3, 3>(9, 0) = n4 * skew;
    const Eigen::Matrix<double, 12, 1> f = g * c.force_h;
    contact_loads.force_n[e] += f.segment<3>(0);
    contact_loads.moment_nm[e] += f.segment<3>(3);
    contact_loads.force_n[e + 1] += f.segment<3>(6);
    contact_loads.moment_nm[e + 1] += f.segment<3>(9);
    if (tangent) {
      // G A J with J = [(1-t) I, 0, t I, 0]: only the translation columns are non-zero.
      const Matrix12x3d ga = g * c.a;
      Matrix12d k = Matrix12d::Zero();
      k.block<12, 3>(0, 0) = (1.0 - t) * ga;
      k.block<12, 3>(0, 6) = t * ga;
      s.tangent.AddChainElement(e, k);
    }
  }
  // 2. Into the residual (nodes 1..n) and the clamp's loads (node 0, for the reaction); the
  //    force residual as Evaluate() measures it.
  s.external.force_n[0] = contact_loads.force_n[0];
  s.external.moment_nm[0] = contact_loads.moment_nm[0];
  double rn = 0.0, fn = 0.0, dn = 0.0;
  const double len = model.length_m, inv_l = 1.0 / len;
  for (int i = 1; i < model.num_nodes; ++i) {
    for (int k = 0; k < 3; ++k) {
      const double f = contact_loads.force_n[i][k], mo = contact_loads.moment_nm[i][k];
      double& rf = s.residual[6 * (i - 1) + k];
      double& rm = s.residual[6 * (i - 1) + 3 + k];
      rf += f;
      rm += mo;
      rn = std::max({rn, std::abs(rf), inv_l * std::abs(rm)});
      fn = std::max({fn, std::abs(f), inv_l * std::abs(mo)});
    }
    dn = std::max({dn, s.displacement_m[i].cwiseAbs().maxCoeff(),
                   len * QuaternionAngle(s.rotation[i])});
  }
  const Vector3d rf0 = s.clamp_force.head<3>() - s.external.force_n[0];
  const Vector3d rm0 = s.clamp_force.tail<3>() - s.external.moment_nm[0];
  const double load = std::max({fn, rf0.cwiseAbs().maxCoeff(), inv_l * rm0.cwiseAbs().maxCoeff()});
  const double den = rod->scaled_stiffness_norm() * dn + fn;
  s.backward_error = den > 0.0 ? rn / den : rn;
  residual_force_n = rn;
  if (!std::isfinite(rn) || !std::isfinite(load)) return std::numeric_limits<double>::infinity();
  return load > 0.0 ? rn / load : rn;
}

double CorotationalContactStep::Impl::EvaluateAll(bool tangent) {
  CorotationalState& s = state;
  if (cached) {
    // The shape has not changed since its last evaluation (internal forces in the handle frame
    // do not depend on the pose): reuse it, and assemble the tangent from the element kinematics
    // it kept when one is wanted now. The lazy tangent (Step, 4) evaluates the forces first and
    // the tangent only when a step is needed after all; re-evaluating the forces then cost a
    // third of the tangent's evaluation (canal_niti, field, 20 elements: a force evaluation
    // 6 us, one with the tangent 20 us). The same values either way, to the bit.
    s.residual = cached_residual;
    s.clamp_force = cached_clamp;
    s.external.SetZero();
    if (tangent) rod->AssembleTangent(&s);
  } else {
    rod->Evaluate(no_loads, 1.0, tangent, &s);
    cached_residual = s.residual;
    cached_clamp = s.clamp_force;
    cached = true;
  }
  return AddContacts(tangent);
}

void CorotationalContactStep::Impl::BadTick(RodContactStepOutput* out) {
  out->contacts.clear();
  out->collision = RodCollisionStats();
  out->collision.objects = static_cast<int>(objects.size());
  out->collision.rejected_input = true;
  out->solve.contacts.clear();
  out->solve.handle_force_n.setZero();
  out->solve.handle_moment_nm.setZero();
  out->solve.sweeps = 0;
  out->solve.converged = false;
  out->solve.max_force_change_n = 0.0;
  out->solve.residual_m = 0.0;
  out->solve.flags = kContactFlagBadTick;
  ++warnings.bad_ticks;
  // Zero force at once (not through the filter ramp) and no history across the fault.
  force_filter.Reset();
  moment_filter.Reset();
  out->handle_force_n.setZero();
  out->handle_moment_nm.setZero();
  Forget();
}

void CorotationalContactStep::Impl::Restore() {
  CorotationalState& s = state;
  have_candidate = false;
  last_force.setZero();
  last_moment.setZero();
  // Escalation: a restart right after a restart goes back to rest (the good shape did not help).
  ++restarts_in_row;
  if (restarts_in_row > 1) have_good = false;
  if (have_good) {
    // Same sizes: element-wise copies, no allocation.
    s.displacement_m = good_displacement;
    s.position_m = good_position;
    s.rotation = good_rotation;
  } else {
    rod->Reset(&s);
  }
  s.factor_valid = false;
  s.iterations_since_factor = 0;
  cached = false;
  transit_in_row = 0;
  reach_scale = 1.0;
  force_filter.Reset();
  moment_filter.Reset();
  Forget();
}

void CorotationalContactStep::Impl::Implausible(const Pose& handle, RodContactStepOutput* out) {
  Restore();
  ++warnings.implausible;
  out->contacts.clear();
  out->solve.contacts.clear();
  rod->Fill(state, handle, &out->solve.rod);
  out->solve.handle_force_n.setZero();
  out->solve.handle_moment_nm.setZero();
  out->solve.converged = false;
  out->solve.max_force_change_n = 0.0;
  out->solve.residual_m = 0.0;
  out->solve.flags |= kContactFlagImplausible;
  out->handle_force_n.setZero();
  out->handle_moment_nm.setZero();
  ++tick;
}

void CorotationalContactStep::Step(const Pose& handle, double dt_s, RodContactStepOutput* out) {
  Impl& m = *impl_;
  const RodModel& model = m.rod->model();
  CorotationalState& s = m.state;
  out->solve.flags = 0;
  if (m.have_candidate) {
    // Last tick was accepted: its shape is the good one now.
    m.restarts_in_row = 0;
    std::swap(m.good_displacement, m.candidate_displacement);
    std::swap(m.good_position, m.candidate_position);
    std::swap(m.good_rotation, m.candidate_rotation);
    m.have_good = true;
    m.have_candidate = false;
  }
  if (!PoseOk(handle) || !std::isfinite(dt_s) || !(dt_s > 0.0)) {
    m.BadTick(out);
    return;
  }
  const Matrix3d& rot = handle.rotation;
  const Vector3d& pos = handle.position_m;

  // 1. The predicted shape: last tick's shape (handle frame) at this tick's pose.
  for (int i = 0; i < model.num_nodes; ++i) {
    m.capsules.node_position_m[i] = rot * s.position_m[i] + pos;
  }
  m.rod->Fill(s, handle, &out->predicted);

  // 2. Collide it every collide_every ticks; between, keep the last collision's contacts.
  using Clock = std::chrono::steady_clock;
  const Clock::time_point t_start = Clock::now();
  out->collision_ns = 0;
  out->solve_ns = 0;
  const bool collide = !m.have_collision || m.since_collision >= m.def.collide_every;
  m.since_collision = collide ? 1 : m.since_collision + 1;
  out->full_update = collide;
  if (collide) {
    m.collider.Collide(m.objects, m.capsules, &m.contacts, &out->collision);
    out->collision_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - t_start).count();
    m.have_collision = !out->collision.rejected_input;
    if (out->collision.dropped_contacts > 0) {
      out->solve.flags |= kContactFlagOverflow;
      m.warnings.overflowed += out->collision.dropped_contacts;
    }
  } else {
    out->collision = RodCollisionStats();
    out->collision.objects = static_cast<int>(m.objects.size());
    out->collision.contacts = static_cast<int>(m.contacts.size());
  }
  out->contacts = m.contacts;  // capacity reserved: no allocation

  // 3. Each contact: validity, its plane and material (its stiffness shared along a line
  //    contact: ContactLengthWeights), its history by key, in the handle frame.
  const int count = static_cast<int>(m.contacts.size());
  ContactLengthWeights(m.contacts, m.def.contact_patch_m,
                       m.def.collision.margin_m > 0.0 ? m.def.collision.margin_m : 1e-5, &m.weights,
                       &m.weight_order);
  for (int i = 0; i < count; ++i) {
    const RodContact& c = m.contacts[i];
    Slot& sl = m.slots[i];
    sl.valid = false;
    const double nn = c.normal.norm();
    if (c.element < 0 || c.element >= model.num_elements || !std::isfinite(c.segment_t) ||
        c.segment_t < -1e-9 || c.segment_t > 1.0 + 1e-9 || !c.normal.allFinite() ||
        !(std::abs(nn - 1.0) <= 1e-6) || !std::isfinite(c.penetration_depth_m) ||
        !c.point_on_rod_m.allFinite() || c.object < 0 ||
        c.object >= static_cast<int>(m.objects.size())) {
      out->solve.flags |= kContactFlagBadContact;
      ++m.warnings.bad_contacts;
      continue;
    }
    sl.valid = true;
    sl.element = c.element;
    sl.t = std::clamp(c.segment_t, 0.0, 1.0);
    sl.n_w = c.normal / nn;
    // pen(x) = pen* - n . (x - x*): the collider's depth at the point it measured.
    sl.plane_w = c.penetration_depth_m + sl.n_w.dot(c.point_on_rod_m);
    const ContactMaterial& mat = m.objects[c.object].material;
    const double w = m.weights[i];
    sl.k_n = w * (mat.stiffness_n_per_m + mat.damping_n_s_per_m / dt_s);
    sl.k_t = w * m.def.tangential_stiffness_ratio * mat.stiffness_n_per_m;
    sl.mu_s = mat.mu_static;
    sl.mu_d = mat.mu_dynamic;
    sl.latched = false;
    const int p = m.Find(c.key);
    if (p >= 0) {
      const Record& r = m.prev[p];
      sl.anchor_w = r.anchor_w;
      sl.pen_prev = std::max(0.0, r.penetration);
      sl.slipping_prev = r.slipping;
    } else {
      sl.anchor_w = c.point_on_rod_m;
      sl.pen_prev = 0.0;
      sl.slipping_prev = false;
    }
    sl.b_hat = w * (mat.damping_n_s_per_m / dt_s) * sl.pen_prev;
    sl.n_h = rot.transpose() * sl.n_w;
    sl.plane_h = sl.plane_w - sl.n_w.dot(pos);
    sl.anchor_h = rot.transpose() * (sl.anchor_w - pos);
    sl.field = nullptr;
    sl.resampled = false;
    sl.active = false;
    const CollisionObject& object = m.objects[c.object];
    if (c.field_side == 0 && !c.persisted && object.field != nullptr) {
      // object <- handle: x_o = R_o^T (rot x_h + pos - p_o).
      sl.field = object.field;
      sl.to_object = object.pose.rotation.transpose() * rot;
      sl.to_object_m = object.pose.rotation.transpose() * (pos - object.pose.position_m);
      sl.radius = (1.0 - sl.t) * m.capsules.radius_a_m[c.element] + sl.t * m.capsules.radius_b_m[c.element];
    }
    if (!collide) {
      // The kept contact as it stands at the predicted shape.
      const Vector3d x = (1.0 - sl.t) * m.capsules.node_position_m[c.element] +
                         sl.t * m.capsules.node_position_m[c.element + 1];
      out->contacts[i].point_on_rod_m = x;
      out->contacts[i].penetration_depth_m = sl.plane_w - sl.n_w.dot(x);
    }
  }

  // 4. Newton on rod and contacts together: newton_iterations steps, then the evaluation of the
  //    final shape. Re-factor every refactor_every iterations or when the pressed set changed.
  //    Modified Newton can diverge with a stale factor once the tangent has moved far (stiff
  //    contacts sliding, large rotations): an iteration that would step from a residual larger
  //    than the previous one with a stale factor re-factors first, and a tick that ends with a
  //    larger residual than it started with drops the factor for the next tick. A tick stops
  //    early at the tolerance or once the backward error is at round-off (kRoundOffBackwardError:
  //    below it no iteration changes the answer). A tick whose budget leaves the residual above
  //    recovery_residual iterates on with fresh factors up to max_newton_iterations (recovery).
  const int budget = m.def.newton_iterations;
  const int cap = std::max(budget, m.def.max_newton_iterations);
  int limit = budget;
  int iterations = 0, factorizations = 0;
  double rho = 0.0, previous_rho = std::numeric_limits<double>::infinity(), first_rho = 0.0;
  bool factored_this_tick = false, recovering = false, failed = false, stepped = false;
  double rho_before_step = std::numeric_limits<double>::infinity(), step_alpha = 1.0;
  int backtracks = 0;
  m.freeze = false;
  // The tick after a held one retries with every contact sticking: Newton across the cone's
  // radial return can diverge where the friction direction turns fast at a small load (canal
  // negotiation, the good script at 8.2 s: two slipping contacts of 13 mN, the residual 0.12 ->
  // 8.2 in the recovery iterations, the same on each of 10 retries from the good shape, then the
  // guard's fault). Without the cone the tick's problem is smooth and that tick converged in two
  // iterations; its friction force may exceed the cone for that one tick, and the Coulomb law
  // resumes on the next.
  m.stick_only = m.held_in_row > 0;
  // Reach (design note): on a colliding tick no node leaves reach_m of the collided shape.
  const double reach_m = m.def.collision.margin_m * m.reach_scale;
  const bool bound_motion = collide && reach_m > 0.0 && m.transit_in_row < kMaxTransitTicks;
  bool transit = false, shortened = false;
  if (bound_motion) m.collided_position = s.position_m;
  for (int it = 0;; ++it) {
    const std::uint64_t signature = m.EvaluateContacts();
    bool last = it >= limit;
    bool refactor = !last && (!s.factor_valid ||
                              s.iterations_since_factor >= m.def.refactor_every ||
                              signature != m.factor_signature);
    // A chord step may follow (kChordContraction): a factor of this tick, same pressed set.
    const bool may_chord = factored_this_tick && !recovering && !m.last_recovered && s.factor_valid &&
                           signature == m.factor_signature;
    if (refactor) {
      // Lazy tangent: the forces alone first, the tangent only if a step is needed after all (a
      // tangent assembled for a shape found converged was thrown away: at 20 elements 14 of the
      // 20 us of an evaluation with it). The tangent then comes from the element kinematics that
      // the force evaluation kept (EvaluateAll), so being lazy costs nothing when the step is
      // needed; it saves the tangent wherever the shape turns out converged, the last iteration
      // of every recovery among them. The forces are the same either way, so the answer is the
      // same to the bit.
      rho = m.EvaluateAll(false);
      if (m.Converged(rho)) {
        refactor = false;  // no tangent assembled: nothing to factor
      } else if (may_chord && rho <= kChordContraction * rho_before_step) {
        refactor = false;  // the last step contracted well: a chord step with this tick's factor
      } else {
        rho = m.EvaluateAll(true);
      }
    } else {
      rho = m.EvaluateAll(refactor);
    }
    if (it == 0) first_rho = rho;
    bool converged = m.Converged(rho);
    if (recovering && !m.freeze && !last && !converged && it >= budget + kFreeRecoveryIterations) {
      // Still not converged: freeze the pressed set for the rest of the tick and re-evaluate.
      m.freeze = true;
      for (int i = 0; i < count; ++i) m.slots[i].frozen_on = m.slots[i].valid && m.slots[i].lambda_n > 0.0;
      m.EvaluateContacts();
      rho = m.EvaluateAll(true);
      refactor = true;
      stepped = false;
      converged = m.Converged(rho);
    }
    if (recovering && stepped && !last && !converged && !(rho < rho_before_step) &&
        it >= budget + kFreeRecoveryIterations + 2 && backtracks < kMaxBacktracks) {
      // Recovery backtracks: a step that did not lower the residual is halved. Newton across a
      // contact's on/off switch or a stick/slip switch can cycle between two shapes (measured: a
      // single explorer contact in the molar alternating at a residual of 1.8 for 8 iterations);
      // shorter steps land on the switch and converge. Not in the first kFreeRecoveryIterations:
      // a full step that raises the max-norm residual is often the right one (the stiff axial
      // rows dominate that norm; canal_niti at 50 elements: 0.9, 7.7, 46, 0.2, 1e-2, 1e-11).
      step_alpha *= 0.5;
      ++backtracks;
      m.rod->RescaleLastStep(step_alpha, &s);
      m.cached = false;
      continue;
    }
    if (!transit && last && !converged && std::isfinite(rho) && rho > m.def.recovery_residual && limit < cap) {
      // Recovery: the budget left the shape far from equilibrium; iterate on, fresh factors.
      recovering = true;
      limit = cap;
      last = false;
      refactor = true;
      rho = m.EvaluateAll(true);
    }
    if (!last && !refactor && std::isfinite(rho) && !converged && rho >= previous_rho) {
      refactor = true;
      rho = m.EvaluateAll(true);
    }
    if (recovering && !refactor && !last && !converged) {
      refactor = true;
      rho = m.EvaluateAll(true);
    }
    converged = m.Converged(rho);
    previous_rho = rho;
    if (last && !factored_this_tick && std::isfinite(rho) && rho > first_rho && !converged) {
      s.factor_valid = false;
    }
    if (last || !std::isfinite(rho) || converged) break;
    const IterationReport rep =
        m.rod->SolveAndUpdate(refactor, rho, &s, m.def.max_step_rotation_rad,
                              kMaxStepTranslationOverLength * model.length_m);
    rho_before_step = rho;
    step_alpha = rep.step_length;
    stepped = true;
    backtracks = 0;
    if (rep.refactored) {
      factored_this_tick = true;
      ++factorizations;
      ++m.factorizations;
      m.factor_signature = signature;
    }
    if (!rep.ok) {
      // A singular tangent or a non-finite step: the shape is unchanged; try a fresh factor next
      // tick.
      s.factor_valid = false;
      out->solve.flags |= kContactFlagNotConverged;
      ++m.warnings.not_converged;
      failed = true;
      break;
    }
    m.cached = false;
    ++iterations;
    if (bound_motion) {
      // The largest fraction f of this step that keeps every node within reach_m of where the
      // collider looked: |a + f b| = reach_m per node, a the node's way so far, b the step. The
      // position before the step is rest + the step's saved start (as ApplyStep forms it).
      double fraction = 1.0;
      const double r2 = reach_m * reach_m;
      for (int i = 0; i < model.num_nodes; ++i) {
        const Vector3d before = model.rest_position_m[i] + s.saved_displacement[i];
        const Vector3d a = before - m.collided_position[i];
        const Vector3d b = s.position_m[i] - before;
        if ((a + b).squaredNorm() <= r2) continue;
        const double bb = b.squaredNorm(), ab = a.dot(b), aa = a.squaredNorm();
        const double f = bb > 0.0 ? (-ab + std::sqrt(std::max(0.0, ab * ab - bb * (aa - r2)))) / bb : 0.0;
        fraction = std::min(fraction, std::clamp(f, 0.0, 1.0));
      }
      const bool again = shortened;
      shortened = fraction < 1.0;
      if (shortened) {
        step_alpha = rep.step_length * fraction;
        m.rod->RescaleLastStep(step_alpha, &s);
        if (again) {
          // Twice in a row on the reach: the answer lies beyond it. Evaluate here, end the tick.
          transit = true;
          limit = it + 1;
        }
      }
    }
  }
  if (transit) {
    // The reach across ticks (design note): halved when this tick's way from its collided shape
    // turns back against the last transit's (the answer alternates sides: the rod is oscillating
    // about a point the tick-fixed contact planes overshoot), doubled back otherwise.
    out->solve.flags |= kContactFlagTransit;
    ++m.warnings.transit;
    double dot = 0.0;
    for (int i = 0; i < model.num_nodes; ++i) {
      const Vector3d d = s.position_m[i] - m.collided_position[i];
      if (m.transit_in_row > 0) dot += d.dot(m.last_transit_move[i]);
      m.last_transit_move[i] = d;
    }
    const bool reversed = m.transit_in_row > 0 && dot < 0.0;
    m.reach_scale = reversed ? std::max(0.5 * m.reach_scale, kMinReachScale) : std::min(1.0, 2.0 * m.reach_scale);
    ++m.transit_in_row;
  } else {
    if (bound_motion) m.reach_scale = std::min(1.0, 2.0 * m.reach_scale);
    m.transit_in_row = 0;
  }
  m.last_recovered = recovering;
  if (recovering) {
    out->solve.flags |= kContactFlagRecovered;
    ++m.warnings.recovered;
  }
  if (!transit && !failed && std::isfinite(rho) && rho > m.def.implausible_residual &&
      m.residual_force_n > kImplausibleResidualForceN && m.have_good && m.held_in_row < kMaxHeldTicks) {
    // Recovery could not bring the residual down this tick (Newton cycling across contact
    // switches): hold the last accepted force and restart next tick from the good shape, whose
    // contact history is still the one remembered. Not a fault: a force the scene did produce
    // one tick ago, for at most kMaxHeldTicks ticks.
    ++m.held_in_row;
    ++m.warnings.held;
    s.displacement_m = m.good_displacement;
    s.position_m = m.good_position;
    s.rotation = m.good_rotation;
    s.factor_valid = false;
    s.iterations_since_factor = 0;
    m.cached = false;
    m.residual = rho;
    m.rod->Fill(s, handle, &out->solve.rod);
    out->solve.contacts.clear();
    out->solve.handle_force_n = rot * m.last_force;
    out->solve.handle_moment_nm = rot * m.last_moment;
    out->solve.converged = false;
    out->solve.sweeps = iterations;
    out->solve.max_force_change_n = 0.0;
    out->solve.residual_m = 0.0;
    out->solve.flags |= kContactFlagHeld;
    out->handle_force_n = m.force_filter.Update(out->solve.handle_force_n);
    out->handle_moment_nm = m.moment_filter.Update(out->solve.handle_moment_nm);
    ++m.tick;
    return;
  }
  if (!std::isfinite(rho) ||
      (!transit && !failed && rho > m.def.implausible_residual && m.residual_force_n > kImplausibleResidualForceN)) {
    // The guard: non-finite values, or a residual that recovery could not bring down for
    // kMaxHeldTicks ticks. The shape is not one the rod can be in: zero force at once, back to
    // the last good shape.
    m.held_in_row = 0;
    m.Implausible(handle, out);
    return;
  }
  m.held_in_row = 0;
  if (rho <= m.def.recovery_residual) {
    // A good shape: remembered for the guard (same sizes: copies, no allocation).
    m.candidate_displacement = s.displacement_m;
    m.candidate_position = s.position_m;
    m.candidate_rotation = s.rotation;
    m.have_candidate = true;
  }
  m.residual = rho;

  // 5. The rod, the handle force and each contact at the final shape; remember them by key.
  m.rod->Fill(s, handle, &out->solve.rod);
  out->solve.rod.iterations = iterations;
  out->solve.rod.load_steps = 1;
  out->solve.rod.factorizations = factorizations;
  out->solve.rod.residual = s.backward_error;
  out->solve.rod.condition_estimate = 0.0;
  out->solve.handle_force_n = -out->solve.rod.reaction_force_n;
  out->solve.handle_moment_nm = -out->solve.rod.reaction_moment_nm;
  out->solve.sweeps = iterations;
  out->solve.converged = m.Converged(rho);
  out->solve.max_force_change_n = 0.0;
  out->solve.residual_m = 0.0;
  out->solve.contacts.resize(count);
  int kept = 0;
  for (int i = 0; i < count; ++i) {
    const Slot& sl = m.slots[i];
    ContactForce& cf = out->solve.contacts[i];
    cf = ContactForce();
    cf.key = m.contacts[i].key;
    if (!sl.valid) {
      cf.phase = ContactPhase::kRejected;
      continue;
    }
    cf.force_n = rot * sl.force_h;
    cf.normal_force_n = sl.lambda_n;
    cf.tangential_force_n = rot * sl.tangential_h;
    cf.penetration_m = sl.pen;
    cf.penetration_rate_m_per_s = (sl.pen - sl.pen_prev) / dt_s;
    cf.point_m = rot * sl.x_h + pos;
    Record& r = m.next[kept++];
    r.key = cf.key;
    r.penetration = sl.pen;
    r.slipping = false;
    if (!(sl.lambda_n > 0.0)) {
      // Separated: the spring restarts where the contact next touches.
      cf.phase = ContactPhase::kSeparated;
      r.anchor_w = cf.point_m;
    } else if (sl.on_cone) {
      // Slipping: move the anchor so the spring carries exactly the friction force.
      r.anchor_w = sl.k_t > 0.0 ? Vector3d(cf.point_m + cf.tangential_force_n / sl.k_t) : cf.point_m;
      const Vector3d step = r.anchor_w - sl.anchor_w;
      const double speed = (step - step.dot(sl.n_w) * sl.n_w).norm() / dt_s;
      r.slipping = speed >= m.def.restick_speed_m_per_s;
      cf.phase = ContactPhase::kSlipping;
    } else {
      cf.phase = ContactPhase::kSticking;
      r.anchor_w = sl.anchor_w;
    }
  }
  std::swap(m.prev, m.next);
  m.num_prev = kept;
  for (int k = 0; k < kept; ++k) m.order[k] = k;
  const std::vector<Record>& recs = m.prev;
  std::sort(m.order.begin(), m.order.begin() + kept,
            [&recs](int a, int b) { return recs[a].key < recs[b].key; });

  // The raw force and moment of an accepted tick, handle frame (for a held tick).
  m.last_force = rot.transpose() * out->solve.handle_force_n;
  m.last_moment = rot.transpose() * out->solve.handle_moment_nm;
  // 6. Smooth what the device renders.
  out->handle_force_n = m.force_filter.Update(out->solve.handle_force_n);
  out->handle_moment_nm = m.moment_filter.Update(out->solve.handle_moment_nm);
  out->solve_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - t_start).count() -
                  out->collision_ns;
  ++m.tick;
}

void CorotationalContactStep::Reset() {
  Impl& m = *impl_;
  m.rod->Reset(&m.state);
  m.collider.Reset(m.rod->model().num_elements, static_cast<int>(m.objects.size()),
                   m.def.collision);
  m.force_filter.Reset();
  m.moment_filter.Reset();
  m.Forget();
  m.tick = 0;
  m.factorizations = 0;
  m.factor_signature = 0;
  m.residual = 0.0;
  m.cached = false;
  m.have_good = false;
  m.have_candidate = false;
  m.held_in_row = 0;
  m.restarts_in_row = 0;
  m.transit_in_row = 0;
  m.reach_scale = 1.0;
  m.last_recovered = false;
  m.last_force.setZero();
  m.last_moment.setZero();
}

void CorotationalContactStep::RestoreLastGood() {
  impl_->Restore();
  ++impl_->warnings.implausible;
}

void CorotationalContactStep::set_collide_every(int k) { impl_->def.collide_every = k < 1 ? 1 : k; }

void CorotationalContactStep::set_refactor_every(int k) { impl_->def.refactor_every = k < 1 ? 1 : k; }

long CorotationalContactStep::factorizations() const { return impl_->factorizations; }
double CorotationalContactStep::residual() const { return impl_->residual; }
const RodContactWarnings& CorotationalContactStep::warnings() const { return impl_->warnings; }
const CorotationalState& CorotationalContactStep::rod_state() const { return impl_->state; }
const CorotationalRod& CorotationalContactStep::rod() const { return *impl_->rod; }
const std::vector<CollisionObject>& CorotationalContactStep::objects() const {
  return impl_->objects;
}

}  // namespace pliant::core
