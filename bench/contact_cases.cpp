/// The cases of `pliant_bench contact` (see contact_bench.h).

#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <memory>

#include "bench_case.h"
#include "cgal_peer.h"
#include "contact_bench.h"
#include "fcl_peer.h"
#include "pliant/core/capsule_mesh_query.h"
#include "pliant/core/linear_rod.h"
#include "pliant/core/rod_contact_step.h"

namespace pliant::bench {
namespace {

constexpr int kQueries = 64;
constexpr double kAxisOffsetM = 0.2e-3;    // axis above the surface (m)
constexpr double kSegmentLengthM = 1e-3;   // one element of a 20 mm, 20-element rod (m)
constexpr double kContactRadiusM = 0.25e-3;  // Pliant's capsule: 0.05 mm deep
constexpr double kFclRadiusM = 0.15e-3;      // FCL's capsule: 0.05 mm gap (see contact_bench.h)

/// Point of the bumpy torus at (u, v): tube radius r + a sin(7u) sin(5v) around a ring of R.
Eigen::Vector3d TorusPoint(double u, double v) {
  const double big_r = 10e-3, r = 4e-3, bump = 0.2e-3;
  const double rho = r + bump * std::sin(7.0 * u) * std::sin(5.0 * v);
  return {(big_r + rho * std::cos(v)) * std::cos(u), (big_r + rho * std::cos(v)) * std::sin(u),
          rho * std::sin(v)};
}

/// Outward unit normal and unit u-tangent at (u, v), by central differences (h = 1e-6 rad).
void TorusFrame(double u, double v, Eigen::Vector3d* normal, Eigen::Vector3d* tangent) {
  const double h = 1e-6;
  const Eigen::Vector3d du = (TorusPoint(u + h, v) - TorusPoint(u - h, v)) / (2 * h);
  const Eigen::Vector3d dv = (TorusPoint(u, v + h) - TorusPoint(u, v - h)) / (2 * h);
  Eigen::Vector3d n = du.cross(dv).normalized();
  // Outward: away from the ring's centre line.
  const Eigen::Vector3d ring = 10e-3 * Eigen::Vector3d(std::cos(u), std::sin(u), 0.0);
  if (n.dot(TorusPoint(u, v) - ring) < 0.0) n = -n;
  *normal = n;
  *tangent = du.normalized();
}

}  // namespace

bool MakeContactScene(int triangles, ContactScene* scene, std::string* error,
                      int leaf_triangles) {
  // 1. Grid size: n (around the ring) x m (around the tube), 2 n m triangles.
  int n = 0, m = 0;
  if (triangles == 10000) {
    n = 100, m = 50;
  } else if (triangles == 100000) {
    n = 250, m = 200;
  } else if (triangles == 1000000) {
    n = 1000, m = 500;
  } else {
    *error = "contact scene: unsupported triangle count " + std::to_string(triangles);
    return false;
  }
  const double two_pi = 2.0 * M_PI;
  std::vector<Eigen::Vector3d> vertices;
  vertices.reserve(static_cast<size_t>(n) * m);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < m; ++j) vertices.push_back(TorusPoint(two_pi * i / n, two_pi * j / m));
  }
  // 2. Two triangles per quad, wound so that their normals point outward.
  Eigen::Vector3d n0, t0;
  TorusFrame(0.0, 0.0, &n0, &t0);
  const Eigen::Vector3d e1 = vertices[static_cast<size_t>(m)] - vertices[0];  // (1,0) - (0,0)
  const Eigen::Vector3d e2 = vertices[1] - vertices[0];                       // (0,1) - (0,0)
  const bool flip = e1.cross(e2).dot(n0) < 0.0;
  std::vector<Eigen::Vector3i> tris;
  tris.reserve(static_cast<size_t>(triangles));
  auto id = [&](int i, int j) { return ((i + n) % n) * m + ((j + m) % m); };
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < m; ++j) {
      const int a = id(i, j), b = id(i + 1, j), c = id(i + 1, j + 1), d = id(i, j + 1);
      if (!flip) {
        tris.emplace_back(a, b, c);
        tris.emplace_back(a, c, d);
      } else {
        tris.emplace_back(a, c, b);
        tris.emplace_back(a, d, c);
      }
    }
  }
  scene->triangles = triangles;
  core::TriangleMesh mesh;
  core::Status st = core::MakeTriangleMesh(std::move(vertices), std::move(tris), &mesh);
  if (st.ok()) st = core::MakeCollisionBody(std::move(mesh), true, &scene->body);
  if (!st.ok()) {
    *error = st.message();
    return false;
  }
  if (leaf_triangles != core::TriangleBvh::kDefaultLeafTriangles) {
    scene->body.bvh.Build(scene->body.mesh, leaf_triangles);
  }
  // 3. Queries: 64 element-sized segments along the surface, spread by the golden ratio.
  const double golden = 0.5 * (std::sqrt(5.0) - 1.0);
  std::vector<Eigen::Vector3d> parallel_a, parallel_b;
  for (int k = 0; k < kQueries; ++k) {
    const double u = two_pi * std::fmod(0.37 + k * golden, 1.0);
    const double v = two_pi * std::fmod(0.11 + k * golden * golden, 1.0);
    Eigen::Vector3d normal, tangent;
    TorusFrame(u, v, &normal, &tangent);
    const Eigen::Vector3d foot = TorusPoint(u, v) + kAxisOffsetM * normal;
    // Tilted set (k < 64): the element's end 0.2 mm off the surface, the axis rising at 30 degrees
    // (an explorer touching with its tip). Parallel set (k >= 64): the element lying along the
    // surface, the worst case of any exact closest-point search (every triangle under it nearly
    // ties).
    const Eigen::Vector3d rise = std::cos(M_PI / 6) * tangent + std::sin(M_PI / 6) * normal;
    scene->segment_a_m.push_back(foot);
    scene->segment_b_m.push_back(foot + kSegmentLengthM * rise);
    scene->surface_normal.push_back(normal);
    parallel_a.push_back(foot - 0.5 * kSegmentLengthM * tangent);
    parallel_b.push_back(foot + 0.5 * kSegmentLengthM * tangent);
  }
  scene->segment_a_m.insert(scene->segment_a_m.end(), parallel_a.begin(), parallel_a.end());
  scene->segment_b_m.insert(scene->segment_b_m.end(), parallel_b.begin(), parallel_b.end());
  return true;
}

