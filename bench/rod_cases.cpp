/// The benchmark cases. Each case is a small class with Setup() (allocates, untimed), Step(i) (the
/// timed work of one iteration; i picks the handle pose) and CheckTip() (the tip displacement in the
/// handle frame at the identity pose, for the setup check against the block Cholesky).

#include <benchmark/benchmark.h>

#include <Eigen/LU>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <cmath>
#include <cstring>
#include <memory>

#include "pliant/core/band_lu.h"
#include "pliant/core/beam_element.h"
#include "pliant/core/corotational_rod.h"
#include "pliant/core/linear_rod.h"
#include "pliant/core/seed_procedure.h"
#include "bench_case.h"
#include "rod_bench.h"

extern "C" {
void dgbsv_(const int* n, const int* kl, const int* ku, const int* nrhs, double* ab, const int* ldab,
            int* ipiv, double* b, const int* ldb, int* info);
/// Fortran CHARACTER arguments carry a hidden length (gfortran >= 8: size_t) after the others.
void dpbsv_(const char* uplo, const int* n, const int* kd, const int* nrhs, double* ab,
            const int* ldab, double* b, const int* ldb, int* info, size_t uplo_len);
}

namespace pliant::bench {
namespace {

using core::BlockTridiagonal;
using core::Pose;

std::vector<std::unique_ptr<RodScene>>& SceneStore() {
  static std::vector<std::unique_ptr<RodScene>> store;
  return store;
}

/// Tip translation (last free node) of a displacement vector with 6 DOF per node.
Eigen::Vector3d TipOf(const Eigen::VectorXd& d) { return d.segment<3>(d.size() - 6); }

/// The seed's full per-tick procedure with band LU (core::SeedProcedure, steps 1-8).
class SeedBandLuCase final : public CaseBase {
 public:
  explicit SeedBandLuCase(const RodScene& s) : s_(s) {}
  bool Setup(std::string* error) {
    const core::Status st = seed_.Create(s_.model);
    if (!st.ok()) *error = st.message();
    out_.Resize(s_.model.num_nodes);
    return st.ok();
  }
  bool Step(size_t i) {
    const bool ok = seed_.Solve(s_.poses[i % s_.poses.size()], s_.nodal_loads, &out_);
    benchmark::DoNotOptimize(out_.tip_position_m.data());
    return ok;
  }
  Eigen::Vector3d CheckTip() {
    seed_.Solve(Pose{}, s_.nodal_loads, &out_);
    return out_.tip_displacement_m;
  }

 private:
  const RodScene& s_;
  core::SeedProcedure seed_;
  core::RodSolution out_;
};

/// The seed's steps 1-8 with Eigen's dense PartialPivLU in place of the band LU: element
/// transforms, local stiffness, rotation to the world, assembly into a dense N x N matrix (seed
/// eq. 8), clamp, load vector, dense factor and solve, then reaction and node positions as the
/// seed procedure does. Written here from the public element API (core has no dense per-tick path).
class SeedDenseLuCase final : public CaseBase {
 public:
  explicit SeedDenseLuCase(const RodScene& s) : s_(s) {}
  bool Setup(std::string*) {
    const int n = s_.model.num_elements * 6;
    k_.setZero(n, n);
    lu_ = Eigen::PartialPivLU<Eigen::MatrixXd>(n);
    f_.setZero(n);
    d_.setZero(n);
    out_.Resize(s_.model.num_nodes);
    return true;
  }
  bool Step(size_t i) {
    Solve(s_.poses[i % s_.poses.size()]);
    benchmark::DoNotOptimize(out_.tip_position_m.data());
    return true;
  }
  Eigen::Vector3d CheckTip() {
    Solve(Pose{});
    return out_.tip_displacement_m;
  }

