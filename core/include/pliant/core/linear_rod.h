#pragma once
/// \file linear_rod.h
/// The linear rod, factor once. The clamp holds the rod's rest shape fixed in the handle frame, so
/// the stiffness written in the handle (or rod) frame never depends on the stylus pose. Create()
/// assembles and factors it once; each tick Solve() only rotates the loads in (R^T f), solves with the
/// cached factor, and rotates the deflections out (R d). The seed instead re-assembled and re-factored
/// in the world frame every tick (seed_procedure.h keeps that procedure for comparison).
///
/// Solve() allocates nothing, locks nothing and throws nothing: it runs inside the 1 kHz tick.

#include <memory>

#include "pliant/core/beam_element.h"
#include "pliant/core/rod_loads.h"
#include "pliant/core/rod_model.h"
#include "pliant/core/rod_solution.h"
#include "pliant/core/status.h"

namespace pliant::core {

template <int B>
class BlockTridiagonal;

/// Which factorisation a linear rod uses. All three give the same solution to round-off.
enum class LinearSolverKind {
  kBlockCholesky,  ///< block-tridiagonal LDL^T, a Cholesky without square roots (default, fastest).
  kBandLU,         ///< the seed's compact band LU with partial pivoting.
  kDenseLU,        ///< Eigen dense LU with partial pivoting (comparison only).
};

/// Scratch of a linear solve (the per-tick state). Made by LinearRod::MakeWorkspace().
struct LinearRodWorkspace {
  Eigen::VectorXd f, d, r;  ///< loads, displacements, residual (assembly frame).
};

/// What a linear solve should compute besides displacements and the reaction.
struct LinearSolveOptions {
  bool node_frames = true;  ///< deformed node triads (costs an exponential map per node).
  bool residual = true;     ///< normwise relative backward error (one block mat-vec).
};

/// A factored linear rod. Move-only; immutable after Create().
class LinearRod {
 public:
  LinearRod();
  ~LinearRod();
  LinearRod(LinearRod&&) noexcept;
  LinearRod& operator=(LinearRod&&) noexcept;

  /// Assembles K in the rod frame, applies the clamp and factors it. Fails with a message when K is
  /// not positive definite to working precision (e.g. E so small that EI/L^3 underflows).
  static Status Create(const RodModel& model, LinearSolverKind kind, LinearRod* out);

  /// Workspace sized for this rod.
  LinearRodWorkspace MakeWorkspace() const;

  /// Static solution for nodal loads given in the world frame with the handle at `handle`.
  /// `out` must be sized (RodSolution::Resize(num_nodes)). Allocation-free.
  void Solve(const Pose& handle, const NodalLoads& world_loads, LinearRodWorkspace* ws,
             RodSolution* out, const LinearSolveOptions& options = {}) const;

  /// Pieces of the solve for solvers built on the cached factor (the contact solve of
  /// rod_contact.h). The assembly frame is the frame K is written and factored in: the handle frame
  /// for 12-DOF rods, the rod frame (x along the rod) for 10-DOF rods. Unknowns are the
  /// displacements and rotations of nodes 1..num_nodes-1 (node 0 is clamped), dof_per_node() each:
  /// (u, theta) for 6, (u, theta_y, theta_z) for 5.
  ///
  /// Number of unknowns, (num_nodes - 1) * dof_per_node().
  int num_unknowns() const;
  /// Rotation assembly frame <- handle frame (identity for 12 DOF, rod_frame^T for 10 DOF).
  const Eigen::Matrix3d& assembly_from_handle() const;
  /// Generalised loads (size num_unknowns(), assembly frame) of nodal loads given in the world
  /// frame with the handle at `handle`; node 0's loads go to the clamp and are not included. This is
  /// the right-hand side Solve() uses. `b` must be sized. Allocation-free.
  void PackWorldLoads(const Pose& handle, const NodalLoads& world_loads, Eigen::VectorXd* b) const;
  /// x = K^-1 b in the assembly frame with the cached factor (sizes num_unknowns(); `x` must not
  /// alias `b`). Allocation-free.
  void SolveAssembly(const Eigen::VectorXd& b, Eigen::VectorXd* x) const;
  /// The dense compliance K^-1 in the assembly frame (num_unknowns() square), one solve per unit
  /// vector with the cached factor, symmetrised. Allocates; not for the tick.
  void DenseCompliance(Eigen::MatrixXd* out) const;

  /// The assembled stiffness K (assembly frame, node 0 clamped, node j block j - 1) when
  /// dof_per_node() == B (5 or 6), else null: for solvers that add contact stiffness to it (the
  /// PGS polish of rod_contact.cpp).
  template <int B>
  const BlockTridiagonal<B>* stiffness() const;

  const RodModel& model() const;
  int dof_per_node() const;
  LinearSolverKind solver() const;
  /// 1-norm condition estimate of the diagonally scaled stiffness (computed once in Create()).
  double condition_estimate() const;
  /// Storage of each solver for this rod (seed eqs. 8 and 9 against the block storage).
  StorageReport storage() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

/// Consistent nodal loads of `loads` (handle frame) on the rest geometry.
void RestNodalLoads(const RodModel& model, const std::vector<LoadDef>& loads, NodalLoads* out);

}  // namespace pliant::core
