// Contact solve of the linear rod (rod_contact.h): penalty spring-damper contact with Coulomb
// stick-slip friction, solved together with the rod by projected block Gauss-Seidel on the
// Delassus problem with a dense polish of the contacts' states (Polish), or by the seed's
// staggered scheme for comparison.

#include "contact_history.h"
#include "pliant/core/rod_contact.h"

#include <Eigen/Dense>
#include <Eigen/StdVector>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "linear_assembly.h"

namespace pliant::core {

// ---------------------------------------------------------------------------------------------
// Validation
// ---------------------------------------------------------------------------------------------

namespace {

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

// The rule of ValidateContactMaterial without a message (allocation-free, for the tick).
bool MaterialOk(const ContactMaterial& m) {
  return std::isfinite(m.stiffness_n_per_m) && m.stiffness_n_per_m > 0.0 &&
         std::isfinite(m.damping_n_s_per_m) && m.damping_n_s_per_m >= 0.0 &&
         std::isfinite(m.mu_static) && m.mu_static >= 0.0 && std::isfinite(m.mu_dynamic) &&
         m.mu_dynamic >= 0.0 && m.mu_dynamic <= m.mu_static;
}

}  // namespace

Status ValidateContactMaterial(const ContactMaterial& m) {
  if (!std::isfinite(m.stiffness_n_per_m) || !(m.stiffness_n_per_m > 0.0)) {
    return Status::Error("contact material: \"stiffness_n_per_m\" must be finite and > 0 (got " +
                         Num(m.stiffness_n_per_m) + ")");
  }
  if (!std::isfinite(m.damping_n_s_per_m) || m.damping_n_s_per_m < 0.0) {
    return Status::Error("contact material: \"damping_n_s_per_m\" must be finite and >= 0 (got " +
                         Num(m.damping_n_s_per_m) + ")");
  }
  if (!std::isfinite(m.mu_static) || m.mu_static < 0.0) {
    return Status::Error("contact material: \"mu_static\" must be finite and >= 0 (got " +
                         Num(m.mu_static) + ")");
  }
  if (!std::isfinite(m.mu_dynamic) || m.mu_dynamic < 0.0 || m.mu_dynamic > m.mu_static) {
    return Status::Error("contact material: \"mu_dynamic\" must be finite and in [0, mu_static = " +
                         Num(m.mu_static) + "] (got " + Num(m.mu_dynamic) + ")");
  }
  if (!MaterialOk(m)) return Status::Error("contact material: invalid values");
  return Status::Ok();
}

Status ValidateRodContactOptions(const RodContactOptions& o) {
  const std::string w = "rod contact options: ";
  if (o.max_contacts < 1) {
    return Status::Error(w + "\"max_contacts\" must be >= 1 (got " +
                         std::to_string(o.max_contacts) + ")");
  }
  if (o.dense_max_unknowns < 0) {
    return Status::Error(w + "\"dense_max_unknowns\" must be >= 0 (got " +
                         std::to_string(o.dense_max_unknowns) + ")");
  }
  if (o.max_sweeps < 1) {
    return Status::Error(w + "\"max_sweeps\" must be >= 1 (got " + std::to_string(o.max_sweeps) +
                         ")");
  }
  if (!std::isfinite(o.relative_tolerance) || !(o.relative_tolerance > 0.0)) {
    return Status::Error(w + "\"relative_tolerance\" must be finite and > 0 (got " +
                         Num(o.relative_tolerance) + ")");
  }
  if (!std::isfinite(o.tangential_stiffness_ratio) || !(o.tangential_stiffness_ratio > 0.0)) {
    return Status::Error(w + "\"tangential_stiffness_ratio\" must be finite and > 0 (got " +
                         Num(o.tangential_stiffness_ratio) + ")");
  }
  if (!std::isfinite(o.restick_speed_m_per_s) || o.restick_speed_m_per_s < 0.0) {
    return Status::Error(w + "\"restick_speed_m_per_s\" must be finite and >= 0 (got " +
                         Num(o.restick_speed_m_per_s) + ")");
  }
  if (!std::isfinite(o.contact_patch_m) || o.contact_patch_m < 0.0) {
    return Status::Error(w + "\"contact_patch_m\" must be finite and >= 0 (got " +
                         Num(o.contact_patch_m) + ")");
  }
  if (!std::isfinite(o.contact_blend_m) || !(o.contact_blend_m > 0.0)) {
    return Status::Error(w + "\"contact_blend_m\" must be finite and > 0 (got " +
                         Num(o.contact_blend_m) + ")");
  }
  return Status::Ok();
}

// ---------------------------------------------------------------------------------------------
// Model and state
// ---------------------------------------------------------------------------------------------

namespace {

// A contact remembered from last tick, by key.
struct Record {
  std::uint64_t key = 0;
  int element = 0;
  double t = 0.0;
  Eigen::Vector3d force = Eigen::Vector3d::Zero();   // on the rod, world (N)
  Eigen::Vector3d anchor = Eigen::Vector3d::Zero();  // friction anchor, world (m)
  double penetration = 0.0;                          // (m)
  bool slipping = false;
};

// Per-contact scratch of a tick.
struct Slot {
  bool active = false;      // passed validation
  int element = 0;
  double t = 0.0;
  int block0 = -1, block1 = -1;  // assembly blocks of the element's nodes (-1: the clamp)
  Eigen::Matrix3d basis;         // world, columns n, t1, t2
  // Generalised loads (assembly frame, top B rows) per unit contact-frame force at the two nodes:
  // the columns of J^T (consistent point-load mapping).
  Eigen::Matrix<double, 6, 3> g0, g1;
  Eigen::Vector3d x_star;   // contact point on the predicted shape (m)
  Eigen::Vector3d anchor;   // friction anchor (m)
  double pen_star = 0.0;    // collided penetration (m)
  double pen_prev = 0.0;    // max(0, last tick's penetration) (m)
  double k_n = 0.0, b_hat = 0.0, k_t = 0.0, mu_s = 0.0, mu_d = 0.0, damping = 0.0;
  bool slipping_prev = false;  // slipping at the end of last tick
  bool latched = false;        // broke away this tick
  bool on_cone = false;        // force on the disk edge after the last local solve
  Eigen::Matrix3d a_inv;       // inverse of the contact's diagonal block of A
  Eigen::Vector3d r;           // right-hand side (contact frame)
  Eigen::Vector3d lambda;      // force (contact frame)
};

template <typename T>
using AlignedVector = std::vector<T, Eigen::aligned_allocator<T>>;

// Orthonormal contact frame (n, t1, t2): t1 from the world axis least aligned with n, so the choice
// is deterministic. Friction state is kept in world vectors, so the tangent choice never matters.
Eigen::Matrix3d ContactBasis(const Eigen::Vector3d& n) {
  int k = 0;
  if (std::abs(n.y()) < std::abs(n.x())) k = 1;
  if (std::abs(n.z()) < std::abs(n[k])) k = 2;
  Eigen::Matrix3d b;
  b.col(0) = n;
  b.col(1) = n.cross(Eigen::Vector3d::Unit(k)).normalized();
  b.col(2) = n.cross(b.col(1));
  return b;
}

bool PoseFinite(const Pose& p) { return p.rotation.allFinite() && p.position_m.allFinite(); }

bool LoadsOk(const NodalLoads& l, int num_nodes) {
  if (static_cast<int>(l.force_n.size()) != num_nodes ||
      static_cast<int>(l.moment_nm.size()) != num_nodes) {
    return false;
  }
  for (int i = 0; i < num_nodes; ++i) {
    if (!l.force_n[i].allFinite() || !l.moment_nm[i].allFinite()) return false;
  }
  return true;
}

bool SamePose(const Pose& a, const Pose& b) {
  return a.rotation == b.rotation && a.position_m == b.position_m;
}

// Adds the consistent nodal loads of a world force at (element, t) of the rod at `handle`.
void AddPointForce(const RodModel& m, const Pose& handle, int e, double t,
                   const Eigen::Vector3d& f, NodalLoads* loads) {
  Eigen::Vector3d f1, m1, f2, m2;
  const Eigen::Vector3d e1 = handle.rotation * m.element_frame[e].col(0);
  ConsistentPointLoad(e1, m.element_length_m[e], t, f, Eigen::Vector3d::Zero(), &f1, &m1, &f2,
                      &m2);
  loads->force_n[e] += f1;
  loads->moment_nm[e] += m1;
  loads->force_n[e + 1] += f2;
  loads->moment_nm[e + 1] += m2;
}

// Fills the J^T columns of a contact: the consistent nodal loads of the unit forces along the
// columns of `basis` (world) at (e, t), rotated into the assembly frame and packed.
template <int B>
void ContactJacobian(const LinearRod& rod, const Pose& handle, int e, double t,
                     const Eigen::Matrix3d& basis, Eigen::Matrix<double, 6, 3>* g0,
                     Eigen::Matrix<double, 6, 3>* g1, int* block0, int* block1) {
  const RodModel& m = rod.model();
  const Eigen::Vector3d e1 = handle.rotation * m.element_frame[e].col(0);
  const Eigen::Matrix3d asm_from_world = rod.assembly_from_handle() * handle.rotation.transpose();
  g0->setZero();
  g1->setZero();
  Eigen::Vector3d f1, m1, f2, m2;
  for (int k = 0; k < 3; ++k) {
    ConsistentPointLoad(e1, m.element_length_m[e], t, basis.col(k), Eigen::Vector3d::Zero(), &f1,
                        &m1, &f2, &m2);
    g0->col(k).template head<B>() =
        internal::PackNodeLoad<B>(asm_from_world * f1, asm_from_world * m1);
    g1->col(k).template head<B>() =
        internal::PackNodeLoad<B>(asm_from_world * f2, asm_from_world * m2);
  }
  *block0 = e - 1;  // node e is block e - 1; node 0 is the clamp
  *block1 = e;
}

// J v: contact-frame displacement of the contact point for assembly unknowns v.
template <int B>
Eigen::Vector3d ApplyJ(const Slot& s, const Eigen::VectorXd& v) {
  Eigen::Vector3d y = s.g1.template topRows<B>().transpose() * v.template segment<B>(s.block1 * B);
  if (s.block0 >= 0) {
    y.noalias() += s.g0.template topRows<B>().transpose() * v.template segment<B>(s.block0 * B);
  }
  return y;
}

}  // namespace

// Unknowns of the PGS polish (Pgs): 20 sticking contacts. Fixed-capacity Eigen storage, so the
// polish allocates nothing; a tick with more skips it (plain PGS).
constexpr int kPolishMaxUnknowns = 60;
using PolishMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kPolishMaxUnknowns,
                                   kPolishMaxUnknowns>;
using PolishVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kPolishMaxUnknowns, 1>;
// PGS also stops once no force component changed by more than this (N) in a sweep, whatever the
// largest force: a nanonewton, as the co-rotational step's absolute floor
// (corotational_contact_step.cpp), six orders below the device's force resolution. Without it
// many coupled stiff contacts crept on at 1e-12..1e-10 N a sweep, far under the relative
// tolerance's reach, and ran out of sweeps: canal_niti, linear, 50 elements, 59 of 10 001 ticks
// (all of them 200 sweeps, 0.6 % of the ticks: inside the p99).
constexpr double kPgsAbsoluteChangeN = 1e-9;
// The storage of the banded polish for B DOF per node (PolishBanded).
template <int B>
struct BandPolish {
  BlockTridiagonal<B> m;
  BlockLU<B> lu;
};
// Sweeps before the first polish, sweeps between two, and the most polishes per tick.
constexpr int kPolishFirstSweep = 3;
constexpr int kPolishEvery = 2;
constexpr int kMaxPolishes = 30;

struct RodContactState::Data {
  RodContactWarnings warnings;
  // Last tick's contacts, sorted by key through `order`.
  std::vector<Record> prev, next;
  std::vector<int> order;
  int num_prev = 0;
  // The predicted shape (Predict) and its pose.
  bool has_prediction = false;
  Pose predicted_pose;
  Eigen::VectorXd d_pred, d_ext, dd, rhs, x;
  Eigen::MatrixXd columns;  // N x 3: K^-1 J_j^T of one contact (kSolvePerContact)
  LinearRodWorkspace ws;
  NodalLoads loads;
  AlignedVector<Slot> slots;
  std::vector<int> active;  // slots that passed validation
  std::vector<double> weights;  // contact length weights (ContactLengthWeights)
  std::vector<int> weight_order;  // ContactLengthWeights' scratch
  Eigen::MatrixXd a;        // 3m x 3m: W + penalty compliance (contact frames)
  // The PGS polish (Pgs): the equations of one stick/slip classification, fixed capacity.
  PolishMatrix polish_m;
  PolishVector polish_b, polish_x;
  Eigen::PartialPivLU<PolishMatrix> polish_lu;
  std::vector<int> polish_col;  // per active contact: first unknown, -1 inactive
  std::vector<int> polish_slip;  // per active contact: 1 when it slides (one unknown)
  AlignedVector<Eigen::Vector3d> polish_dir;  // sliding contact: lambda / lambda_n
  // Per active contact: 1 while its force is non-zero. Pgs skips the zero ones' columns.
  std::vector<unsigned char> loaded;
  // The banded polish (PolishBanded): K plus the contacts' springs, its factor, rhs and solution.
  BandPolish<5> band5;
  BandPolish<6> band6;
  Eigen::VectorXd band_rhs, band_x;