 private:
  void Solve(const Pose& handle) {
    const core::RodModel& m = s_.model;
    const int n = m.num_elements;
    // Steps 1-5: element transforms, local stiffness, world stiffness, dense assembly, clamp.
    k_.setZero();
    Eigen::Matrix<double, 6, 6> k01 = Eigen::Matrix<double, 6, 6>::Zero();
    for (int e = 0; e < n; ++e) {
      const core::Matrix12d ke = core::RotateElementStiffness(
          handle.rotation * m.element_frame[e],
          core::BeamLocalStiffness(m.youngs_modulus_pa, m.shear_modulus_pa, m.element_section[e],
                                   m.element_length_m[e]));
      for (int a = 0; a < 2; ++a) {
        for (int b = 0; b < 2; ++b) {
          const int na = e + a, nb = e + b;
          if (na == 0 && nb == 1) k01 = ke.block<6, 6>(0, 6);
          if (na == 0 || nb == 0) continue;
          k_.block<6, 6>((na - 1) * 6, (nb - 1) * 6) += ke.block<6, 6>(a * 6, b * 6);
        }
      }
    }
    // Step 6: load vector (world frame = assembly frame).
    for (int i = 1; i <= n; ++i) {
      f_.segment<3>((i - 1) * 6) = s_.nodal_loads.force_n[i];
      f_.segment<3>((i - 1) * 6 + 3) = s_.nodal_loads.moment_nm[i];
    }
    // Steps 7-8: dense LU with partial pivoting and the two triangular solves.
    lu_.compute(k_);
    d_ = lu_.solve(f_);
    // Reaction at the clamp and node positions.
    Eigen::Matrix<double, 6, 1> f0;
    f0 << s_.nodal_loads.force_n[0], s_.nodal_loads.moment_nm[0];
    const Eigen::Matrix<double, 6, 1> r0 = k01 * d_.head<6>() - f0;
    out_.reaction_force_n = r0.head<3>();
    out_.reaction_moment_nm = r0.tail<3>();
    out_.node_position_m[0] = handle.position_m + handle.rotation * m.rest_position_m[0];
    for (int i = 1; i <= n; ++i) {
      out_.node_position_m[i] = handle.position_m + handle.rotation * m.rest_position_m[i] +
                                d_.segment<3>((i - 1) * 6);
    }
    out_.tip_position_m = out_.node_position_m[n];
    out_.tip_displacement_m = handle.rotation.transpose() * d_.segment<3>((n - 1) * 6);
  }

  const RodScene& s_;
  Eigen::MatrixXd k_;
  Eigen::PartialPivLU<Eigen::MatrixXd> lu_;
  Eigen::VectorXd f_, d_;
  core::RodSolution out_;
};

/// Eigen dense PartialPivLU factor + solve alone, on the assembled matrix (no assembly timed).
class EigenDenseLuCase final : public CaseBase {
 public:
  explicit EigenDenseLuCase(const RodScene& s) : s_(s) {}
  bool Setup(std::string*) {
    k_ = s_.stiffness.ToDense();
    lu_ = Eigen::PartialPivLU<Eigen::MatrixXd>(k_.rows());
    d_.setZero(k_.rows());
    return true;
  }
  bool Step(size_t) {
    lu_.compute(k_);
    d_ = lu_.solve(s_.load_vector);
    benchmark::DoNotOptimize(d_.data());
    return true;
  }
  Eigen::Vector3d CheckTip() {
    Step(0);
    return TipOf(d_);
  }

 private:
  const RodScene& s_;
  Eigen::MatrixXd k_;
  Eigen::PartialPivLU<Eigen::MatrixXd> lu_;
  Eigen::VectorXd d_;
};

/// LAPACK dgbsv (general band LU with partial pivoting, kl = ku = 11) factor + solve. dgbsv
/// overwrites its matrix and right-hand side, so each iteration first copies both from a master
/// already in LAPACK band layout (a memcpy; the copy is timed).
class LapackDgbsvCase final : public CaseBase {
 public:
  explicit LapackDgbsvCase(const RodScene& s) : s_(s) {}
  bool Setup(std::string*) {
    n_ = s_.stiffness.size();
    kl_ = ku_ = 11;
    ldab_ = 2 * kl_ + ku_ + 1;
    master_.assign(static_cast<size_t>(ldab_) * n_, 0.0);
    const Eigen::MatrixXd dense = s_.stiffness.ToDense();
    for (int j = 0; j < n_; ++j) {
      for (int i = std::max(0, j - ku_); i <= std::min(n_ - 1, j + kl_); ++i) {
        master_[static_cast<size_t>(j) * ldab_ + (kl_ + ku_ + i - j)] = dense(i, j);
      }
    }
    ab_ = master_;
    ipiv_.assign(n_, 0);
    b_.setZero(n_);
    return true;
  }
  bool Step(size_t) {
    std::memcpy(ab_.data(), master_.data(), master_.size() * sizeof(double));
    b_ = s_.load_vector;
    const int nrhs = 1;
    int info = 0;
    dgbsv_(&n_, &kl_, &ku_, &nrhs, ab_.data(), &ldab_, ipiv_.data(), b_.data(), &n_, &info);
    benchmark::DoNotOptimize(b_.data());
    benchmark::ClobberMemory();
    return info == 0;
  }
  Eigen::Vector3d CheckTip() {
    Step(0);
    return TipOf(b_);
  }

