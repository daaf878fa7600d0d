#pragma once
/// \file molar_gingiva.h
/// A gingival collar around the cervical margin of the procedural molar crown (molar_crown.h): the
/// soft tissue next to the cavity that the cavity-exploration exercise forbids touching.
///
/// Design note. The collar is one closed profile per polar angle about the crown's z axis,
/// stacked around it and closed into a cycle (RingMeshBuilder::CloseCycle), as the sulcus scene's
/// gingiva: a sulcular wall that follows the crown's side surface (MolarCrownSidePoint) at a small
/// radial gap from the crest down to the cervix and straight on below it, a flat base, an outer
/// side and an oral surface sloping from the outer side up to the crest. The gap keeps the two
/// bodies apart (no shared or crossing triangles), so each contact belongs to one object. The
/// rejected alternative, a torus-like tube of constant section, would not follow the crown's
/// superelliptic footprint and its cervical flare, leaving a gap of varying width.

#include <Eigen/Core>
#include <vector>

#include "pliant/core/status.h"
#include "pliant/core/triangle_mesh.h"

namespace pliant::assets {

/// Region of a collar triangle.
enum class GingivaRegion : int {
  kSulcular = 0,  ///< the inner wall facing the crown.
  kOral = 1,      ///< the outer surface: oral slope and outer side.
  kBase = 2,      ///< the flat base.
};

/// Shape and resolution of MakeMolarGingiva (crown frame: cervical base z = 0, z occlusal).
struct MolarGingivaDef {
  /// Radial gap between the crown's side and the sulcular wall (m), in [0.02, 1] mm.
  double gap_m = 0.1e-3;
  /// Height of the gingival crest above the cervical base (m), in [0.2, 2] mm.
  double crest_height_m = 1.0e-3;
  /// Depth of the collar's base below the cervical base (m), in [0.5, 10] mm.
  double depth_m = 3.0e-3;
  /// Radial width of the base from the sulcular wall (m), in [1, 10] mm.
  double width_m = 3.0e-3;
  /// Height of the outer side's top above the cervical base (m), in [-depth_m, crest_height_m).
  double outer_height_m = 0.0;
  /// Profiles around the crown, >= 16.
  int segments = 96;
  /// Largest spacing along a profile (m), in [0.02, 1] mm.
  double step_m = 0.25e-3;
};

/// Geometric data of the collar (m, the crown frame).
struct MolarGingivaData {
  std::vector<Eigen::Vector3d> crest_m;      ///< the crest (sulcular wall's top), segments points.
  std::vector<Eigen::Vector3d> outer_top_m;  ///< top edge of the outer side, segments points.
  double gap_m = 0.0;           ///< radial gap to the crown's side (m).
  double crest_z_m = 0.0;       ///< crest height (m).
  double base_z_m = 0.0;        ///< base height (m), < 0.
  double outer_z_m = 0.0;       ///< height of the outer side's top (m).
};

/// The collar, its regions and data.
struct MolarGingiva {
  core::TriangleMesh mesh;   ///< closed, outward.
  std::vector<int> regions;  ///< GingivaRegion of each triangle.
  MolarGingivaData data;
};

/// Builds the collar. Fails, naming the field and the rule, for a bad definition. Deterministic.
core::Status MakeMolarGingiva(const MolarGingivaDef& def, MolarGingiva* out);

}  // namespace pliant::assets
