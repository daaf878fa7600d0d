#pragma once
/// \file corotational_rod.h
/// Large deflection: the co-rotational 3D beam (element-independent co-rotational formulation after
/// Crisfield 1990 and Battini & Pacoste 2002, "Co-rotational beam elements with warping effects in
/// instability problems", CMAME 191). Each element carries a frame that follows its chord and the
/// mean rotation of its end nodes; relative to that frame the deformation is small and the linear
/// element applies. Nodal rotations are unit quaternions updated multiplicatively by spins, so any
/// rotation (past 180 degrees, a full turn) is represented without singularity.
///
/// Newton iterations use the consistent tangent (material + geometric parts after Battini &
/// Pacoste, with the moment terms differentiated exactly: see corotational_rod.cpp; a finite-
/// difference test checks it), assembled block-tridiagonally and factored with block LU (the
/// tangent is unsymmetric away from equilibrium). Loads are applied in `load_steps` increments
/// with a secant predictor between them and a slope line search inside; a step that fails to
/// converge is bisected. Displacements, not positions, are the unknowns, so element stretches keep
/// full relative precision however small the load. `tangent_reuse` = k > 1 re-factors the tangent only every k iterations
/// (modified Newton: the seed's approximation); the answer is the same at convergence, the cost is
/// more iterations or, with an iteration budget per tick, a force error (docs/ACCURACY.md).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/StdVector>
#include <vector>

#include "pliant/core/block_tridiagonal.h"
#include "pliant/core/rod_loads.h"
#include "pliant/core/rod_model.h"
#include "pliant/core/rod_solution.h"
#include "pliant/core/status.h"

namespace pliant::core {

/// Solver settings with documented defaults.
struct CorotationalOptions {
  int load_steps = 10;         ///< initial load increments, >= 1.
  int max_iterations = 40;     ///< Newton iterations per increment before it is bisected.
  int max_bisections = 12;     ///< total halvings of an increment before giving up.
  int tangent_reuse = 1;       ///< k: re-factor the tangent every k iterations (1 = full Newton).
  /// Force residual (relative to the load) at convergence. Where round-off stops Newton above
  /// it, the solve is accepted when the normwise backward error is at round-off (1e-13).
  double tolerance = 1e-11;
  /// Slope line search along each Newton step. A full Newton step from a straight rod stretches
  /// its elements (the linear prediction moves nodes along tangents), which makes the tangent
  /// indefinite on fine meshes; the line search keeps Newton from wandering off.
  bool line_search = true;
};

/// Configuration and scratch of a co-rotational rod (the state of a run). Positions and rotations
/// are in the handle frame; node 0 stays clamped at its rest pose.
namespace internal {
/// What the co-rotational element's tangent needs from its force evaluation (frame axes, the
/// nodal images q of the rest e2 axis, local rotations and their T_s^-1, local and end moments,
/// the spin map's parts), kept per element by CorotationalRod::Evaluate so that
/// CorotationalRod::AssembleTangent can add the tangent of an evaluated shape without
/// evaluating it again.
struct CorotationalElementKinematics {
  Eigen::Vector3d r1, r2, r3, q1, q2, q, th1, th2, a1, a2, mu, h_u1, s1, s2;
  Eigen::Matrix3d rr, ti1, ti2, g0;
  Eigen::Matrix<double, 6, 1> mbar;
  double inv_l = 0.0, qx = 0.0, qy = 0.0, qz = 0.0, eta = 0.0, c = 0.0, n_axial = 0.0;
};
}  // namespace internal

struct CorotationalState {
  /// (num_nodes) displacements from the rest positions (m): the primary unknowns, so that
  /// element stretches keep full relative precision under small loads.
  std::vector<Eigen::Vector3d> displacement_m;
  std::vector<Eigen::Vector3d> position_m;  ///< (num_nodes) rest + displacement (m).
  std::vector<Eigen::Quaterniond, Eigen::aligned_allocator<Eigen::Quaterniond>> rotation;  ///< rest -> current
  // Scratch, sized by CorotationalRod::MakeState().
  BlockTridiagonal<6> tangent;
  BlockLU<6> factor;
  bool factor_valid = false;
  int iterations_since_factor = 0;
  Eigen::VectorXd residual, delta;
  double backward_error = 0.0;  ///< of the last Evaluate(), as RodSolution::residual.
  std::vector<Eigen::Vector3d> saved_displacement;  ///< line-search start (num_nodes).
  std::vector<Eigen::Quaterniond, Eigen::aligned_allocator<Eigen::Quaterniond>> saved_rotation;
  NodalLoads external;
  std::vector<Eigen::Vector3d> chord;  ///< (num_elements) current element axes (unit).
  std::vector<double> chord_length;    ///< (num_elements) current chord lengths (m).
  std::vector<double> stretch;         ///< (num_elements) chord length - rest length (m).
  Eigen::Matrix<double, 6, 1> clamp_force = Eigen::Matrix<double, 6, 1>::Zero();  ///< internal force at node 0.
  /// (num_elements) of the last Evaluate(), for AssembleTangent().
  std::vector<internal::CorotationalElementKinematics> kinematics;
};

/// One Newton iteration's outcome.
struct IterationReport {
  double residual = 0.0;     ///< force residual (relative to the load) before the update.
  double step_length = 1.0;  ///< fraction of the Newton step taken (line search).
  bool refactored = false;
  bool ok = true;            ///< false if the tangent could not be factored or values went non-finite.
};

/// The co-rotational rod model (immutable during a run).
class CorotationalRod {
 public:
  /// Builds per-element local stiffness from `model` (kept by value).
  static Status Create(const RodModel& model, CorotationalRod* out);