 private:
  const RodScene& s_;
  int n_ = 0, kl_ = 0, ku_ = 0, ldab_ = 0;
  std::vector<double> master_, ab_;
  std::vector<int> ipiv_;
  Eigen::VectorXd b_;
};

/// LAPACK dpbsv (SPD band Cholesky, upper, kd = 11) factor + solve; copies as dgbsv does.
class LapackDpbsvCase final : public CaseBase {
 public:
  explicit LapackDpbsvCase(const RodScene& s) : s_(s) {}
  bool Setup(std::string*) {
    n_ = s_.stiffness.size();
    kd_ = 11;
    ldab_ = kd_ + 1;
    master_.assign(static_cast<size_t>(ldab_) * n_, 0.0);
    const Eigen::MatrixXd dense = s_.stiffness.ToDense();
    for (int j = 0; j < n_; ++j) {
      for (int i = std::max(0, j - kd_); i <= j; ++i) {
        master_[static_cast<size_t>(j) * ldab_ + (kd_ + i - j)] = dense(i, j);
      }
    }
    ab_ = master_;
    b_.setZero(n_);
    return true;
  }
  bool Step(size_t) {
    std::memcpy(ab_.data(), master_.data(), master_.size() * sizeof(double));
    b_ = s_.load_vector;
    const int nrhs = 1;
    int info = 0;
    const char uplo = 'U';
    dpbsv_(&uplo, &n_, &kd_, &nrhs, ab_.data(), &ldab_, b_.data(), &n_, &info, 1);
    benchmark::DoNotOptimize(b_.data());
    benchmark::ClobberMemory();
    return info == 0;
  }
  Eigen::Vector3d CheckTip() {
    Step(0);
    return TipOf(b_);
  }

 private:
  const RodScene& s_;
  int n_ = 0, kd_ = 0, ldab_ = 0;
  std::vector<double> master_, ab_;
  Eigen::VectorXd b_;
};

/// Eigen SimplicialLDLT with natural ordering (the band is already optimal): factor once in
/// Setup(), time the solve only. With `full_pattern` the sparse matrix holds every entry of the
/// block-tridiagonal pattern, explicit zeros included: the structure of any rod in any orientation,
/// and what the band and block solvers work on. Without it only the nonzeros are kept; for this
/// straight rod along a handle axis the axial, torsion and two bending problems then decouple and
/// the factor has about a quarter of the entries (a structure a curved or tilted rod does not have).
class EigenLdltSolveCase final : public CaseBase {
 public:
  using Ldlt = Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower,
                                     Eigen::NaturalOrdering<int>>;
  EigenLdltSolveCase(const RodScene& s, bool full_pattern) : s_(s), full_pattern_(full_pattern) {}
  bool Setup(std::string* error) {
    const Eigen::MatrixXd dense = s_.stiffness.ToDense();
    if (full_pattern_) {
      std::vector<Eigen::Triplet<double>> entries;
      const int nb = s_.stiffness.num_blocks();
      for (int bi = 0; bi < nb; ++bi) {
        for (int bj = std::max(0, bi - 1); bj <= std::min(nb - 1, bi + 1); ++bj) {
          for (int r = 0; r < 6; ++r) {
            for (int c = 0; c < 6; ++c) {
              entries.emplace_back(bi * 6 + r, bj * 6 + c, dense(bi * 6 + r, bj * 6 + c));
            }
          }
        }
      }
      k_.resize(dense.rows(), dense.cols());
      k_.setFromTriplets(entries.begin(), entries.end());
    } else {
      k_ = dense.sparseView();
    }
    ldlt_.compute(k_);
    if (ldlt_.info() != Eigen::Success) {
      *error = "SimplicialLDLT failed to factor";
      return false;
    }
    d_.setZero(dense.rows());
    return true;
  }
  bool Step(size_t) {
    d_ = ldlt_.solve(s_.load_vector);
    benchmark::DoNotOptimize(d_.data());
    return true;
  }
  Eigen::Vector3d CheckTip() {
    Step(0);
    return TipOf(d_);
  }

