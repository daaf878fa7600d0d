// Every procedural mesh goes through core's bake (CGAL) untouched: no repair needed, no
// self-intersection, closed, one component.

#include <gtest/gtest.h>

#include <string>
#include <utility>
#include <vector>

#include "pliant/core/mesh_bake.h"
#include "procedural/canal_tooth.h"
#include "procedural/molar_crown.h"
#include "procedural/sulcus_scene.h"
#include "procedural/vessel_scene.h"

namespace pliant::assets {
namespace {

void ExpectBakesClean(const core::TriangleMesh& mesh, const std::string& name) {
  core::TriangleMesh baked;
  core::BakeReport report;
  const core::Status status = core::BakeMesh(mesh, core::BakeOptions(), &baked, &report);
  ASSERT_TRUE(status.ok()) << name << ": " << status.message();
  EXPECT_EQ(report.self_intersections, 0) << name;
  EXPECT_TRUE(report.closed) << name;
  EXPECT_EQ(report.components, 1) << name;
  EXPECT_EQ(report.triangles, mesh.num_triangles()) << name;
  for (const core::BakeRepair& repair : report.repairs) {
    ADD_FAILURE() << name << ": bake repaired " << repair.kind << " (" << repair.count << "): " << repair.detail;
  }
}

TEST(AnatomyBake, EveryMeshNeedsNoRepairAndHasNoSelfIntersection) {
  for (CavityMethod method : {CavityMethod::kDirect, CavityMethod::kBoolean}) {
    MolarCrownDef def;
    def.method = method;
    MolarCrown molar;
    ASSERT_TRUE(MakeMolarCrown(def, &molar).ok());
    ExpectBakesClean(molar.mesh, method == CavityMethod::kDirect ? "molar (direct)" : "molar (boolean)");
  }
  CanalTooth canal;
  ASSERT_TRUE(MakeCanalTooth(CanalToothDef(), &canal).ok());
  ExpectBakesClean(canal.mesh, "canal tooth");
  SulcusScene sulcus;
  ASSERT_TRUE(MakeSulcusScene(SulcusSceneDef(), &sulcus).ok());
  ExpectBakesClean(sulcus.tooth, "sulcus tooth");
  ExpectBakesClean(sulcus.gingiva, "gingiva");
  VesselScene vessel;
  ASSERT_TRUE(MakeVesselScene(VesselSceneDef(), &vessel).ok());
  ExpectBakesClean(vessel.mesh, "vessel");
}

}  // namespace
}  // namespace pliant::assets
