// The solves that run inside the 1 kHz tick allocate nothing: LinearRod::Solve (factor once, new
// pose and loads every call), SeedProcedure::Solve (kept for comparison) and one co-rotational
// Newton iteration. Counted by the global operator new replacement of tests/common.

#include <gtest/gtest.h>

#include <vector>

#include "pliant/core/capsule_mesh_query.h"
#include "pliant/core/corotational_rod.h"
#include "pliant/core/linear_rod.h"
#include "pliant/core/rotation.h"
#include "pliant/core/seed_procedure.h"
#include "pliant/core/triangle_bvh.h"
#include "allocation_count.h"
#include "procedural_meshes.h"

namespace pliant::core {
namespace {

using pliant::test::CountAllocations;

RodModel CurvedRod(int elements) {
  RodDef def;
  def.shape.kind = RestShapeDef::Kind::kArc;
  def.shape.arc_radius_m = 0.02;
  def.shape.arc_angle_rad = 0.8;
  def.section.radius_base_m = 0.0005;
  def.section.radius_tip_m = 0.0002;
  def.material = NiTiMaterial();
  def.elements = elements;
  RodModel model;
  EXPECT_TRUE(CompileRod(def, &model).ok());
  return model;
}

TEST(SolveAllocation, CounterSeesAnAllocation) {
  // The counter itself works: a vector that escapes allocates once.
  static std::vector<double>* volatile sink = nullptr;
  const long n = CountAllocations([] { sink = new std::vector<double>(16, 1.0); });
  delete sink;
  EXPECT_GE(n, 2);
}

TEST(SolveAllocation, LinearTickAllocatesNothing) {
  const RodModel model = CurvedRod(19);
  for (LinearSolverKind kind : {LinearSolverKind::kBlockCholesky, LinearSolverKind::kBandLU}) {
    LinearRod rod;
    ASSERT_TRUE(LinearRod::Create(model, kind, &rod).ok());
    LinearRodWorkspace ws = rod.MakeWorkspace();
    RodSolution out;
    out.Resize(model.num_nodes);
    NodalLoads loads;
    loads.Resize(model.num_nodes);
    Pose pose;
    const long n = CountAllocations([&] {
      for (int tick = 0; tick < 100; ++tick) {
        pose.rotation = ExpSO3(Eigen::Vector3d(0.01 * tick, 0.3, -0.2));
        pose.position_m = Eigen::Vector3d(0.001 * tick, 0.0, 0.0);
        loads.force_n[model.num_nodes - 1] = Eigen::Vector3d(0.0, 0.1, -0.2 - 0.001 * tick);
        rod.Solve(pose, loads, &ws, &out);
      }
    });
    EXPECT_EQ(n, 0) << "solver " << static_cast<int>(kind);
    EXPECT_TRUE(out.tip_position_m.allFinite());
  }
}

TEST(SolveAllocation, SeedProcedureAllocatesNothing) {
  const RodModel model = CurvedRod(9);
  SeedProcedure seed;
  ASSERT_TRUE(seed.Create(model).ok());
  RodSolution out;
  out.Resize(model.num_nodes);
  NodalLoads loads;
  loads.Resize(model.num_nodes);
  loads.force_n[model.num_nodes - 1] = Eigen::Vector3d(0.0, 0.0, -0.3);
  Pose pose;
  pose.rotation = ExpSO3(Eigen::Vector3d(0.0, 1.5707963267948966, 0.0));
  const long n = CountAllocations([&] {
    for (int tick = 0; tick < 20; ++tick) EXPECT_TRUE(seed.Solve(pose, loads, &out));
  });
  EXPECT_EQ(n, 0);
}

TEST(SolveAllocation, CorotationalIterationAllocatesNothing) {
  const RodModel model = CurvedRod(19);
  CorotationalRod rod;
  ASSERT_TRUE(CorotationalRod::Create(model, &rod).ok());
  CorotationalState state = rod.MakeState();
  LoadDef tip;
  tip.kind = LoadDef::Kind::kPoint;
  tip.arc_fraction = 0.9;
  tip.force_n = Eigen::Vector3d(0.0, 0.0, -1.0);
  LoadDef weight;
  weight.kind = LoadDef::Kind::kDistributed;
  weight.force_per_length = Eigen::Vector3d(0.0, 0.0, -0.5);
  const std::vector<LoadDef> loads = {tip, weight};
  const long n = CountAllocations([&] {
    for (int it = 0; it < 10; ++it) {
      const IterationReport rep = rod.Iterate(loads, 0.1 * (it + 1), it % 3 == 0, &state, true);
      EXPECT_TRUE(rep.ok);
    }
  });
  EXPECT_EQ(n, 0);
}

TEST(SolveAllocation, CapsuleMeshQueriesAllocateNothing) {
  const TriangleMesh mesh = test::Icosphere(3, 0.01);
  TriangleBvh bvh;
  bvh.Build(mesh);
  int near[64];
  ContactPoint contact;
  int count = 0;
  long found = 0;
  const long n = CountAllocations([&] {
    for (int k = 0; k < 100; ++k) {
      // A rod element sweeping through the sphere's surface.
      const Eigen::Vector3d a(-0.02 + 0.0004 * k, 0.0, 0.0095), b = a + Eigen::Vector3d(0.004, 0, 0);
      Capsule capsule;
      capsule.a_m = a;
      capsule.b_m = b;
      capsule.radius_a_m = capsule.radius_b_m = 0.0008;
      found += bvh.FindTrianglesNearSegment(a, b, 0.0008, 64, near);
      found += QueryCapsuleMesh(mesh, bvh, capsule, 1, &contact, &count);
    }
  });
  EXPECT_EQ(n, 0);
  EXPECT_GT(found, 0);  // the sweep does touch the sphere
}

}  // namespace
}  // namespace pliant::core
