#pragma once
/// \file sulcus_scene.h
/// A tooth in its gingiva, for periodontal probing: two closed bodies, the tooth (the straight
/// premolar of tooth_shape.h, crown and root) and a gingiva block around its cervical third, with
/// a gap between them, the gingival sulcus, 0.2 mm wide from the gingival margin down to the
/// epithelial attachment, whose depth differs at the six probing sites so probing depths differ.
///
/// Design note. The gingiva is a torus-like ring stack (RingMeshBuilder::CloseCycle): for each
/// section angle t its profile runs from the margin crest down the sulcus wall (the tooth surface
/// offset along its normal by the sulcus width), across a 45-degree floor to the attachment, down
/// the attached wall (offset by a 0.02 mm clearance so the bodies never touch), out along the
/// block's base, up its side and back over the gingival surface to the crest. Offsetting along the
/// surface normal makes the width exact at every ring vertex; the depth varies smoothly with t
/// (a cosine blend between the six sites' depths, flat at each site) and the sites sit on ring
/// angles, so the mesh reproduces their depths exactly. Neighbouring teeth, the papillae's height
/// and bone are not modelled.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <vector>

#include "pliant/core/status.h"
#include "pliant/core/triangle_mesh.h"

namespace pliant::assets {

/// The six probing sites, in the order of every per-site array.
enum class ProbingSite : int {
  kMesioBuccal = 0,
  kBuccal = 1,
  kDistoBuccal = 2,
  kDistoLingual = 3,
  kLingual = 4,
  kMesioLingual = 5,
};
/// Number of probing sites.
inline constexpr int kProbingSites = 6;
/// Short name of a site: "MB", "B", "DB", "DL", "L", "ML".
const char* ProbingSiteName(ProbingSite site);

/// Shape and resolution of MakeSulcusScene. Frame of tooth_shape.h (x mesial, y buccal, z up).
struct SulcusSceneDef {
  /// Width of the sulcus, tooth surface to gingiva along the tooth's normal (m), in [0.05, 1] mm.
  double sulcus_width_m = 0.2e-3;
  /// Arc length from the occlusal reference down to the gingival margin (m); the default is 1 mm
  /// above the cemento-enamel junction. In [4, 9] mm.
  double margin_depth_m = 7.0e-3;
  /// Sulcus depth at each site, margin to attachment along the tooth axis (m), in [0.5, 5] mm,
  /// in ProbingSite order (MB, B, DB, DL, L, ML).
  std::array<double, kProbingSites> sulcus_depth_m = {2.0e-3, 1.5e-3, 3.0e-3, 2.5e-3, 1.5e-3, 2.0e-3};
  /// Clearance between tooth and gingiva below the attachment (m), in (0, sulcus_width_m).
  double attachment_clearance_m = 0.02e-3;
  /// Height of the gingiva block from the margin down to its base (m), > max depth + 1 mm.
  double block_height_m = 6.0e-3;
  /// Points per ring, a multiple of 8 (the sites sit on ring angles), >= 32.
  int segments = 64;
  /// Largest spacing of rings (m), in [0.02, 1] mm.
  double step_m = 0.2e-3;
};

/// One probing site.
struct ProbingSiteData {
  /// Section angle of the site (rad; 0 mesial, pi/2 buccal, counter-clockwise seen from occlusal).
  double section_angle_rad = 0.0;
  /// Entry: the middle of the gap at the gingival margin (m).
  Eigen::Vector3d entry_m = Eigen::Vector3d::Zero();
  /// The middle of the gap at the attachment, where the probe stops (m).
  Eigen::Vector3d bottom_m = Eigen::Vector3d::Zero();
  /// Unit probing direction, entry to bottom (dimensionless).
  Eigen::Vector3d direction = Eigen::Vector3d::Zero();
  /// Sulcus depth along the tooth axis, margin to attachment (m): the probing depth.
  double depth_m = 0.0;
  /// The middle of the gap from entry to bottom, every <= step_m (m).
  std::vector<Eigen::Vector3d> midline_m;
};

/// Geometric data of the scene for scenarios.
struct SulcusSceneData {
  std::array<ProbingSiteData, kProbingSites> sites;  ///< in ProbingSite order.
  double sulcus_width_m = 0.0;          ///< gap width (m).
  double attachment_clearance_m = 0.0;  ///< gap below the attachment (m).
  double margin_depth_m = 0.0;          ///< arc length of the margin from the occlusal reference (m).
};

/// The two bodies and the data.
struct SulcusScene {
  core::TriangleMesh tooth;    ///< closed, outward.
  core::TriangleMesh gingiva;  ///< closed (a ring around the tooth), outward.
  SulcusSceneData data;        ///< geometry for scenarios.
};

/// Builds the scene. Fails, naming the field and the rule, for a bad definition. Deterministic.
core::Status MakeSulcusScene(const SulcusSceneDef& def, SulcusScene* out);

}  // namespace pliant::assets
