#pragma once
/// \file canal_tooth.h
/// A single-rooted tooth with a curved root canal, for a flexible NiTi file: an access cavity in
/// the occlusal surface funnels down to the canal orifice, and the canal, a tube tapering from the
/// orifice radius to the apical radius, follows the tooth's centreline (straight, then a circular
/// arc: the root bends distally) to a rounded end at the working length, short of the apex.
///
/// Design note. The mesh is built directly as one closed surface whose inner wall is the access
/// funnel and the canal (RingMeshBuilder: apex -> root -> crown -> occlusal surface -> access ->
/// canal -> canal end), not by MeshDifference of a tube from a solid tooth: the direct build makes
/// the canal radius exact at every ring (the test checks it against the centreline), labels the
/// canal wall by construction, and avoids a corefinement against a 0.15 mm tube whose ~10 k thin
/// triangles are where exact-predicate booleans are slowest and most fragile. The canal is closed
/// at the working length (a closed, outward solid: the file meets dentin there); a real apical
/// foramen would open it.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "pliant/core/status.h"
#include "pliant/core/triangle_mesh.h"

namespace pliant::assets {

/// Region of a triangle of the canal tooth.
enum class ToothRegion : int {
  kOuter = 0,   ///< enamel, cementum and the occlusal surface.
  kAccess = 1,  ///< the access cavity funnel (occlusal opening to orifice).
  kCanal = 2,   ///< the canal wall from the orifice to its end at the working length.
};

/// Shape and resolution of MakeCanalTooth. Defaults: a mandibular premolar, 21 mm long.
struct CanalToothDef {
  /// Radius of the apical arc of the centreline (m), in [3, 20] mm.
  double arc_radius_m = 6e-3;
  /// Angle the arc turns through (rad), in [0, 60] deg; the Schneider angle is about half of it
  /// (18.1 deg for the default 30 deg, with the straight 0.8 mm apical tail).
  double arc_angle_rad = 30.0 * 3.14159265358979323846 / 180.0;
  /// Radius of the access opening at the occlusal reference (m).
  double access_radius_m = 1.0e-3;
  /// Arc length from the occlusal reference to the canal orifice, the funnel's bottom (m).
  double orifice_depth_m = 7.0e-3;
  /// Canal radius at the orifice (m).
  double orifice_radius_m = 0.4e-3;
  /// Canal radius at the apical end, where the rounded end starts (m).
  double apical_radius_m = 0.15e-3;
  /// Distance along the centreline from the canal's end to the anatomic apex (m), > 0.
  double apical_stop_m = 0.5e-3;
  /// Points per ring (around the tooth and around the canal), >= 12.
  int segments = 48;
  /// Largest spacing of rings along the centreline (m), in [0.02, 2] mm.
  double axial_step_m = 0.2e-3;
};

/// Geometric data of the canal for scenarios (all in metres, the tooth frame of tooth_shape.h).
struct CanalToothData {
  /// Centreline from the occlusal reference (centre of the access opening) to the canal end at the
  /// working length, num_points entries (m).
  std::vector<Eigen::Vector3d> centreline_m;
  /// Arc length of each centreline point from the occlusal reference (m), num_points entries.
  std::vector<double> arc_length_m;
  /// Lumen radius at each centreline point (m), num_points entries: the access funnel, then the
  /// tapered canal, then the rounded end (0 at the last point).
  std::vector<double> radius_m;
  /// Working length: arc length from the occlusal reference to the canal end (m).
  double working_length_m = 0.0;
  Eigen::Vector3d occlusal_reference_m = Eigen::Vector3d::Zero();  ///< centre of the access opening.
  Eigen::Vector3d orifice_m = Eigen::Vector3d::Zero();   ///< centre of the canal orifice (m).
  Eigen::Vector3d terminus_m = Eigen::Vector3d::Zero();  ///< canal end at the working length (m).
  Eigen::Vector3d apex_m = Eigen::Vector3d::Zero();      ///< anatomic apex, the outer tip (m).
  Eigen::Vector3d curve_start_m = Eigen::Vector3d::Zero();  ///< where the canal leaves the axis (m).
  double arc_radius_m = 0.0;   ///< radius of the arc (m).
  double arc_angle_rad = 0.0;  ///< angle the arc turns through (rad).
  /// Schneider angle (Schneider 1971, Oral Surg. 32(2)): between the coronal canal axis and the line
  /// from curve_start to the apex (rad).
  double schneider_angle_rad = 0.0;
  double orifice_radius_m = 0.0;  ///< canal radius at the orifice (m).
  double apical_radius_m = 0.0;   ///< canal radius at the start of the rounded end (m).
};

/// The mesh, its per-triangle regions and the data.
struct CanalTooth {
  core::TriangleMesh mesh;   ///< closed, outward (passed MakeTriangleMesh).
  std::vector<int> regions;  ///< ToothRegion of each triangle, num_triangles entries.
  CanalToothData data;       ///< geometry for scenarios.
};

/// Builds the tooth. Fails, naming the field and the rule, for a bad definition (a canal that does
/// not fit inside the root with at least 0.3 mm of dentin is one). Deterministic.
core::Status MakeCanalTooth(const CanalToothDef& def, CanalTooth* out);

}  // namespace pliant::assets