  void Forget() {
    num_prev = 0;
    has_prediction = false;
  }
  // Index into prev of `key`, or -1.
  int Find(std::uint64_t key) const {
    return internal::FindRecordByKey(prev, order, num_prev, key);
  }
};

RodContactState::RodContactState() = default;
RodContactState::~RodContactState() = default;
RodContactState::RodContactState(RodContactState&&) noexcept = default;
RodContactState& RodContactState::operator=(RodContactState&&) noexcept = default;
const RodContactWarnings& RodContactState::warnings() const {
  static const RodContactWarnings kNone;
  return data_ ? data_->warnings : kNone;
}
void RodContactState::Forget() {
  if (data_) data_->Forget();
}

struct RodContactModel::Impl {
  const LinearRod* rod = nullptr;
  RodContactOptions options;
  bool dense = false;
  Eigen::MatrixXd compliance;  // K^-1, assembly frame (dense mode)

  template <int B>
  void SolveT(const Pose& handle, const NodalLoads& external,
              const std::vector<RodContact>& contacts,
              const std::vector<ContactMaterial>& materials, double dt,
              RodContactState::Data* s, RodContactResult* out) const;
  template <int B>
  void BuildDelassus(RodContactState::Data* s) const;
  template <int B>
  void Pgs(RodContactState::Data* s, RodContactResult* out) const;
  bool Predict(const Pose& handle, const NodalLoads& external, RodContactState::Data* s,
               RodSolution* predicted) const;
};

RodContactModel::RodContactModel() = default;
RodContactModel::~RodContactModel() = default;
RodContactModel::RodContactModel(RodContactModel&&) noexcept = default;
RodContactModel& RodContactModel::operator=(RodContactModel&&) noexcept = default;

Status RodContactModel::Create(const LinearRod& rod, const RodContactOptions& options,
                               RodContactModel* out) {
  if (Status st = ValidateRodContactOptions(options); !st.ok()) return st;
  auto impl = std::make_unique<Impl>();
  impl->rod = &rod;
  impl->options = options;
  const int n = rod.num_unknowns();
  impl->dense = options.delassus == DelassusMode::kDense ||
                (options.delassus == DelassusMode::kAuto && n <= options.dense_max_unknowns);
  if (impl->dense) rod.DenseCompliance(&impl->compliance);
  out->impl_ = std::move(impl);
  return Status::Ok();
}

RodContactState RodContactModel::MakeState() const {
  const int n = impl_->rod->num_unknowns();
  const int m = impl_->options.max_contacts;
  const int nodes = impl_->rod->model().num_nodes;
  RodContactState state;
  state.data_ = std::make_unique<RodContactState::Data>();
  RodContactState::Data& d = *state.data_;
  d.prev.assign(m, Record());
  d.next.assign(m, Record());
  d.order.assign(m, 0);
  d.d_pred.setZero(n);
  d.d_ext.setZero(n);
  d.dd.setZero(n);
  d.rhs.setZero(n);
  d.x.setZero(n);
  d.columns.setZero(n, 3);
  d.ws = impl_->rod->MakeWorkspace();
  d.loads.Resize(nodes);
  d.slots.assign(m, Slot());
  d.polish_col.assign(m, -1);
  d.polish_slip.assign(m, 0);
  d.polish_dir.assign(m, Eigen::Vector3d::Zero());
  d.loaded.assign(m, 0);
  // Sized here so that the polish allocates nothing (only the rod's own DOF count is used).
  if (impl_->rod->dof_per_node() == 5) {
    d.band5.m.Resize(nodes - 1);
    d.band5.lu.Reserve(nodes - 1);
  } else {
    d.band6.m.Resize(nodes - 1);
    d.band6.lu.Reserve(nodes - 1);
  }
  d.band_rhs.setZero(n);
  d.band_x.setZero(n);
  d.weights.reserve(m);
  d.weight_order.reserve(m);
  d.active.assign(m, 0);
  d.a.setZero(3 * m, 3 * m);
  return state;
}

RodContactResult RodContactModel::MakeResult() const {
  RodContactResult r;
  r.contacts.reserve(impl_->options.max_contacts);
  r.rod.Resize(impl_->rod->model().num_nodes);
  return r;
}

const RodContactOptions& RodContactModel::options() const { return impl_->options; }
bool RodContactModel::dense_compliance() const { return impl_->dense; }
const LinearRod& RodContactModel::rod() const { return *impl_->rod; }

bool RodContactModel::Impl::Predict(const Pose& handle, const NodalLoads& external,
                                    RodContactState::Data* s, RodSolution* predicted) const {
  const RodModel& m = rod->model();
  s->has_prediction = false;
  if (!PoseFinite(handle) || !LoadsOk(external, m.num_nodes)) return false;
  // 1. External loads plus last tick's contact forces as dead loads at their points.
  for (int i = 0; i < m.num_nodes; ++i) {
    s->loads.force_n[i] = external.force_n[i];
    s->loads.moment_nm[i] = external.moment_nm[i];
  }
  for (int k = 0; k < s->num_prev; ++k) {
    const Record& r = s->prev[k];
    if (r.force.squaredNorm() > 0.0) AddPointForce(m, handle, r.element, r.t, r.force, &s->loads);
  }
  // 2. Solve with the cached factor; keep the unknowns d*. The collider needs node positions
  //    only: no node frames (an exponential map per node) and no residual.
  LinearSolveOptions opt;
  opt.residual = false;
  opt.node_frames = false;
  rod->Solve(handle, s->loads, &s->ws, predicted, opt);
  s->d_pred = s->ws.d;
  s->predicted_pose = handle;
  s->has_prediction = true;
  return true;
}

bool RodContactModel::Predict(const Pose& handle, const NodalLoads& external_loads,
                              RodContactState* state, RodSolution* predicted) const {
  RodContactState::Data* s = state->data_.get();
  if (s == nullptr || s->d_pred.size() != impl_->rod->num_unknowns()) return false;
  if (!impl_->Predict(handle, external_loads, s, predicted)) {
    ++s->warnings.bad_ticks;
    return false;
  }
  return true;
}

// W_ij = J_i K^-1 J_j^T in contact frames, plus the penalty compliance on the diagonal.
template <int B>
void RodContactModel::Impl::BuildDelassus(RodContactState::Data* s) const {
  const int m = static_cast<int>(s->active.size());
  using GT = Eigen::Matrix<double, 3, B>;
  if (dense) {
    // Dense K^-1: sum over the (at most) 2 x 2 node blocks of the two elements.
    for (int a = 0; a < m; ++a) {
      const Slot& si = s->slots[s->active[a]];
      const int bi[2] = {si.block0, si.block1};
      const GT gi[2] = {si.g0.template topRows<B>().transpose(),
                        si.g1.template topRows<B>().transpose()};
      for (int b = a; b < m; ++b) {
        const Slot& sj = s->slots[s->active[b]];
        const int bj[2] = {sj.block0, sj.block1};
        const Eigen::Matrix<double, B, 3>* gj[2] = {nullptr, nullptr};
        Eigen::Matrix<double, B, 3> gj0 = sj.g0.template topRows<B>();
        Eigen::Matrix<double, B, 3> gj1 = sj.g1.template topRows<B>();
        gj[0] = &gj0;
        gj[1] = &gj1;
        Eigen::Matrix3d w = Eigen::Matrix3d::Zero();
        for (int p = 0; p < 2; ++p) {
          if (bi[p] < 0) continue;
          for (int q = 0; q < 2; ++q) {
            if (bj[q] < 0) continue;
            const Eigen::Matrix<double, B, 3> t =
                compliance.template block<B, B>(bi[p] * B, bj[q] * B) * (*gj[q]);
            w.noalias() += gi[p] * t;
          }
        }
        s->a.template block<3, 3>(3 * a, 3 * b) = w;
        if (b != a) s->a.template block<3, 3>(3 * b, 3 * a) = w.transpose();
      }
    }
  } else {
    // Column by column: X_j = K^-1 J_j^T (3 solves), W_ij = J_i X_j.
    for (int b = 0; b < m; ++b) {
      const Slot& sj = s->slots[s->active[b]];
      for (int k = 0; k < 3; ++k) {
        s->rhs.setZero();
        s->rhs.template segment<B>(sj.block1 * B) = sj.g1.col(k).template head<B>();
        if (sj.block0 >= 0) s->rhs.template segment<B>(sj.block0 * B) = sj.g0.col(k).template head<B>();
        rod->SolveAssembly(s->rhs, &s->x);
        s->columns.col(k) = s->x;
      }
      for (int a = 0; a <= b; ++a) {
        const Slot& si = s->slots[s->active[a]];
        Eigen::Matrix3d w =
            si.g1.template topRows<B>().transpose() * s->columns.template middleRows<B>(si.block1 * B);
        if (si.block0 >= 0) {
          w.noalias() += si.g0.template topRows<B>().transpose() *
                         s->columns.template middleRows<B>(si.block0 * B);
        }
        s->a.template block<3, 3>(3 * a, 3 * b) = w;
        if (a != b) s->a.template block<3, 3>(3 * b, 3 * a) = w.transpose();
      }
    }
    // Symmetrise the diagonal blocks (round-off of the solves).
    for (int a = 0; a < m; ++a) {
      const Eigen::Matrix3d w = s->a.template block<3, 3>(3 * a, 3 * a);
      s->a.template block<3, 3>(3 * a, 3 * a) = 0.5 * (w + w.transpose());
    }
  }
  // Penalty compliance: 1/(K + B/dt) normal, 1/K_t tangential.
  for (int a = 0; a < m; ++a) {
    Slot& si = s->slots[s->active[a]];
    s->a(3 * a, 3 * a) += 1.0 / si.k_n;
    s->a(3 * a + 1, 3 * a + 1) += 1.0 / si.k_t;
    s->a(3 * a + 2, 3 * a + 2) += 1.0 / si.k_t;
    si.a_inv = s->a.template block<3, 3>(3 * a, 3 * a).inverse();
  }
}

namespace {

// The local problem of one contact in a PGS sweep: A_ii lambda = q with lambda_n >= 0 and the
// friction disk. Stick trial first (exact 3 x 3 solve); outside the disk, radial return onto it
// with mu_d (Wriggers 2006, sec. 5.2) and the normal row re-solved with that tangential force.
Eigen::Vector3d LocalSolve(const Eigen::Matrix3d& a, const Eigen::Vector3d& q, Slot* s) {
  const Eigen::Vector3d trial = s->a_inv * q;
  const double tt = trial.tail<2>().norm();
  const double mu_limit = (s->latched || s->slipping_prev) ? s->mu_d : s->mu_s;
  if (trial[0] > 0.0 && tt <= mu_limit * trial[0]) {
    s->on_cone = false;
    return trial;
  }
  const Eigen::Vector2d tau = tt > 0.0 ? Eigen::Vector2d(trial.tail<2>() / tt)
                                       : Eigen::Vector2d(Eigen::Vector2d::Zero());
  const double den = a(0, 0) + s->mu_d * a.block<1, 2>(0, 1).dot(tau);
  if (den > 0.0) {
    const double ln = q[0] / den;
    if (ln > 0.0) {
      s->on_cone = true;
      if (s->mu_s > 0.0) s->latched = true;
      Eigen::Vector3d out;
      out[0] = ln;
      out.tail<2>() = s->mu_d * ln * tau;
      return out;
    }
    s->on_cone = false;
    return Eigen::Vector3d::Zero();
  }
  // Coupling so strong that sliding would pull the contact shut: frictionless normal force.
  s->on_cone = true;
  return Eigen::Vector3d(std::max(0.0, q[0] / a(0, 0)), 0.0, 0.0);
}

}  // namespace

// The polish of the projected Gauss-Seidel iteration (Pgs): takes each active contact's state in
// the current iterate (released: lambda_n <= 0; sticking: inside its cone; sliding: on the cone,
// lambda = lambda_n d with d = lambda / lambda_n fixed) and solves the linear equations that state
// implies, A lambda = r in the sticking contacts' three rows and the sliding contacts' normal
// row, by one dense LU (PolishDense; above kPolishMaxUnknowns PolishBanded solves the same
// equations in the rod's unknowns). When the state is the solution's, that is the fixed point of the sweeps
// (each local solve returns it again), reached at once instead of at the rate of Gauss-Seidel,
// which is slow for stiff contacts coupled through the rod (a file pressed on both walls of a
// canal: measured, canal_niti linear at 20 elements, 1 470 of 5 229 solves took 101-199 sweeps at
// about 11 contacts). A sliding direction that is not yet right is corrected by the next sweep and
// polish (a fixed-point iteration on the directions). Returns false, leaving the iterate alone,
// when the state has no unknowns, a singular or non-finite solve, or a solution that releases a
// contact it held (lambda_n <= 0): the sweeps then go on as before. The convergence test stays
// the sweeps' own, so a polished answer meets the same tolerance.
//
// Classifies each active contact for the polish (polish_col, polish_slip, polish_dir); returns
// the number of unknowns.
static int ClassifyForPolish(RodContactState::Data* s, int m) {
  int n = 0;
  for (int a = 0; a < m; ++a) {
    const Slot& si = s->slots[s->active[a]];
    s->polish_col[a] = -1;
    s->polish_slip[a] = 0;
    if (!(si.lambda[0] > 0.0)) continue;
    s->polish_col[a] = n;
    if (si.on_cone) {
      s->polish_slip[a] = 1;
      s->polish_dir[a] = si.lambda / si.lambda[0];
      n += 1;
    } else {
      n += 3;
    }
  }
  return n;
}

// The polish's equations by one dense LU in the held contacts' forces (n <= kPolishMaxUnknowns).
static bool PolishDense(RodContactState::Data* s, int m, int n) {
  s->polish_m.setZero(n, n);
  s->polish_b.resize(n);
  for (int a = 0; a < m; ++a) {
    const int ra = s->polish_col[a];
    if (ra < 0) continue;
    const int rows = s->polish_slip[a] ? 1 : 3;
    s->polish_b.segment(ra, rows) = s->slots[s->active[a]].r.head(rows);
    for (int b = 0; b < m; ++b) {
      const int cb = s->polish_col[b];
      if (cb < 0) continue;
      const auto block = s->a.block<3, 3>(3 * a, 3 * b);
      if (s->polish_slip[b]) {
        s->polish_m.block(ra, cb, rows, 1) = (block * s->polish_dir[b]).head(rows);
      } else {
        s->polish_m.block(ra, cb, rows, 3) = block.topRows(rows);
      }
    }
  }
  s->polish_lu.compute(s->polish_m);
  // Singular: a zero pivot (the determinant of 60 compliances ~1e-3 m/N would underflow).
  if (!(s->polish_lu.matrixLU().diagonal().array() != 0.0).all()) return false;
  s->polish_x = s->polish_lu.solve(s->polish_b);
  if (!s->polish_x.allFinite()) return false;
  for (int a = 0; a < m; ++a) {
    const int c = s->polish_col[a];
    if (c >= 0 && !(s->polish_x[c] > 0.0)) return false;
  }
  for (int a = 0; a < m; ++a) {
    Slot& si = s->slots[s->active[a]];
    const int c = s->polish_col[a];
    if (c < 0) {
      si.lambda.setZero();
    } else if (s->polish_slip[a]) {
      si.lambda = s->polish_x[c] * s->polish_dir[a];
    } else {
      si.lambda = s->polish_x.segment<3>(c);
    }
  }
  return true;
}

template <int B>
BandPolish<B>& BandOf(RodContactState::Data* s) {
  if constexpr (B == 5) {
    return s->band5;
  } else {
    return s->band6;
  }
}

// The same equations as PolishDense, in the rod's unknowns instead of the contacts' forces, for
// more held contacts than the dense polish takes (a lumen's line contact: canal_niti, linear,
// distance field, 20 elements, up to 48 loaded contacts at once; the dense polish skipped every
// such tick and PGS ran out of sweeps on 2 274 of 10 001). With W = J K^-1 J^T, C the penalty
// compliance diag(1/k_n, 1/k_t, 1/k_t) and d = K^-1 J^T lambda, the held rows J_i d + C_i lambda_i =
// r_i give lambda_i = C_i^-1 (r_i - J_i d) for a sticking contact and, for a sliding one,
// lambda_i = k_n (r_i,n - (J_i d)_n) dir_i; so
//   (K + sum_stick J_i^T C_i^-1 J_i + sum_slide J_i^T k_n dir_i e_n^T J_i) d
//       = sum_stick J_i^T C_i^-1 r_i + sum_slide J_i^T k_n r_i,n dir_i.
// Each J_i touches its element's two nodes, so the matrix stays block tridiagonal (unsymmetric
// through the sliding terms: block LU): O(nodes) whatever the number of contacts, against O(n^3)
// for the dense one. The same acceptance rule (every held contact still pressed).
template <int B>
bool PolishBanded(const LinearRod& rod, RodContactState::Data* s, int m) {
  const BlockTridiagonal<B>* k = rod.stiffness<B>();
  if (k == nullptr) return false;
  BandPolish<B>& band = BandOf<B>(s);
  if (band.m.num_blocks() != k->num_blocks()) return false;
  for (int i = 0; i < k->num_blocks(); ++i) {
    band.m.diag(i) = k->diag(i);
    if (i + 1 < k->num_blocks()) {
      band.m.lower(i) = k->lower(i);
      band.m.upper(i) = k->upper(i);
    }
  }
  s->band_rhs.setZero();
  using GB = Eigen::Matrix<double, B, 3>;
  for (int a = 0; a < m; ++a) {
    if (s->polish_col[a] < 0) continue;
    const Slot& si = s->slots[s->active[a]];
    Eigen::Matrix3d mi = Eigen::Matrix3d::Zero();
    Eigen::Vector3d ri;
    if (s->polish_slip[a]) {
      mi.col(0) = si.k_n * s->polish_dir[a];
      ri = (si.k_n * si.r[0]) * s->polish_dir[a];
    } else {
      mi.diagonal() << si.k_n, si.k_t, si.k_t;
      ri = mi.diagonal().cwiseProduct(si.r);
    }
    const GB g1 = si.g1.template topRows<B>();
    const GB g1m = g1 * mi;
    band.m.diag(si.block1).noalias() += g1m * g1.transpose();
    s->band_rhs.template segment<B>(si.block1 * B).noalias() += g1 * ri;
    if (si.block0 >= 0) {
      const GB g0 = si.g0.template topRows<B>();
      const GB g0m = g0 * mi;
      band.m.diag(si.block0).noalias() += g0m * g0.transpose();
      band.m.upper(si.block0).noalias() += g0m * g1.transpose();
      band.m.lower(si.block0).noalias() += g1m * g0.transpose();
      s->band_rhs.template segment<B>(si.block0 * B).noalias() += g0 * ri;
    }
  }
  if (!band.lu.Factor(band.m)) return false;
  band.lu.Solve(s->band_rhs, &s->band_x);
  if (!s->band_x.allFinite()) return false;
  // Forces from the solved shape; rejected (iterate untouched) unless every held one presses.
  for (int a = 0; a < m; ++a) {
    if (s->polish_col[a] < 0) continue;
    const Slot& si = s->slots[s->active[a]];
    const Eigen::Vector3d u = ApplyJ<B>(si, s->band_x);
    if (!(si.k_n * (si.r[0] - u[0]) > 0.0)) return false;
  }
  for (int a = 0; a < m; ++a) {
    Slot& si = s->slots[s->active[a]];
    if (s->polish_col[a] < 0) {
      si.lambda.setZero();
      continue;
    }
    const Eigen::Vector3d u = ApplyJ<B>(si, s->band_x);
    const double ln = si.k_n * (si.r[0] - u[0]);
    if (s->polish_slip[a]) {
      si.lambda = ln * s->polish_dir[a];
    } else {
      si.lambda << ln, si.k_t * (si.r[1] - u[1]), si.k_t * (si.r[2] - u[2]);
    }
  }
  return true;
}

// One polish of the PGS iterate: dense in the contacts' forces up to kPolishMaxUnknowns, banded
// in the rod's unknowns above. False leaves the iterate alone.
template <int B>
bool Polish(const LinearRod& rod, RodContactState::Data* s, int m) {
  const int n = ClassifyForPolish(s, m);
  if (n == 0) return false;
  return n <= kPolishMaxUnknowns ? PolishDense(s, m, n) : PolishBanded<B>(rod, s, m);
}

template <int B>
void RodContactModel::Impl::Pgs(RodContactState::Data* s, RodContactResult* out) const {
  const int m = static_cast<int>(s->active.size());
  double change = 0.0;
  out->converged = (m == 0);
  out->sweeps = 0;
  int polishes = 0;
  // Only loaded contacts enter another's q: a released one's force is exactly zero, and most
  // contacts of a lumen are margin contacts that never press (canal_niti, linear, field, 20
  // elements: 91 contacts, 23 loaded, at the median tick). The sum keeps its order, so the
  // iterates are those of the full sum.
  unsigned char* loaded = s->loaded.data();
  const auto refresh_loaded = [&]() {
    for (int a = 0; a < m; ++a) loaded[a] = !s->slots[s->active[a]].lambda.isZero(0.0);
  };
  refresh_loaded();
  for (int sweep = 1; sweep <= options.max_sweeps && m > 0; ++sweep) {
    change = 0.0;
    double largest = 0.0;
    for (int a = 0; a < m; ++a) {
      Slot& si = s->slots[s->active[a]];
      // q = r_i - sum_{j != i} A_ij lambda_j.
      Eigen::Vector3d q = si.r;
      for (int b = 0; b < m; ++b) {
        if (b == a || !loaded[b]) continue;
        q.noalias() -= s->a.block<3, 3>(3 * a, 3 * b) * s->slots[s->active[b]].lambda;
      }
      const Eigen::Vector3d next = LocalSolve(s->a.block<3, 3>(3 * a, 3 * a), q, &si);
      change = std::max(change, (next - si.lambda).cwiseAbs().maxCoeff());
      largest = std::max(largest, next.cwiseAbs().maxCoeff());
      si.lambda = next;
      loaded[a] = !next.isZero(0.0);
    }
    out->sweeps = sweep;
    if (change <= options.relative_tolerance * largest || change <= kPgsAbsoluteChangeN) {
      out->converged = true;
      break;
    }
    if (sweep >= kPolishFirstSweep && (sweep - kPolishFirstSweep) % kPolishEvery == 0 &&
        polishes < kMaxPolishes && sweep < options.max_sweeps) {
      if (Polish<B>(*rod, s, m)) {
        ++polishes;
        refresh_loaded();
      }
    }
  }
  out->max_force_change_n = change;
  // Complementarity residual (m): w = A lambda - r.
  double res = 0.0;
  for (int a = 0; a < m; ++a) {
    const Slot& si = s->slots[s->active[a]];
    Eigen::Vector3d w = -si.r;
    for (int b = 0; b < m; ++b) {
      if (!loaded[b]) continue;
      w.noalias() += s->a.block<3, 3>(3 * a, 3 * b) * s->slots[s->active[b]].lambda;
    }
    res = std::max(res, std::abs(std::min(s->a(3 * a, 3 * a) * si.lambda[0], w[0])));
    if (si.lambda[0] > 0.0 && !si.on_cone) res = std::max(res, w.tail<2>().cwiseAbs().maxCoeff());
  }
  out->residual_m = res;
}

template <int B>
void RodContactModel::Impl::SolveT(const Pose& handle, const NodalLoads& external,
                                   const std::vector<RodContact>& contacts,
                                   const std::vector<ContactMaterial>& materials, double dt,
                                   RodContactState::Data* s, RodContactResult* out) const {
  const RodModel& model = rod->model();
  const int capacity = options.max_contacts;
  const int count = std::min(static_cast<int>(contacts.size()), capacity);
  const bool implicit = options.scheme == ContactScheme::kImplicit;

  // 1. The shape the collider ran on: predicted at this pose, or predicted now (flagged).
  if (!s->has_prediction || !SamePose(s->predicted_pose, handle)) {
    out->flags |= kContactFlagNotPredicted;
    ++s->warnings.not_predicted;
    Predict(handle, external, s, &out->rod);
  }
  // 2. d_ext = K^-1 f_ext, and the change d* - d_ext the contact forces of d* caused.
  if (implicit) {
    rod->PackWorldLoads(handle, external, &s->rhs);
    rod->SolveAssembly(s->rhs, &s->d_ext);
    s->dd = s->d_pred - s->d_ext;
  }
  // 3. Validate each contact and set up its frame, J^T columns, material (its stiffness shared
  //    along a line contact: ContactLengthWeights) and history.
  ContactLengthWeights(contacts, options.contact_patch_m, options.contact_blend_m, &s->weights,
                       &s->weight_order);
  s->active.clear();
  out->contacts.resize(count);
  for (int i = 0; i < count; ++i) {
    const RodContact& c = contacts[i];
    ContactForce& cf = out->contacts[i];
    cf = ContactForce();
    cf.key = c.key;
    cf.phase = ContactPhase::kRejected;
    Slot& sl = s->slots[i];
    sl.active = false;
    const double nn = c.normal.norm();
    if (c.element < 0 || c.element >= model.num_elements || !std::isfinite(c.segment_t) ||
        c.segment_t < -1e-9 || c.segment_t > 1.0 + 1e-9 || !c.normal.allFinite() ||
        !(std::abs(nn - 1.0) <= 1e-6) || !std::isfinite(c.penetration_depth_m) ||
        !c.point_on_rod_m.allFinite()) {
      out->flags |= kContactFlagBadContact;
      ++s->warnings.bad_contacts;
      continue;
    }
    if (c.object < 0 || c.object >= static_cast<int>(materials.size()) ||
        !MaterialOk(materials[c.object])) {
      out->flags |= kContactFlagBadMaterial;
      ++s->warnings.bad_materials;
      continue;
    }
    const ContactMaterial& mat = materials[c.object];
    sl.active = true;
    sl.element = c.element;
    sl.t = std::clamp(c.segment_t, 0.0, 1.0);
    sl.basis = ContactBasis(c.normal / nn);
    ContactJacobian<B>(*rod, handle, sl.element, sl.t, sl.basis, &sl.g0, &sl.g1, &sl.block0,
                       &sl.block1);
    sl.x_star = c.point_on_rod_m;
    sl.pen_star = c.penetration_depth_m;
    const double w = s->weights[i];
    sl.damping = w * mat.damping_n_s_per_m;
    sl.k_n = w * (mat.stiffness_n_per_m + mat.damping_n_s_per_m / dt);
    sl.k_t = w * options.tangential_stiffness_ratio * mat.stiffness_n_per_m;
    sl.mu_s = mat.mu_static;
    sl.mu_d = mat.mu_dynamic;
    sl.latched = false;
    sl.on_cone = false;
    const int p = s->Find(c.key);
    if (p >= 0) {
      const Record& r = s->prev[p];
      sl.anchor = r.anchor;
      sl.pen_prev = std::max(0.0, r.penetration);
      sl.slipping_prev = r.slipping;
      sl.lambda = options.warm_start ? Eigen::Vector3d(sl.basis.transpose() * r.force)
                                     : Eigen::Vector3d(Eigen::Vector3d::Zero());
    } else {
      sl.anchor = sl.x_star;
      sl.pen_prev = 0.0;
      sl.slipping_prev = false;
      sl.lambda.setZero();
    }
    sl.b_hat = (sl.damping / dt) * sl.pen_prev;
    // Tangential offset of the predicted contact point from the anchor (contact frame).
    const Eigen::Vector3d offset = sl.basis.transpose() * (sl.x_star - sl.anchor);
    if (implicit) {
      // r_n = c_n - b_hat / k_n with c_n = pen* + n . J (d* - d_ext); r_t = -e_t with
      // e_t = offset_t - (J (d* - d_ext))_t (design note).
      const Eigen::Vector3d delta = ApplyJ<B>(sl, s->dd);
      sl.r[0] = sl.pen_star + delta[0] - sl.b_hat / sl.k_n;
      sl.r.tail<2>() = -(offset.tail<2>() - delta.tail<2>());
    } else {
      // Staggered (seed): explicit penalty from the collided depth, friction trial at x*.
      Eigen::Vector3d f;
      f[0] = std::max(0.0, sl.k_n * sl.pen_star - sl.b_hat);
      f.tail<2>() = -sl.k_t * offset.tail<2>();
      const double tt = f.tail<2>().norm();
      const double mu_limit = sl.slipping_prev ? sl.mu_d : sl.mu_s;
      if (f[0] <= 0.0) {
        f.setZero();
      } else if (tt > mu_limit * f[0]) {
        f.tail<2>() *= sl.mu_d * f[0] / tt;
        sl.on_cone = true;
      }
      sl.lambda = f;
    }
    s->active.push_back(i);
  }
  if (static_cast<int>(contacts.size()) > capacity) {
    out->flags |= kContactFlagOverflow;
    s->warnings.overflowed += static_cast<long>(contacts.size()) - capacity;
  }
  // 4. Implicit: the Delassus problem, solved by projected block Gauss-Seidel.
  out->sweeps = 0;
  out->converged = true;
  out->max_force_change_n = 0.0;
  out->residual_m = 0.0;
  if (implicit && !s->active.empty()) {
    BuildDelassus<B>(s);
    Pgs<B>(s, out);
    if (!out->converged) {
      out->flags |= kContactFlagNotConverged;
      ++s->warnings.not_converged;
    }
  }
  // 5. The rod with external and contact loads (consistent point loads).
  for (int i = 0; i < model.num_nodes; ++i) {
    s->loads.force_n[i] = external.force_n[i];
    s->loads.moment_nm[i] = external.moment_nm[i];
  }
  for (int i : s->active) {
    const Slot& sl = s->slots[i];
    AddPointForce(model, handle, sl.element, sl.t, sl.basis * sl.lambda, &s->loads);
  }
  rod->Solve(handle, s->loads, &s->ws, &out->rod);
  out->handle_force_n = -out->rod.reaction_force_n;
  out->handle_moment_nm = -out->rod.reaction_moment_nm;
  // 6. Report each contact at the solved shape and remember it for the next tick.
  int kept = 0;
  for (int i : s->active) {
    Slot& sl = s->slots[i];
    ContactForce& cf = out->contacts[i];
    const Eigen::Vector3d moved = ApplyJ<B>(sl, s->ws.d) - ApplyJ<B>(sl, s->d_pred);
    const double pen = sl.pen_star - moved[0];
    cf.point_m = sl.x_star + sl.basis * moved;
    cf.normal_force_n = sl.lambda[0];
    cf.force_n = sl.basis * sl.lambda;
    cf.tangential_force_n = sl.basis.template rightCols<2>() * sl.lambda.tail<2>();
    cf.penetration_m = implicit ? pen : sl.pen_star;
    cf.penetration_rate_m_per_s = (cf.penetration_m - sl.pen_prev) / dt;
    const bool frictionless = sl.mu_s == 0.0;
    Record& r = s->next[kept++];
    r.key = contacts[i].key;
    r.element = sl.element;
    r.t = sl.t;
    r.force = cf.force_n;
    r.penetration = cf.penetration_m;
    r.slipping = false;
    if (sl.lambda[0] <= 0.0) {
      // Separated: the spring restarts where the contact next touches.
      cf.phase = ContactPhase::kSeparated;
      r.anchor = cf.point_m;
    } else if (sl.on_cone && !frictionless) {
      // Slipping: move the anchor so the spring carries exactly the friction force.
      const Eigen::Vector3d where = implicit ? cf.point_m : sl.x_star;
      r.anchor = where + sl.basis.template rightCols<2>() * (sl.lambda.tail<2>() / sl.k_t);
      const Eigen::Vector3d step = r.anchor - sl.anchor;
      const double slip_speed = (step - step.dot(sl.basis.col(0)) * sl.basis.col(0)).norm() / dt;
      r.slipping = slip_speed >= options.restick_speed_m_per_s;
      cf.phase = ContactPhase::kSlipping;
    } else {
      cf.phase = ContactPhase::kSticking;
      r.anchor = sl.anchor;
    }
  }
  // 7. Swap in this tick's records, sorted by key for the next lookup.
  std::swap(s->prev, s->next);
  s->num_prev = kept;
  for (int k = 0; k < kept; ++k) s->order[k] = k;
  const std::vector<Record>& recs = s->prev;
  std::sort(s->order.begin(), s->order.begin() + kept,
            [&recs](int a, int b) { return recs[a].key < recs[b].key; });
  s->has_prediction = false;
}

void RodContactModel::Solve(const Pose& handle, const NodalLoads& external_loads,
                            const std::vector<RodContact>& contacts,
                            const std::vector<ContactMaterial>& materials, double dt_s,
                            RodContactState* state, RodContactResult* result) const {
  RodContactState::Data* s = state->data_.get();
  result->flags = 0;
  if (s == nullptr) {  // a state not made by MakeState()
    result->contacts.clear();
    result->handle_force_n.setZero();
    result->handle_moment_nm.setZero();
    result->flags = kContactFlagBadTick;
    return;
  }
  // A bad pose, load or time step: zero force everywhere, forget the history.
  const int m = impl_->options.max_contacts;
  const bool sized = static_cast<int>(s->prev.size()) == m &&
                     static_cast<int>(s->slots.size()) == m &&
                     s->d_pred.size() == impl_->rod->num_unknowns();
  if (!sized || !PoseFinite(handle) || !LoadsOk(external_loads, impl_->rod->model().num_nodes) ||
      !std::isfinite(dt_s) || !(dt_s > 0.0)) {
    const int count = std::min(static_cast<int>(contacts.size()), impl_->options.max_contacts);
    result->contacts.resize(count);
    for (int i = 0; i < count; ++i) {
      result->contacts[i] = ContactForce();
      result->contacts[i].key = contacts[i].key;
      result->contacts[i].phase = ContactPhase::kRejected;
    }
    result->handle_force_n.setZero();
    result->handle_moment_nm.setZero();
    result->sweeps = 0;
    result->converged = true;
    result->max_force_change_n = 0.0;
    result->residual_m = 0.0;
    result->flags = kContactFlagBadTick;
    ++s->warnings.bad_ticks;
    if (sized) s->Forget();
    return;
  }
  if (impl_->rod->dof_per_node() == 6) {
    impl_->SolveT<6>(handle, external_loads, contacts, materials, dt_s, s, result);
  } else {
    impl_->SolveT<5>(handle, external_loads, contacts, materials, dt_s, s, result);
  }
}

Eigen::Vector3d ContactPointDisplacement(const LinearRod& rod, const Pose& handle, int element,
                                         double t, const Eigen::VectorXd& d) {
  Slot s;
  s.basis.setIdentity();
  if (rod.dof_per_node() == 6) {
    ContactJacobian<6>(rod, handle, element, t, s.basis, &s.g0, &s.g1, &s.block0, &s.block1);
    return ApplyJ<6>(s, d);
  }
  ContactJacobian<5>(rod, handle, element, t, s.basis, &s.g0, &s.g1, &s.block0, &s.block1);
  return ApplyJ<5>(s, d);
}

}  // namespace pliant::core