namespace {

std::vector<std::unique_ptr<ContactScene>>& ContactSceneStore() {
  static std::vector<std::unique_ptr<ContactScene>> store;
  return store;
}

/// Pliant: one element capsule against the mesh through the BVH (what the tick runs per element).
class CapsuleQueryCase : public CaseBase {
 public:
  CapsuleQueryCase(const ContactScene& s, size_t offset) : s_(s), offset_(offset) {}
  bool Step(size_t i) {
    const size_t k = offset_ + i % kQueries;
    core::Capsule capsule;
    capsule.a_m = s_.segment_a_m[k];
    capsule.b_m = s_.segment_b_m[k];
    capsule.radius_a_m = capsule.radius_b_m = kContactRadiusM;
    int count = 0;
    const int found = core::QueryCapsuleMesh(s_.body.mesh, s_.body.bvh, capsule, 4, contacts_, &count);
    benchmark::DoNotOptimize(contacts_);
    return found >= 0;
  }

 private:
  const ContactScene& s_;
  size_t offset_;
  core::ContactPoint contacts_[4];
};

/// Pliant: unbounded segment-mesh distance (the like-for-like peer of CGAL's segment query).
class SegmentDistanceCase : public CaseBase {
 public:
  SegmentDistanceCase(const ContactScene& s, size_t offset) : s_(s), offset_(offset) {}
  bool Step(size_t i) {
    const size_t k = offset_ + i % kQueries;
    int triangle = -1;
    core::SegmentTriangleClosest closest;
    const bool ok = s_.body.bvh.FindClosestTriangle(s_.body.mesh, s_.segment_a_m[k], s_.segment_b_m[k],
                                               std::numeric_limits<double>::infinity(), &triangle,
                                               &closest);
    benchmark::DoNotOptimize(closest);
    return ok;
  }
  double Distance(size_t k) const {
    int triangle = -1;
    core::SegmentTriangleClosest closest;
    s_.body.bvh.FindClosestTriangle(s_.body.mesh, s_.segment_a_m[k], s_.segment_b_m[k],
                               std::numeric_limits<double>::infinity(), &triangle, &closest);
    return closest.distance_m;
  }
  double PointDistance(size_t k) const {
    const Eigen::Vector3d mid = 0.5 * (s_.segment_a_m[k] + s_.segment_b_m[k]);
    int triangle = -1;
    core::SegmentTriangleClosest closest;
    s_.body.bvh.FindClosestTriangle(s_.body.mesh, mid, mid, std::numeric_limits<double>::infinity(),
                               &triangle, &closest);
    return closest.distance_m;
  }