  /// A state at the rest configuration, with all scratch sized.
  CorotationalState MakeState() const;
  /// Returns `state` to the rest configuration.
  void Reset(CorotationalState* state) const;

  /// Static solve from the rest configuration for `loads` (handle frame), with load stepping and
  /// bisection. Fills `out` in the world frame of `handle`. Errors say why (no convergence within
  /// the bisection budget, a singular tangent).
  Status Solve(const std::vector<LoadDef>& loads, const CorotationalOptions& options,
               const Pose& handle, CorotationalState* state, RodSolution* out) const;

  /// One Newton iteration toward equilibrium with `lambda` times `loads`, from the current state.
  /// Re-factors when `refactor` or when no valid factor exists. Allocation-free. For the tick and
  /// for measuring stale tangents.
  IterationReport Iterate(const std::vector<LoadDef>& loads, double lambda, bool refactor,
                          CorotationalState* state, bool line_search = false) const;

  /// Internal forces (and the tangent when `tangent`) of the current state; residual = f_ext -
  /// f_int for lambda * loads. Returns the force residual max|r| / max(|f_ext|, |reaction|) (unit-
  /// scaled) and stores the normwise backward error in state->backward_error.
  double Evaluate(const std::vector<LoadDef>& loads, double lambda, bool tangent,
                  CorotationalState* state) const;
  /// The tangent of the shape last evaluated: state->tangent set to what Evaluate() with
  /// `tangent` would assemble, to the bit, from the element kinematics that evaluation kept.
  /// The caller must not have changed the shape since (a force-only evaluation followed by the
  /// decision that a Newton step is needed after all: the forces are not evaluated twice).
  void AssembleTangent(CorotationalState* state) const;

  /// Fills `out` (world frame of `handle`) from `state`.
  void Fill(const CorotationalState& state, const Pose& handle, RodSolution* out) const;

  /// The second half of an iteration for callers that add their own terms: after Evaluate() (with
  /// the tangent when `refactor`) and after adding, say, contact springs to state->residual (their
  /// forces) and state->tangent (their stiffness), factors the tangent when `refactor` or when no
  /// valid factor exists (the caller must then have assembled it), solves and takes the full
  /// Newton step (no line search: Evaluate() does not know the caller's terms). `residual` is the caller's measure of the residual before the
  /// step, reported back. Allocation-free.
  /// `max_rotation_rad` (> 0) limits the step: when some node's spin increment is larger, the
  /// whole step is scaled down to it (IterationReport::step_length < 1). A full Newton step from a
  /// shape far from equilibrium (a new stiff contact, a fast handle turn) can rotate a short
  /// element's nodes by radians, where the co-rotational tangent no longer describes the rod and
  /// the next step diverges; half a radian per iteration keeps every step inside the region where
  /// the linearisation of the element rotations holds (the error of the rotation vector update
  /// is of order theta^2 / 2).
  /// `max_translation_m` likewise limits the largest nodal translation increment.
  IterationReport SolveAndUpdate(bool refactor, double residual, CorotationalState* state,
                                 double max_rotation_rad = 1e300,
                                 double max_translation_m = 1e300) const;

  /// Backtracking for callers with their own merit: the configuration before the last
  /// SolveAndUpdate() plus `alpha` times its step (alpha in (0, 1]). Allocation-free.
  void RescaleLastStep(double alpha, CorotationalState* state) const { ApplyStep(alpha, state); }

  /// Infinity norm of the unit-scaled rest stiffness (moment rows over the rod length, rotation
  /// columns times it; N/m): the ||K|| of the normwise backward error (RodSolution::residual), for
  /// callers that measure their own residual.
  double scaled_stiffness_norm() const { return norm_k_; }

  const RodModel& model() const { return model_; }

 private:
  // The second half of Iterate(): factor (when `refactor`; Evaluate() must have assembled the
  // tangent), solve, update with the optional line search. `residual` is Evaluate()'s result.
  IterationReport Step(const std::vector<LoadDef>& loads, double lambda, bool refactor,
                       double residual, CorotationalState* state, bool line_search,
                       double max_rotation_rad = 1e300, double max_translation_m = 1e300) const;
  // Sets the configuration to saved + alpha * delta.
  void ApplyStep(double alpha, CorotationalState* state) const;
  struct ElementStiffness {
    double axial = 0.0;                       // EA / l0
    Eigen::Matrix<double, 6, 6> rotational;  // on (theta1, theta2) local: torsion, bending y, z
  };
  RodModel model_;
  std::vector<ElementStiffness> elements_;
  double norm_k_ = 0.0;  // infinity norm of the unit-scaled rest stiffness
};

/// Element-level co-rotational internal force and tangent, exposed for tests (finite-difference
/// checks of the consistent tangent). `chord` = x2 - x1, `stretch` = |chord| - l0 (computed by
/// the caller without cancellation); nodal rotations rg1, rg2 (rest -> current);
/// r0 the element's rest frame. DOF order (u1, w1, u2, w2), w = spatial spin.
void CorotationalElementForce(const Eigen::Vector3d& chord, double stretch,
                              const Eigen::Matrix3d& rg1, const Eigen::Matrix3d& rg2,
                              const Eigen::Matrix3d& r0, double axial_stiffness,
                              const Eigen::Matrix<double, 6, 6>& rotational_stiffness,
                              Eigen::Matrix<double, 12, 1>* force,
                              Eigen::Matrix<double, 12, 12>* tangent);

}  // namespace pliant::core
