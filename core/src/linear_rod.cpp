#include "pliant/core/linear_rod.h"

#include <Eigen/LU>

#include "linear_assembly.h"
#include "pliant/core/band_lu.h"
#include "pliant/core/block_tridiagonal.h"

namespace pliant::core {

struct LinearRod::Impl {
  virtual ~Impl() = default;
  virtual void Solve(const Pose& handle, const NodalLoads& loads, LinearRodWorkspace* ws,
                     RodSolution* out, const LinearSolveOptions& options) const = 0;
  virtual void PackWorldLoads(const Pose& handle, const NodalLoads& loads,
                              Eigen::VectorXd* b) const = 0;
  virtual void SolveAssembly(const Eigen::VectorXd& b, Eigen::VectorXd* x) const = 0;
  RodModel model;
  Eigen::Matrix3d asm_from_handle = Eigen::Matrix3d::Identity();
  LinearSolverKind kind = LinearSolverKind::kBlockCholesky;
  int dof = 6;
  double condition = 0.0;
};

namespace {

template <int B>
struct LinearRodImpl final : LinearRod::Impl {
  using Block = Eigen::Matrix<double, B, B>;

  BlockTridiagonal<B> k;  // asm_from_handle (base): identity (B = 6) or rod_frame^T (B = 5).
  BlockCholesky<B> chol;
  BandLU band;
  Eigen::PartialPivLU<Eigen::MatrixXd> dense;
  double norm_k = 0.0;  // infinity norm of the unit-scaled stiffness, for the backward error

  Status Build() {
    const int n = model.num_elements;
    asm_from_handle = (B == 6) ? Eigen::Matrix3d(Eigen::Matrix3d::Identity())
                               : Eigen::Matrix3d(model.rod_frame.transpose());
    // 1. Assemble element stiffnesses straight into block-tridiagonal storage (node 0 clamped).
    internal::AssembleLinearStiffness<B>(model, asm_from_handle, &k);
    // 2. Factor once. The Cholesky is always made: it gives the condition estimate.
    chol.Reserve(n);
    if (!chol.Factor(k)) {
      return Status::Error(
          "rod stiffness is not positive definite to working precision (check E, section and "
          "element count)");
    }
    condition = chol.ConditionEstimate(k);
    norm_k = internal::ScaledNormInf<B>(k, model.length_m);
    if (kind == LinearSolverKind::kBandLU) {
      const int m = 2 * B - 1;
      band.Reserve(n * B, m, m);
      for (int i = 0; i < n; ++i) {
        for (int r = 0; r < B; ++r) {
          for (int c = 0; c < B; ++c) {
            band.Add(i * B + r, i * B + c, k.diag(i)(r, c));
            if (i + 1 < n) {
              band.Add((i + 1) * B + r, i * B + c, k.lower(i)(r, c));
              band.Add(i * B + r, (i + 1) * B + c, k.upper(i)(r, c));
            }
          }
        }
      }
      if (!band.Factor()) return Status::Error("rod stiffness is singular (band LU pivot is zero)");
    } else if (kind == LinearSolverKind::kDenseLU) {
      dense.compute(k.ToDense());
    }
    return Status::Ok();
  }

  void PackWorldLoads(const Pose& handle, const NodalLoads& loads,
                      Eigen::VectorXd* b) const override {
    // Rotate the world loads into the assembly frame: R_asm<-handle * R_handle<-world.
    const Eigen::Matrix3d asm_from_world = asm_from_handle * handle.rotation.transpose();
    for (int i = 1; i <= model.num_elements; ++i) {
      b->template segment<B>((i - 1) * B) = internal::PackNodeLoad<B>(
          asm_from_world * loads.force_n[i], asm_from_world * loads.moment_nm[i]);
    }
  }

  void SolveAssembly(const Eigen::VectorXd& b, Eigen::VectorXd* x) const override {
    switch (kind) {
      case LinearSolverKind::kBlockCholesky: chol.Solve(b, x); break;
      case LinearSolverKind::kBandLU: band.Solve(b, x); break;
      case LinearSolverKind::kDenseLU: *x = dense.solve(b); break;
    }
  }

