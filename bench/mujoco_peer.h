#pragma once
/// \file mujoco_peer.h
/// MuJoCo as a benchmark peer of the haptic tick (issue 13): the scene's instrument as a chain of
/// capsules with joint springs, clamped by a weld to a mocap handle, driven at 1 ms along the handle
/// poses Pliant's own run of the scene's script produced, inside the scene's tube (canal or vessel)
/// built from capsule staves. Built only where MuJoCo is installed (PLIANT_HAVE_MUJOCO); never
/// linked into the product libraries.
///
/// Design note. The chain puts its joints at the element midpoints (node positions from
/// core::CompileRod at `elements` elements): body 0 is the clamp's half element, welded to the
/// handle; body j (1..N-1) runs from the midpoint of element j-1 through node j to the midpoint of
/// element j; body N is the tip's half element. Joint j-1 stands for element j-1's compliance, so
/// its hinge springs are k = E Iy / h, E Iz / h and (only when Pliant's rod has torsion) G J / h
/// about the element's axes (the midpoint rule: a cantilever's tip deflection within
/// 1 / (4 N^2) of the beam's, where joints at the element ends are off by about 3 / (2 N)). Links
/// carry the real mass (NiTi 6450 kg/m^3, steel 7900 kg/m^3 by the rod's E) times an inertia scale;
/// the stability sweep tries 1, 10, 100, ... and keeps the smallest that runs the whole script
/// without a bad number or a body faster than 50 m/s. MuJoCo collides a mesh as its convex hull, so
/// the lumen is rings of capsule staves along the anatomy sidecar's centreline (one static body per
/// ring segment so that MuJoCo's body broadphase prunes them). Contact stiffness and damping are the
/// scene's N/m and N s/m converted through MuJoCo's direct solref (stiffness per unit effective mass,
/// the link's 1 / body_invweight0) at a constant impedance; the clamp is a weld with MuJoCo's
/// stiffest safe reference (time constant 2 dt, critically damped). Gravity is off, as in Pliant's
/// quasi-static rod. Rejected alternative: MuJoCo's default mass-normalised contact (solref 0.02 1),
/// whose stiffness in N/m grows with the added inertia, so that the forces would not be comparable.

#include <cstdint>
#include <iosfwd>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pliant/haptics/scene.h"
#include "pliant/haptics/stylus_script.h"

namespace pliant::bench {

/// A tube scene the peer runs (not owned; must outlive the call).
struct MujocoPeerScene {
  std::string name;
  const haptics::LoadedScene* loaded = nullptr;
  const haptics::StylusScript* script = nullptr;
};

/// True for the scenes the peer models (a rod in a tube): canal_niti, vessel_probe, vessel_navigation.
bool IsMujocoPeerScene(const std::string& name);

/// One try of the stability sweep.
struct MujocoStabilityTry {
  double inertia_scale = 1.0;
  bool stable = false;
  std::int64_t ticks = 0;        ///< ticks run (to the end, or to the divergence).
  std::string reason;            ///< why it was unstable ("" when stable).
};

/// Step-to-step jumps and peak of a force over a run (N).
struct ForceJumps {
  double peak_n = 0.0;      ///< max |F|.
  double jump_p99_n = 0.0;  ///< p99 of |F_k - F_{k-1}|.
  double jump_max_n = 0.0;  ///< max of |F_k - F_{k-1}|.
};

/// One MuJoCo configuration (joint damping) on one scene: the sweep and, at the smallest stable
/// inertia scale, the cost per mj_step and the clamp force.
struct MujocoPeerVariant {
  std::string name;                   ///< scaling, "+damp" with joint damping.
  /// How inertia is added: "mass" (link density times the factor: mass and rotational inertia) or
  /// "armature" (each hinge's armature = (factor - 1) x the link's inertia about it).
  std::string scaling;
  double joint_damping_s = 0.0;       ///< hinge damping b = joint_damping_s * k (s); 0 or dt.
  std::vector<MujocoStabilityTry> tries;
  bool stable = false;                ///< some tried factor was stable.
  double inertia_scale = 0.0;         ///< the smallest stable added-inertia factor (0: none).
  std::int64_t p50_ns = 0, p99_ns = 0, max_ns = 0;  ///< wall time per mj_step (median of runs).
  ForceJumps weld;                    ///< the weld's (clamp) force on the handle, raw.
  ForceJumps weld_filtered;           ///< the same through the scene's force filter (as Pliant's).
  double max_diff_from_pliant_n = 0.0;  ///< max |F_mujoco,filtered - F_pliant| over the run.
  double solver_iterations_mean = 0.0;  ///< mean mjData::solver_iter.
  int solver_iterations_max = 0;
  std::int64_t contact_ticks = 0;     ///< ticks with at least one contact.
  int max_contacts = 0;
  std::vector<std::string> warnings;  ///< MuJoCo warnings raised (capacity, bad numbers).
};

/// One scene: Pliant's tick and the MuJoCo variants, same poses, same process.
struct MujocoPeerCase {
  std::string scene;
  int elements = 0;                  ///< rod elements (both).
  int bodies = 0, dofs = 0, stave_geoms = 0;  ///< the MuJoCo model's size.
  int inertia_floored = 0;           ///< rod bodies at MuJoCo's inertia floor with the real inertia.
  double contact_stiffness_n_per_m = 0.0, contact_damping_n_s_per_m = 0.0, friction = 0.0;
  std::int64_t ticks = 0;
  std::int64_t pliant_p50_ns = 0, pliant_p99_ns = 0, pliant_max_ns = 0;  ///< Pliant's full tick.
  ForceJumps pliant_force;           ///< Pliant's handle force (after its filter).
  std::int64_t pliant_contact_ticks = 0;
  std::vector<MujocoPeerVariant> variants;
  std::string error;
};

/// What a peer run measured.
struct MujocoPeerReport {
  std::string mujoco_version;  ///< e.g. "2.2.2".
  int runs = 0;                ///< timing runs per case (medians of them).
  std::vector<MujocoPeerCase> cases;
};

/// Runs the peer on `scenes` at 20 elements. `quick`: the first 1500 ticks of each script, one
/// timing run (else the whole script, 3 runs). Allocates; takes seconds to minutes.
MujocoPeerReport RunMujocoPeer(const std::vector<MujocoPeerScene>& scenes, bool quick);

/// The report as JSON (an object with "mujoco_version", "runs", "cases").
nlohmann::json MujocoPeerJson(const MujocoPeerReport& report);

/// The report as a table.
void PrintMujocoPeer(const MujocoPeerReport& report, std::ostream& out);

/// `pliant_bench mujoco`: loads the three tube scenes with their demo scripts and prints the report
/// (one JSON object with `json`). Returns the exit code (2 when a scene does not load).
int RunMujocoBench(bool json, bool quick, std::ostream& out);

}  // namespace pliant::bench
