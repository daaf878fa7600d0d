#pragma once
/// \file mujoco_peer.h
/// MuJoCo as a benchmark peer of the haptic tick (issue 13): the scene's instrument as a chain of
/// capsules with joint springs, clamped by a weld to a mocap handle, driven at 1 ms along the handle
/// poses Pliant's own run of the scene's script produced, inside the scene's tube (canal or vessel)
/// built from capsule staves. Built only where MuJoCo is installed (PLIANT_HAVE_MUJOCO); never
/// linked into the product libraries. PLIANT_MUJOCO_MJCF_DIR=DIR writes each timed model there.
///
/// Design note. The chain puts its joints at the element midpoints (node positions from
/// core::CompileRod at 20 elements): body 0 is the clamp's half element, welded to the handle;
/// body j (1..N-1) runs from the midpoint of element j-1 through node j to the midpoint of
/// element j; body N is the tip's half element. Joint j-1 stands for element j-1's compliance, so
/// its hinge springs are k = E Iy / h, E Iz / h and (only when Pliant's rod has torsion) G J / h
/// about the element's axes: the midpoint rule, a cantilever's tip deflection 1 / (4 N^2) under the
/// beam's (measured -0.05 % at 20 elements; joints at the element ends would be about 3 / (2 N)
/// over). Links carry the real mass (NiTi 6450 kg/m^3, steel 7900 kg/m^3 by the rod's E).
///
/// What MuJoCo 2.2 needed, each found by a failure (docs/PERFORMANCE.md, "MuJoCo peer"):
///  - Added inertia: the hinge springs are explicit in MuJoCo's Euler step, so the real links
///    diverge within 4-6 ticks. The sweep tries factors 1, 10, 100, ... through the link density
///    ("mass": mass and rotational inertia) or through the hinge armature ("armature": (factor - 1)
///    times the link's inertia about the hinge; the rod's translation keeps its real mass, so the
///    handle's accelerations do not load the clamp), each without and with hinge damping b = dt k
///    (implicit in MuJoCo's Euler), and keeps the smallest factor that runs the whole script with no
///    bad number, no rod body faster than 0.5 m/s (the hand moves the handle at a few cm/s) and a
///    clamp force under 1000 N.
///  - A weld at MuJoCo's largest impedance (0.9999; time constant 2 dt, critically damped): at the
///    default impedance the weld itself yields and the cantilever's tip deflection was 18 % over.
///  - Contacts: the scene's N/m and N s/m through MuJoCo's direct solref (its stiffness is per unit
///    of the constraint's approximate mass, the link's 1 / body_invweight0), the elliptic friction
///    cone (the pyramidal one regularises the normal by 2 mu^2, hundreds of times stiffer at the
///    scenes' mu = 0.05-0.08) and a constant impedance 0.99 (at 0.9 the canal's 1400 N/m contacts
///    on the file's real translational mass popped through the staves in one tick).
///  - A floor on the real inertia: MuJoCo rejects a body whose smallest principal inertia is under
///    1e-14 kg m^2, and a 0.3 mm NiTi link's axial inertia is about 6e-15.
/// MuJoCo collides a mesh as its convex hull, so the lumen is rings of 12 capsule staves along the
/// anatomy sidecar's centreline, each ring segment one static body so that MuJoCo's body
/// broadphase prunes them (geoms of the world body are tested against every body). Gravity is off,
/// as in Pliant's quasi-static rod. Rejected alternative: MuJoCo's default mass-normalised contact
/// (solref 0.02 1), whose stiffness in N/m grows with the added inertia, so that the forces would
/// not be comparable.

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

/// Means per mj_step of MuJoCo's own timers (mjcb_time) over a separate run (us).
struct MujocoStepProfile {
  double step_us = 0.0;             ///< the whole mj_step.
  double collision_us = 0.0;        ///< broad and narrow phase (mjTIMER_POS_COLLISION).
  double make_constraint_us = 0.0;  ///< constraint rows and their projection (POS_MAKE + POS_PROJECT).
  double solver_us = 0.0;           ///< the constraint solver (mjTIMER_CONSTRAINT).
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
  int max_constraint_rows = 0;        ///< mjData::maxuse_efc.
  double max_body_speed = 0.0;        ///< fastest rod body over the run (m/s).
  MujocoStepProfile profile;          ///< where the step goes (a separate run with timers on).
  std::int64_t max_stack_bytes = 0;   ///< mjData::maxuse_stack in bytes.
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
  double max_handle_speed = 0.0;     ///< fastest handle motion of the script (m/s).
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

/// Runs the peer on `scenes` at 20 elements. `quick`: the first 1500 ticks of each script (no
/// contact yet in these scripts, so its stability verdicts are not the whole script's), one timing
/// run (else the whole script, 3 runs; about 3 minutes for the three scenes). Allocates.
MujocoPeerReport RunMujocoPeer(const std::vector<MujocoPeerScene>& scenes, bool quick);

/// The report as JSON (an object with "mujoco_version", "runs", "cases").
nlohmann::json MujocoPeerJson(const MujocoPeerReport& report);

/// The report as a table.
void PrintMujocoPeer(const MujocoPeerReport& report, std::ostream& out);

/// `pliant_bench mujoco`: loads the three tube scenes with their demo scripts and prints the report
/// (one JSON object with `json`). Returns the exit code (2 when a scene does not load).
int RunMujocoBench(bool json, bool quick, std::ostream& out);

}  // namespace pliant::bench
