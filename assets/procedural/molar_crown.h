#pragma once
/// \file molar_crown.h
/// A mandibular molar crown (10 mm mesiodistal x 11 mm buccolingual, 7 mm tall, four rounded cusps
/// around a central fossa) with a Class I occlusal cavity: a rounded rectangle 4 x 3 mm at the
/// floor, 2 mm deep below the central fossa, walls diverging occlusally. For the explorer and
/// the cavity-wall exercises.
///
/// Design note. The crown is a star-shaped ring stack about the z axis (RingMeshBuilder): a flat
/// cervical base, a side surface that bulges to a height of contour, and an occlusal height field
/// (a rounded table plus one Gaussian per cusp). The cavity is cut with core's CGAL boolean
/// (MeshDifference of the intact crown and a cavity tool, a tapered rounded-rectangle prism), the
/// way an anatomy from a scan would be prepared; labels (outer, wall, floor) then come from which
/// tool face a result triangle lies on. The same solid can also be built directly (the ring stack
/// runs down the walls and across the floor, labels by construction): CavityMethod::kDirect needs
/// no CGAL and is the reference the boolean result is tested against. Both meshes are closed and
/// outward; they differ only in tessellation.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "pliant/core/status.h"
#include "pliant/core/triangle_mesh.h"

namespace pliant::assets {

/// Region of a triangle of the prepared crown.
enum class CavityRegion : int {
  kOuter = 0,  ///< enamel outside the cavity (occlusal, side and cervical base).
  kWall = 1,   ///< a cavity wall.
  kFloor = 2,  ///< the cavity floor (pulpal wall).
};

/// How the cavity is cut.
enum class CavityMethod {
  kBoolean,  ///< MeshDifference(intact crown, cavity tool) (core's CGAL corefinement).
  kDirect,   ///< one ring stack running down the walls and across the floor (no boolean).
};

/// Shape and resolution of MakeMolarCrown. Frame: x mesiodistal (mesial +x), y buccolingual
/// (buccal +y), z occlusal; the cervical base is the plane z = 0, the central fossa on the z axis.
struct MolarCrownDef {
  /// Cavity length (mesiodistal, x) at the floor (m), in [1, 6] mm.
  double cavity_length_m = 4e-3;
  /// Cavity width (buccolingual, y) at the floor (m), in [1, 5] mm.
  double cavity_width_m = 3e-3;
  /// Depth of the floor below the central fossa (m), in [0.5, 4] mm.
  double cavity_depth_m = 2e-3;
  /// Occlusal divergence of the walls from the vertical (rad), in [0, 15] deg.
  double wall_taper_rad = 5.0 * 3.14159265358979323846 / 180.0;
  /// Points per ring, >= 16.
  int segments = 96;
  /// Largest spacing of rings across the surfaces (m), in [0.02, 1] mm.
  double step_m = 0.15e-3;
  /// How the cavity is cut.
  CavityMethod method = CavityMethod::kBoolean;
};

/// Geometric data of the cavity for scenarios (m, the crown frame).
struct MolarCrownData {
  /// The cavity margin: where each wall meets the occlusal surface, segments points, counter-
  /// clockwise seen from occlusal.
  std::vector<Eigen::Vector3d> margin_m;
  /// The floor's outline (the wall-floor line angle), segments points, z = floor_z_m.
  std::vector<Eigen::Vector3d> floor_outline_m;
  double fossa_z_m = 0.0;      ///< height of the central fossa (m).
  double floor_z_m = 0.0;      ///< height of the cavity floor (m).
  double floor_depth_m = 0.0;  ///< fossa_z_m - floor_z_m (m).
  double crown_height_m = 0.0;  ///< highest cusp tip above the base (m).
  std::vector<Eigen::Vector3d> cusp_tips_m;  ///< mesiobuccal, distobuccal, distolingual, mesiolingual (m).
  /// Volume the cavity removes from the smooth crown (m^3), by midpoint quadrature of the column
  /// heights (400 x 400 cells in polar coordinates; relative error < 1e-4).
  double cavity_volume_m3 = 0.0;
};

/// The prepared crown, its regions, the intact crown, the tool and the data.
struct MolarCrown {
  core::TriangleMesh mesh;        ///< the crown with its cavity: closed, outward.
  std::vector<int> regions;       ///< CavityRegion of each triangle of `mesh`.
  core::TriangleMesh intact;      ///< the crown before preparation: closed, outward.
  core::TriangleMesh cavity_tool;  ///< the cut (kBoolean; also built for kDirect): closed, outward.
  MolarCrownData data;            ///< geometry for scenarios.
};

/// A point of the crown's side surface (crown frame, m): at polar angle `angle_rad` about the z
/// axis and fraction `s` in [0, 1] of the way from the cervical base (s = 0, z = 0) to the
/// occlusal table's rim. The gingiva collar (molar_gingiva.h) follows it.
Eigen::Vector3d MolarCrownSidePoint(double angle_rad, double s);

/// Builds the crown. Fails, naming the field and the rule, for a bad definition, or with the
/// boolean's message when MeshDifference fails. Deterministic.
core::Status MakeMolarCrown(const MolarCrownDef& def, MolarCrown* out);

}  // namespace pliant::assets