 private:
  const ContactScene& s_;
  size_t offset_;
};

/// CGAL AABB tree: segment distance (traversal with CGAL primitives) or native point distance.
class CgalCase : public CaseBase {
 public:
  CgalCase(const ContactScene& s, bool point, size_t offset)
      : s_(s), point_(point), offset_(offset) {
    peer_.Build(s.body.mesh);
  }
  bool Step(size_t i) {
    const double d2 = Distance2(offset_ + i % kQueries);
    benchmark::DoNotOptimize(d2);
    return std::isfinite(d2);
  }
  double Distance2(size_t k) const {
    if (point_) return peer_.PointSquaredDistance(0.5 * (s_.segment_a_m[k] + s_.segment_b_m[k]));
    return peer_.SegmentSquaredDistance(s_.segment_a_m[k], s_.segment_b_m[k]);
  }

 private:
  const ContactScene& s_;
  bool point_;
  size_t offset_;
  CgalPeer peer_;
};

/// FCL: capsule-mesh distance with an OBBRSS hierarchy.
class FclCase : public CaseBase {
 public:
  FclCase(const ContactScene& s, size_t offset) : s_(s), offset_(offset) {
    peer_.Build(s.body.mesh);
  }
  bool Step(size_t i) {
    const double d = Distance(offset_ + i % kQueries);
    benchmark::DoNotOptimize(d);
    return std::isfinite(d);
  }
  double Distance(size_t k) {
    return peer_.CapsuleDistance(s_.segment_a_m[k], s_.segment_b_m[k], kFclRadiusM);
  }

 private:
  const ContactScene& s_;
  size_t offset_;
  FclPeer peer_;
};

/// The whole rod's tick: a 20-element explorer (20 mm, r = 0.25 mm, stainless) held at 60 degrees
/// to the surface, its tip pressed 0.1 mm into the torus's outer equator and slid to and fro along
/// the ring (0.5 mm amplitude, 256-tick period: up to 12 mm/s). Each Step is predict (a rod solve),
/// collide (20 capsules), solve (PGS + a rod solve) and filter, as in the haptic loop.
class RodContactTickCase : public CaseBase {
 public:
  bool Setup(const ContactScene& s, std::string* error) {
    core::RodDef def;
    def.shape.kind = core::RestShapeDef::Kind::kStraight;
    def.shape.length_m = 20e-3;
    def.section.radius_base_m = def.section.radius_tip_m = kContactRadiusM;
    def.material = core::StainlessSteelMaterial();
    def.elements = 20;
    def.torsion = core::TorsionMode::kOn;
    core::Status st = core::CompileRod(def, &model_);
    if (st.ok()) st = core::LinearRod::Create(model_, core::LinearSolverKind::kBlockCholesky, &rod_);
    core::CollisionObject object;
    object.body = &s.body;
    object.material.stiffness_n_per_m = 1000.0;
    object.material.damping_n_s_per_m = 0.2;
    object.material.mu_static = 0.3;
    object.material.mu_dynamic = 0.2;
    if (st.ok()) st = core::RodContactStep::Create(rod_, {object}, core::RodContactStepDef{}, &step_);
    if (!st.ok()) {
      *error = st.message();
      return false;
    }
    out_ = step_.MakeOutput();
    loads_.Resize(model_.num_nodes);
    loads_.SetZero();
    // The trajectory: tip targets on the outer equator (u around 0, v = 0), pressed 0.1 mm.
    for (int k = 0; k < 256; ++k) {
      const double y = 0.5e-3 * std::sin(2.0 * M_PI * k / 256.0);
      const double u = y / 14e-3;
      Eigen::Vector3d normal, tangent;
      TorusFrame(u, 0.0, &normal, &tangent);
      const Eigen::Vector3d tip = TorusPoint(u, 0.0) + (kContactRadiusM - 0.1e-3) * normal;
      // Rod axis from the handle to the tip: 60 degrees from the normal, in the normal-z plane.
      const Eigen::Vector3d axis =
          (-0.5 * normal - std::sqrt(0.75) * Eigen::Vector3d::UnitZ()).normalized();
      core::Pose pose;
      pose.rotation =
          Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitX(), axis).toRotationMatrix();
      pose.position_m = tip - 20e-3 * axis;
      poses_.push_back(pose);
    }
    // Warm up one period so the timed ticks are in steady contact.
    for (size_t i = 0; i < poses_.size(); ++i) Step(i);
    contacts_ = static_cast<int>(out_.contacts.size());
    return out_.solve.handle_force_n.norm() > 0.0;
  }
  bool Step(size_t i) {
    step_.Step(poses_[i % poses_.size()], loads_, 1e-3, &out_);
    benchmark::DoNotOptimize(out_.handle_force_n);
    return out_.solve.flags == 0 || out_.solve.flags == core::kContactFlagNotConverged;
  }
  int contacts() const { return contacts_; }