 private:
  const RodScene& s_;
  bool full_pattern_;
  Eigen::SparseMatrix<double> k_;
  Ldlt ldlt_;
  Eigen::VectorXd d_;
};

/// Pliant's block-tridiagonal factorisation (block LDL^T): factor + solve per call, or
/// (`solve_only`) the solve alone with the factor made in Setup() (the peer of eigen_ldlt_solve).
class BlockCholeskyCase final : public CaseBase {
 public:
  BlockCholeskyCase(const RodScene& s, bool solve_only) : s_(s), solve_only_(solve_only) {}
  bool Setup(std::string* error) {
    chol_.Reserve(s_.stiffness.num_blocks());
    d_.setZero(s_.stiffness.size());
    if (solve_only_ && !chol_.Factor(s_.stiffness)) {
      *error = "block Cholesky failed to factor";
      return false;
    }
    return true;
  }
  bool Step(size_t) {
    const bool ok = solve_only_ || chol_.Factor(s_.stiffness);
    chol_.Solve(s_.load_vector, &d_);
    benchmark::DoNotOptimize(d_.data());
    return ok;
  }
  Eigen::Vector3d CheckTip() {
    Step(0);
    return TipOf(d_);
  }

 private:
  const RodScene& s_;
  bool solve_only_;
  core::BlockCholesky<6> chol_;
  Eigen::VectorXd d_;
};

/// The factor-once tick: LinearRod::Solve with a new handle pose each iteration (rotate loads in,
/// solve with the cached block Cholesky, rotate out), with the given options.
class FactorOnceTickCase final : public CaseBase {
 public:
  FactorOnceTickCase(const RodScene& s, core::LinearSolveOptions options)
      : s_(s), options_(options) {}
  bool Setup(std::string* error) {
    const core::Status st =
        core::LinearRod::Create(s_.model, core::LinearSolverKind::kBlockCholesky, &rod_);
    if (!st.ok()) {
      *error = st.message();
      return false;
    }
    ws_ = rod_.MakeWorkspace();
    out_.Resize(s_.model.num_nodes);
    return true;
  }
  bool Step(size_t i) {
    rod_.Solve(s_.poses[i % s_.poses.size()], s_.nodal_loads, &ws_, &out_, options_);
    benchmark::DoNotOptimize(out_.tip_position_m.data());
    benchmark::DoNotOptimize(out_.residual);
    return true;
  }
  Eigen::Vector3d CheckTip() {
    rod_.Solve(Pose{}, s_.nodal_loads, &ws_, &out_, options_);
    return out_.tip_displacement_m;
  }

 private:
  const RodScene& s_;
  core::LinearSolveOptions options_;
  core::LinearRod rod_;
  core::LinearRodWorkspace ws_;
  core::RodSolution out_;
};

/// One co-rotational Newton iteration (tangent assembly, block LU factor when `refactor`, solve,
/// update) on a cantilever already solved to equilibrium under a large load. The load factor
/// alternates between 1 and 0.98 so that every iteration has a real residual to remove.
class CorotationalIterationCase final : public CaseBase {
 public:
  CorotationalIterationCase(const RodScene& s, bool refactor) : s_(s), refactor_(refactor) {}
  bool Setup(std::string* error) {
    const core::Status st = core::CorotationalRod::Create(s_.model, &rod_);
    if (!st.ok()) {
      *error = st.message();
      return false;
    }
    state_ = rod_.MakeState();
    core::RodSolution out;
    out.Resize(s_.model.num_nodes);
    const core::Status sv = rod_.Solve(s_.loads, core::CorotationalOptions{}, Pose{}, &state_, &out);
    if (!sv.ok()) {
      *error = "co-rotational solve failed: " + sv.message();
      return false;
    }
    tip_rotation_rad_ = out.tip_rotation_angle_rad;
    // One refactoring iteration so that a stale-tangent run starts from a valid factor.
    return rod_.Iterate(s_.loads, 1.0, true, &state_).ok;
  }
  bool Step(size_t i) {
    const core::IterationReport r =
        rod_.Iterate(s_.loads, (i & 1u) ? 0.98 : 1.0, refactor_, &state_);
    benchmark::DoNotOptimize(r);
    return r.ok;
  }
  double tip_rotation_rad() const { return tip_rotation_rad_; }