  void Solve(const Pose& handle, const NodalLoads& loads, LinearRodWorkspace* ws, RodSolution* out,
             const LinearSolveOptions& options) const override {
    // 1. Rotate the world loads into the assembly frame.
    PackWorldLoads(handle, loads, &ws->f);
    // 2. Solve with the cached factor.
    SolveAssembly(ws->f, &ws->d);
    // 3. Relative backward error of this solve.
    if (options.residual) {
      k.Multiply(ws->d, &ws->r);
      ws->r = ws->f - ws->r;
      out->residual = internal::BackwardError<B>(ws->r, ws->d, ws->f, norm_k, model.length_m);
    }
    // 4. Reaction at the clamp, from statics.
    internal::StaticReaction(model, handle, loads, out);
    // 5. Rotate the deflections out and place the nodes.
    internal::FillLinearSolution<B>(model, handle, asm_from_handle.transpose(), ws->d,
                                    options.node_frames, out);
    out->condition_estimate = condition;
  }
};

}  // namespace

LinearRod::LinearRod() = default;
LinearRod::~LinearRod() = default;
LinearRod::LinearRod(LinearRod&&) noexcept = default;
LinearRod& LinearRod::operator=(LinearRod&&) noexcept = default;

namespace {

template <int B>
Status CreateImpl(const RodModel& model, LinearSolverKind kind,
                  std::unique_ptr<LinearRod::Impl>* out) {
  auto p = std::make_unique<LinearRodImpl<B>>();
  p->model = model;
  p->kind = kind;
  p->dof = B;
  if (Status st = p->Build(); !st.ok()) return st;
  *out = std::move(p);
  return Status::Ok();
}

}  // namespace

Status LinearRod::Create(const RodModel& model, LinearSolverKind kind, LinearRod* out) {
  std::unique_ptr<Impl> impl;
  const Status st = model.torsion ? CreateImpl<6>(model, kind, &impl)
                                  : CreateImpl<5>(model, kind, &impl);
  if (!st.ok()) return st;
  out->impl_ = std::move(impl);
  return Status::Ok();
}

LinearRodWorkspace LinearRod::MakeWorkspace() const {
  const int size = impl_->model.num_elements * impl_->dof;
  LinearRodWorkspace ws;
  ws.f.setZero(size);
  ws.d.setZero(size);
  ws.r.setZero(size);
  return ws;
}

void LinearRod::Solve(const Pose& handle, const NodalLoads& world_loads, LinearRodWorkspace* ws,
                      RodSolution* out, const LinearSolveOptions& options) const {
  impl_->Solve(handle, world_loads, ws, out, options);
}

int LinearRod::num_unknowns() const { return impl_->model.num_elements * impl_->dof; }
const Eigen::Matrix3d& LinearRod::assembly_from_handle() const { return impl_->asm_from_handle; }
void LinearRod::PackWorldLoads(const Pose& handle, const NodalLoads& world_loads,
                               Eigen::VectorXd* b) const {
  impl_->PackWorldLoads(handle, world_loads, b);
}
void LinearRod::SolveAssembly(const Eigen::VectorXd& b, Eigen::VectorXd* x) const {
  impl_->SolveAssembly(b, x);
}
void LinearRod::DenseCompliance(Eigen::MatrixXd* out) const {
  const int size = num_unknowns();
  out->resize(size, size);
  Eigen::VectorXd e = Eigen::VectorXd::Zero(size), x(size);
  for (int j = 0; j < size; ++j) {
    e[j] = 1.0;
    impl_->SolveAssembly(e, &x);
    out->col(j) = x;
    e[j] = 0.0;
  }
  // K is symmetric, so is K^-1; averaging removes the round-off asymmetry of the column solves.
  const Eigen::MatrixXd sym = 0.5 * (*out + out->transpose());
  *out = sym;
}

template <int B>
const BlockTridiagonal<B>* LinearRod::stiffness() const {
  // The impl of a rod with B DOF per node is LinearRodImpl<B> (Create): no RTTI in the tick.
  if (impl_ == nullptr || impl_->dof != B) return nullptr;
  return &static_cast<const LinearRodImpl<B>*>(impl_.get())->k;
}
template const BlockTridiagonal<5>* LinearRod::stiffness<5>() const;
template const BlockTridiagonal<6>* LinearRod::stiffness<6>() const;

const RodModel& LinearRod::model() const { return impl_->model; }
int LinearRod::dof_per_node() const { return impl_->dof; }
LinearSolverKind LinearRod::solver() const { return impl_->kind; }
double LinearRod::condition_estimate() const { return impl_->condition; }
StorageReport LinearRod::storage() const {
  return ComputeStorage(impl_->model.num_elements, impl_->dof);
}

void RestNodalLoads(const RodModel& model, const std::vector<LoadDef>& loads, NodalLoads* out) {
  out->Resize(model.num_nodes);
  std::vector<Eigen::Vector3d> axis(model.num_elements);
  for (int e = 0; e < model.num_elements; ++e) axis[e] = model.element_frame[e].col(0);
  AccumulateLoads(model, loads, axis, 1.0, out);
}

}  // namespace pliant::core