 private:
  core::RodModel model_;
  core::LinearRod rod_;
  core::RodContactStep step_;
  core::RodContactStepOutput out_;
  core::NodalLoads loads_;
  std::vector<core::Pose> poses_;
  int contacts_ = 0;
};

}  // namespace

void RegisterContactCases(const std::vector<int>& triangles, std::vector<CaseInfo>* cases,
                          std::vector<DistanceCheck>* checks) {
  for (const int t : triangles) {
    // 1. The scene.
    auto scene = std::make_unique<ContactScene>();
    std::string error;
    if (!MakeContactScene(t, scene.get(), &error)) {
      RegisterError("scene", t, error, cases);
      continue;
    }
    const ContactScene& s = *scene;
    ContactSceneStore().push_back(std::move(scene));

    // 2. Pliant's cases, then the peers with their setup checks against Pliant's distances.
    auto tick = std::make_unique<RodContactTickCase>();
    const bool tick_ok = tick->Setup(s, &error);
    Register("rod_contact_tick", t, std::move(tick), tick_ok,
             tick_ok ? "" : (error.empty() ? "the rod never touched the mesh" : error), cases);
    for (const size_t offset : {size_t{0}, size_t{kQueries}}) {
      const std::string suffix = offset == 0 ? "" : "_parallel";
      Register("capsule_query" + suffix, t, std::make_unique<CapsuleQueryCase>(s, offset), true, "",
               cases);
      auto ours = std::make_unique<SegmentDistanceCase>(s, offset);
      auto cgal_segment = std::make_unique<CgalCase>(s, false, offset);
      auto cgal_point = std::make_unique<CgalCase>(s, true, offset);
      auto fcl = std::make_unique<FclCase>(s, offset);
      DistanceCheck seg{"cgal_segment_distance" + suffix, t, 0.0},
          pt{"cgal_point_distance" + suffix, t, 0.0}, fc{"fcl_capsule_distance" + suffix, t, 0.0};
      for (size_t k = offset; k < offset + kQueries; ++k) {
        const double d = ours->Distance(k);
        seg.max_abs_difference_m = std::max(seg.max_abs_difference_m,
                                            std::abs(std::sqrt(cgal_segment->Distance2(k)) - d));
        pt.max_abs_difference_m =
            std::max(pt.max_abs_difference_m,
                     std::abs(std::sqrt(cgal_point->Distance2(k)) - ours->PointDistance(k)));
        fc.max_abs_difference_m =
            std::max(fc.max_abs_difference_m, std::abs(fcl->Distance(k) + kFclRadiusM - d));
      }
      checks->push_back(seg);
      checks->push_back(pt);
      checks->push_back(fc);
      Register("segment_distance" + suffix, t, std::move(ours), true, "", cases);
      Register("cgal_segment_distance" + suffix, t, std::move(cgal_segment), true, "", cases);
      Register("cgal_point_distance" + suffix, t, std::move(cgal_point), true, "", cases);
      Register("fcl_capsule_distance" + suffix, t, std::move(fcl), true, "", cases);
    }
    // 3. The BVH leaf-size trade at 100k triangles: the tick and the element query per leaf size.
    if (t != 100000) continue;
    for (const int leaf : kLeafSizes) {
      auto leaf_scene = std::make_unique<ContactScene>();
      if (!MakeContactScene(t, leaf_scene.get(), &error, leaf)) continue;
      const ContactScene& ls = *leaf_scene;
      ContactSceneStore().push_back(std::move(leaf_scene));
      const std::string suffix = "_leaf" + std::to_string(leaf);
      auto leaf_tick = std::make_unique<RodContactTickCase>();
      const bool ok = leaf_tick->Setup(ls, &error);
      Register("rod_contact_tick" + suffix, t, std::move(leaf_tick), ok, error, cases);
      Register("capsule_query" + suffix, t, std::make_unique<CapsuleQueryCase>(ls, 0), true, "",
               cases);
    }
  }
}

}  // namespace pliant::bench