 private:
  const RodScene& s_;
  bool refactor_;
  core::CorotationalRod rod_;
  core::CorotationalState state_;
  double tip_rotation_rad_ = 0.0;
};

/// Sets up `c`, records its tip against the block Cholesky's `ref` in `checks`, registers it.
template <class C>
void SetUpCheckRegister(const std::string& name, int nodes, std::unique_ptr<C> c,
                        const Eigen::Vector3d& ref, std::vector<CaseInfo>* cases,
                        std::vector<CaseCheck>* checks) {
  std::string error;
  const bool ok = c->Setup(&error);
  if (ok) checks->push_back({name, nodes, (c->CheckTip() - ref).norm() / ref.norm()});
  Register(name, nodes, std::move(c), ok, error, cases);
}

}  // namespace

void RegisterRodCases(const std::vector<int>& nodes, std::vector<CaseInfo>* cases,
                      std::vector<CaseCheck>* checks) {
  for (const int n : nodes) {
    // 1. The scene (1 N at the tip, 0.5 N sideways: small deflection, the linear regime).
    auto scene = std::make_unique<RodScene>();
    std::string error;
    if (!MakeRodScene(n, 1.0, scene.get(), &error)) {
      benchmark::RegisterBenchmark(("scene/" + std::to_string(n)).c_str(),
                                   [error](benchmark::State& st) {
                                     st.SkipWithError(error.c_str());
                                     for (auto _ : st) {
                                     }
                                   });
      continue;
    }
    const RodScene& s = *scene;
    SceneStore().push_back(std::move(scene));

    // 2. The cases, each checked once against the block Cholesky before it is timed.
    auto block = std::make_unique<BlockCholeskyCase>(s, false);
    const bool block_ok = block->Setup(&error);
    const Eigen::Vector3d ref = block->CheckTip();
    SetUpCheckRegister("seed_band_lu", n, std::make_unique<SeedBandLuCase>(s), ref, cases, checks);
    SetUpCheckRegister("seed_dense_lu", n, std::make_unique<SeedDenseLuCase>(s), ref, cases,
                       checks);
    SetUpCheckRegister("eigen_dense_lu", n, std::make_unique<EigenDenseLuCase>(s), ref, cases,
                       checks);
    SetUpCheckRegister("lapack_dgbsv", n, std::make_unique<LapackDgbsvCase>(s), ref, cases, checks);
    SetUpCheckRegister("lapack_dpbsv", n, std::make_unique<LapackDpbsvCase>(s), ref, cases, checks);
    SetUpCheckRegister("eigen_ldlt_solve", n, std::make_unique<EigenLdltSolveCase>(s, true), ref,
                       cases, checks);
    SetUpCheckRegister("eigen_ldlt_solve_pruned", n, std::make_unique<EigenLdltSolveCase>(s, false),
                       ref, cases, checks);
    Register("block_cholesky", n, std::move(block), block_ok, error, cases);
    SetUpCheckRegister("block_cholesky_solve", n, std::make_unique<BlockCholeskyCase>(s, true), ref,
                       cases, checks);
    // Factor-once tick as the issue defines it: rotate the loads in, solve with the cached factor,
    // rotate the deflections out (and the reaction); "checked" adds the backward error of the
    // solve (one block mat-vec), "full" adds the node frames (an exponential map per node) too.
    SetUpCheckRegister(
        "factor_once_tick", n,
        std::make_unique<FactorOnceTickCase>(s, core::LinearSolveOptions{false, false}), ref, cases,
        checks);
    SetUpCheckRegister("factor_once_tick_checked", n,
                       std::make_unique<FactorOnceTickCase>(s, core::LinearSolveOptions{false, true}),
                       ref, cases, checks);
    SetUpCheckRegister("factor_once_tick_full", n,
                       std::make_unique<FactorOnceTickCase>(s, core::LinearSolveOptions{true, true}),
                       ref, cases, checks);
  }

  // 4. One co-rotational Newton iteration at 20 nodes, 10 N at the tip and 5 N sideways (large
  //    deflection), with a fresh tangent factor and with a stale one.
  auto scene = std::make_unique<RodScene>();
  std::string error;
  if (MakeRodScene(kCorotationalNodes, 10.0, scene.get(), &error)) {
    const RodScene& s = *scene;
    SceneStore().push_back(std::move(scene));
    for (const bool refactor : {true, false}) {
      auto c = std::make_unique<CorotationalIterationCase>(s, refactor);
      const bool ok = c->Setup(&error);
      Register(refactor ? "corotational_iteration" : "corotational_iteration_stale",
               kCorotationalNodes, std::move(c), ok, error, cases);
    }
  }
}

}  // namespace pliant::bench
