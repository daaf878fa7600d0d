#pragma once
/// \file vessel_scene.h
/// A curved blood vessel for a surgical probe or guidewire: a thick-walled tube (inner radius
/// 2.5 mm, wall 1 mm) along a planar centreline (straight entry, circular bend, straight exit),
/// with the lumen open at both ends and a target point on the centreline.
///
/// Design note. The vessel is one closed surface of genus 1 (RingMeshBuilder::CloseCycle): outer
/// wall from entry to exit, the exit's annulus, the lumen wall back to the entry, the entry's
/// annulus. So the solid is closed and outward (two-sided contact, positive volume) while the
/// lumen is open for the instrument; no open surface or one-sided contact is needed. Rings are
/// normal to the centreline and the bend's rings are rotations of each other, so the mesh's volume
/// has a closed form (see the test). A soft-tissue block with a channel was the alternative; a
/// vessel exercises curvature, which is what a guidewire is for.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "pliant/core/status.h"
#include "pliant/core/triangle_mesh.h"

namespace pliant::assets {

/// Region of a triangle of the vessel.
enum class VesselRegion : int {
  kOuterWall = 0,  ///< the adventitial (outer) surface.
  kLumen = 1,      ///< the lumen (inner) wall: what the instrument touches.
  kEnd = 2,        ///< the annular cut faces at the entry and the exit.
};

/// Shape and resolution of MakeVesselScene. The centreline starts at the origin along +x, bends
/// towards +y in the plane z = 0.
struct VesselSceneDef {
  double inner_radius_m = 2.5e-3;     ///< lumen radius (m), in [0.5, 10] mm.
  double wall_thickness_m = 1.0e-3;   ///< wall thickness (m), in [0.1, 5] mm.
  double entry_length_m = 20e-3;      ///< straight entry segment (m), >= 0.
  double bend_radius_m = 25e-3;       ///< centreline radius of the bend (m), > 2 x outer radius.
  double bend_angle_rad = 3.14159265358979323846 / 2;  ///< bend angle (rad), in [0, pi].
  double exit_length_m = 15e-3;       ///< straight exit segment (m), >= 0.
  /// Arc length of the target point from the entry (m), in (0, total length).
  double target_arc_length_m = 45e-3;
  int segments = 48;                  ///< points per ring, >= 8.
  double step_m = 1e-3;               ///< largest ring spacing along the centreline (m), in [0.05, 5] mm.
};

/// Geometric data of the vessel for scenarios (m).
struct VesselSceneData {
  std::vector<Eigen::Vector3d> centreline_m;  ///< ring centres from entry to exit (m).
  std::vector<double> arc_length_m;           ///< arc length of each centreline point (m).
  double inner_radius_m = 0.0;  ///< lumen radius (m).
  double outer_radius_m = 0.0;  ///< outer radius (m).
  double length_m = 0.0;        ///< centreline length (m).
  Eigen::Vector3d entry_m = Eigen::Vector3d::Zero();          ///< centre of the entry (m).
  Eigen::Vector3d entry_direction = Eigen::Vector3d::UnitX();  ///< unit tangent into the lumen.
  Eigen::Vector3d target_m = Eigen::Vector3d::Zero();         ///< target on the centreline (m).
  double target_arc_length_m = 0.0;  ///< its arc length (m).
  double bend_radius_m = 0.0;        ///< bend radius (m).
  double bend_angle_rad = 0.0;       ///< bend angle (rad).
};

/// The vessel mesh, regions and data.
struct VesselScene {
  core::TriangleMesh mesh;   ///< closed (genus 1), outward.
  std::vector<int> regions;  ///< VesselRegion of each triangle.
  VesselSceneData data;      ///< geometry for scenarios.
};

/// Builds the vessel. Fails, naming the field and the rule, for a bad definition. Deterministic.
core::Status MakeVesselScene(const VesselSceneDef& def, VesselScene* out);

}  // namespace pliant::assets
