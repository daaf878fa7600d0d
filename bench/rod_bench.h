#pragma once
/// \file rod_bench.h
/// `pliant_bench rod`: the seed's Table 3 (Laycock & Day, WSCG 2003) re-measured on this machine, with
/// the solvers Pliant uses and their peers on the same stiffness matrix.
///
/// Design note. Every case of one node count works on one RodScene: a straight stainless-steel
/// cantilever (30 mm, radius 0.5 mm, 12-DOF elements with torsion, so 6 DOF per free node) with a
/// tip force and a lateral point force. The peers (LAPACK, Eigen) receive the stiffness assembled
/// here from the public element API exactly as LinearRod assembles it (handle frame, clamp applied),
/// and a setup check compares every peer's solution with the block Cholesky before anything is
/// timed. Google Benchmark repeats each case; the reporter keeps every repetition and reports the
/// median, because the 2 shared cores of the reference machine are noisy and the mean is not robust.
/// The alternative, one long run per case, lets one noisy neighbour decide the result.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "pliant/core/block_tridiagonal.h"
#include "pliant/core/rod_loads.h"
#include "pliant/core/rod_model.h"
#include "pliant/core/rod_solution.h"

namespace pliant::bench {

/// Node counts of the seed's Table 3 (4..18) and the larger rods Pliant meshes.
inline const std::vector<int> kTableNodes = {4, 6, 8, 10, 12, 14, 16, 18, 50, 100, 200};
/// Node counts of `--quick`: enough for every ratio target.
inline const std::vector<int> kQuickNodes = {4, 10, 18};
/// Node count of the co-rotational iteration case (the target).
inline constexpr int kCorotationalNodes = 20;
/// The servo tick (ns): 1 kHz.
inline constexpr double kTickNs = 1e6;

/// The fixed benchmark rod for one node count, in the handle frame, with 6 DOF per free node.
struct RodScene {
  int nodes = 0;                       ///< elements + 1; node 0 is clamped.
  core::RodModel model;                ///< compiled rod, torsion on.
  std::vector<core::LoadDef> loads;    ///< tip force and lateral point force (handle frame).
  core::NodalLoads nodal_loads;        ///< consistent nodal loads; used as world loads by the ticks.
  core::BlockTridiagonal<6> stiffness; ///< K with the clamp applied ((nodes-1) blocks of 6x6).
  Eigen::Matrix<double, 6, 6> k01;     ///< K(clamp, node 1), for the reaction.
  Eigen::VectorXd load_vector;         ///< f ((nodes-1) * 6), handle frame.
  std::vector<core::Pose> poses;       ///< handle poses cycled by the per-tick cases.
};

/// Builds the scene for `nodes` (>= 2) with `tip_force_n` at the tip and half of it sideways at
/// 60 % of the length. Returns false with a message in `error` if the core rejects it.
bool MakeRodScene(int nodes, double tip_force_n, RodScene* scene, std::string* error);

/// Name and size of one registered case: node count for `rod`, triangle count for `contact`.
struct CaseInfo {
  std::string name;  ///< case name, e.g. "seed_band_lu".
  int nodes = 0;
};

/// Outcome of the setup check of one case: its solution against the block Cholesky's.
struct CaseCheck {
  std::string name;
  int nodes = 0;
  double relative_difference = 0.0;  ///< max |d - d_ref| / max |d_ref|.
};

/// Registers every case for `nodes` with Google Benchmark and appends what it registered to
/// `cases` and the setup checks to `checks`. Scenes live until the program ends.
void RegisterRodCases(const std::vector<int>& nodes, std::vector<CaseInfo>* cases,
                      std::vector<CaseCheck>* checks);

/// Heap allocations so far in this process (malloc, calloc, realloc, memalign families), or -1 when
/// the counter is not built in (sanitizer builds).
long AllocationCount();

/// Name and library path of the LAPACK that dgbsv_ resolved to ("reference", "openblas", "mkl").
void DetectLapack(std::string* vendor, std::string* library);

}  // namespace pliant::bench
