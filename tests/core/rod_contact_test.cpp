// Contact solve of the linear rod against closed forms: a cantilever tip pressed into a rigid plane
// (series springs) over contact/rod stiffness ratios 1e-3..1e6, the staggered scheme's error growing
// by exactly -K/k_rod per tick, Coulomb stick-slip at the tip, two contacts against the cantilever's
// compliance with one lifting off, consistency of the contact Jacobian with the consistent point
// load, the damper, zero allocations, bit-identical repeats and rejected bad input.
//
// The contacts come from an analytic plane "collider" written here: the tests must not depend on
// the mesh collider (rod_collision.h). A contact at a node (t = 0 or 1) reads the predicted node
// position, so the penetration is exact on the predicted shape, as the real collider's would be.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

#include "allocation_count.h"
#include "pliant/core/linear_rod.h"
#include "pliant/core/rod_contact.h"
#include "pliant/core/rotation.h"
#include "test_tolerance.h"

namespace pliant::core {
namespace {

using test::RelNear;

constexpr double kPi = 3.14159265358979323846;

// Forces are linear in the data and the solve is backward stable: the contact solve adds a 3 x 3
// solve per contact on top of the rod's, so results carry about cond(K) eps (1e-12 at 10 elements)
// plus the PGS stopping error tol rho / (1 - rho) <= 1e-11 (tol 1e-13, rho <= 0.9). 1e-9 is the
// issue's bound and leaves two orders of margin.
constexpr double kForceTol = 1e-9;

// A straight stainless cantilever along the handle's x: L = 30 mm, r = 0.5 mm (a dental explorer).
struct Cantilever {
  double length = 0.03;
  double radius = 0.0005;
  int elements = 10;
  TorsionMode torsion = TorsionMode::kAuto;  // auto: 10-DOF element (5 DOF per node)
  RodModel model;
  LinearRod rod;

  double EI() const { return model.youngs_modulus_pa * model.element_section[0].iy_m4; }
  // Tip stiffness of the Euler-Bernoulli cantilever, 3 EI / L^3 (the FEM's is exact: nodal values
  // of the cubic element are exact for nodal loads, Tong 1969).
  double TipStiffness() const { return 3.0 * EI() / std::pow(length, 3); }
  // Deflection at a due to a unit load at b (Maxwell), a, b arc lengths from the clamp.
  double Influence(double a, double b) const {
    const double lo = std::min(a, b), hi = std::max(a, b);
    return lo * lo * (3.0 * hi - lo) / (6.0 * EI());
  }

  void Build() {
    RodDef def;
    def.shape.length_m = length;
    def.section.radius_base_m = def.section.radius_tip_m = radius;
    def.material = StainlessSteelMaterial();
    def.elements = elements;
    def.torsion = torsion;
    ASSERT_TRUE(CompileRod(def, &model).ok());
    ASSERT_TRUE(LinearRod::Create(model, LinearSolverKind::kBlockCholesky, &rod).ok());
  }
};

// A rigid plane: points x with (x - origin) . normal < 0 are inside.
struct Plane {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  int object = 0;
};

// Contact of node `node` (> 0) of the predicted shape against `plane`, reported as element node-1
// at t = 1, with a fixed key (the contact persists) and radius 0 (contact on the axis).
RodContact NodeContact(const RodSolution& predicted, const RodModel& m, int node,
                       const Plane& plane, std::uint64_t key) {
  RodContact c;
  c.object = plane.object;
  c.element = node - 1;
  c.segment_t = 1.0;
  c.arc_length_m = m.node_arc_length_m[node];
  c.point_on_rod_m = predicted.node_position_m[node];
  c.normal = plane.normal;
  c.penetration_depth_m = -(c.point_on_rod_m - plane.origin).dot(plane.normal);
  c.point_on_mesh_m = c.point_on_rod_m + c.penetration_depth_m * plane.normal;
  c.key = key;
  return c;
}

ContactMaterial Material(double k, double b = 0.0, double mu_s = 0.0, double mu_d = 0.0) {
  ContactMaterial m;
  m.stiffness_n_per_m = k;
  m.damping_n_s_per_m = b;
  m.mu_static = mu_s;
  m.mu_dynamic = mu_d;
  return m;
}

// Runs the tick the way the servo thread will: predict, collide (here: planes), solve.
struct Harness {
  const Cantilever* c = nullptr;
  RodContactModel model;
  RodContactState state;
  RodContactResult result;
  RodSolution predicted;
  NodalLoads external;
  std::vector<RodContact> contacts;
  std::vector<ContactMaterial> materials;
  double dt = 1e-3;

  void Init(const Cantilever& cant, const RodContactOptions& options) {
    c = &cant;
    ASSERT_TRUE(RodContactModel::Create(cant.rod, options, &model).ok());
    state = model.MakeState();
    result = model.MakeResult();
    predicted.Resize(cant.model.num_nodes);
    external.Resize(cant.model.num_nodes);
    contacts.reserve(options.max_contacts);
  }
  // One tick with node contacts against planes[i] at nodes[i].
  void Tick(const Pose& pose, const std::vector<int>& nodes, const std::vector<Plane>& planes) {
    ASSERT_TRUE(model.Predict(pose, external, &state, &predicted));
    contacts.clear();
    for (size_t i = 0; i < nodes.size(); ++i) {
      contacts.push_back(NodeContact(predicted, c->model, nodes[i], planes[i], 100 + i));
    }
    model.Solve(pose, external, contacts, materials, dt, &state, &result);
  }
};

Pose HandleAt(const Eigen::Vector3d& p, const Eigen::Matrix3d& r = Eigen::Matrix3d::Identity()) {
  Pose pose;
  pose.rotation = r;
  pose.position_m = p;
  return pose;
}

// ---------------------------------------------------------------------------------------------

TEST(RodContact, TipPressedIntoPlaneGivesSeriesSpringForceAtAnyStiffnessRatio) {
  // Handle lowered by delta onto a plane through the rest tip: the rod (k_rod = 3EI/L^3) and the
  // contact spring K act in series, F = K k_rod / (K + k_rod) delta, for K / k_rod from 1e-3 to
  // 1e6, with the 10-DOF and 12-DOF elements, dense and per-contact Delassus, and a rotated handle.
  for (TorsionMode torsion : {TorsionMode::kAuto, TorsionMode::kOn}) {
    Cantilever c;
    c.torsion = torsion;
    c.Build();
    const double k_rod = c.TipStiffness(), delta = 1e-3;
    for (DelassusMode mode : {DelassusMode::kDense, DelassusMode::kSolvePerContact}) {
      for (int rotated = 0; rotated < 2; ++rotated) {
        const Eigen::Matrix3d r =
            rotated ? ExpSO3(Eigen::Vector3d(0.3, -0.7, 1.1)) : Eigen::Matrix3d::Identity();
        for (double ratio : {1e-3, 1e-2, 1e-1, 1.0, 10.0, 1e2, 1e3, 1e4, 1e5, 1e6}) {
          SCOPED_TRACE(testing::Message() << "torsion " << (torsion == TorsionMode::kOn)
                                          << " dense " << (mode == DelassusMode::kDense)
                                          << " rotated " << rotated << " ratio " << ratio);
          RodContactOptions opt;
          opt.delassus = mode;
          Harness h;
          h.Init(c, opt);
          const double k = ratio * k_rod;
          h.materials = {Material(k)};
          // Plane through the rest tip, normal along the handle's +z; handle lowered by delta.
          Plane plane;
          plane.normal = r * Eigen::Vector3d::UnitZ();
          plane.origin = r * Eigen::Vector3d(c.length, 0, 0);
          const Pose pose = HandleAt(-delta * plane.normal, r);
          const double expected = k * k_rod / (k + k_rod) * delta;
          for (int tick = 0; tick < 3; ++tick) {
            h.Tick(pose, {c.elements}, {plane});
            ASSERT_EQ(h.result.contacts.size(), 1u);
            const ContactForce& f = h.result.contacts[0];
            EXPECT_TRUE(RelNear(f.normal_force_n, expected, kForceTol)) << "tick " << tick;
            EXPECT_TRUE(test::VecNear(f.force_n, expected * plane.normal, kForceTol, expected));
            // The handle feels the contact force, and its moment about the clamp.
            EXPECT_TRUE(test::VecNear(h.result.handle_force_n, expected * plane.normal, kForceTol,
                                      expected));
            const Eigen::Vector3d arm = r * Eigen::Vector3d(c.length, 0, 0);
            EXPECT_TRUE(test::VecNear(h.result.handle_moment_nm,
                                      arm.cross(expected * plane.normal), kForceTol,
                                      expected * c.length));
            // Penetration left: F / K.
            EXPECT_TRUE(RelNear(f.penetration_m, expected / k, kForceTol, delta));
            EXPECT_TRUE(h.result.converged);
            // One contact: the block solve is exact in one sweep, a second confirms it; warm
            // started from the same force, one sweep.
            EXPECT_LE(h.result.sweeps, tick == 0 ? 2 : 1);
            EXPECT_EQ(h.result.flags, 0u);
          }
        }
      }
    }
  }
}

TEST(RodContact, StaggeredSchemeErrorGrowsByStiffnessRatioPerTickImplicitDoesNot) {
  // The seed's staggered scheme is the fixed-point iteration F_{k+1} = K (delta - F_k / k_rod):
  // its error is multiplied by exactly -K / k_rod per tick. Start both schemes from the implicit
  // equilibrium, then lower the handle by a further 1e-6 delta: the staggered error must follow
  // (-K/k_rod)^k (decaying at 0.5, growing at 2 until the force clips at zero) while the implicit
  // scheme is exact at once.
  Cantilever c;
  c.Build();
  const double k_rod = c.TipStiffness(), delta = 1e-3;
  for (double ratio : {0.5, 2.0}) {
    SCOPED_TRACE(ratio);
    const double k = ratio * k_rod;
    RodContactOptions implicit_opt, staggered_opt;
    staggered_opt.scheme = ContactScheme::kStaggered;
    Harness imp, stag;
    imp.Init(c, implicit_opt);
    stag.Init(c, staggered_opt);
    imp.materials = stag.materials = {Material(k)};
    Plane plane;
    plane.origin = Eigen::Vector3d(c.length, 0, 0);
    // Equilibrium at delta with the implicit scheme; the staggered model takes over its state.
    imp.Tick(HandleAt({0, 0, -delta}), {c.elements}, {plane});
    stag.state = std::move(imp.state);
    imp.state = imp.model.MakeState();
    imp.Tick(HandleAt({0, 0, -delta}), {c.elements}, {plane});
    const double d2 = delta * (1.0 + 1e-6);
    const double exact = k * k_rod / (k + k_rod) * d2;
    const Pose pose = HandleAt({0, 0, -d2});
    double previous_error = k * k_rod / (k + k_rod) * delta - exact;  // of the starting force
    int grew = 0;
    for (int tick = 1; tick <= 40; ++tick) {
      stag.Tick(pose, {c.elements}, {plane});
      imp.Tick(pose, {c.elements}, {plane});
      EXPECT_TRUE(RelNear(imp.result.contacts[0].normal_force_n, exact, kForceTol));
      const double error = stag.result.contacts[0].normal_force_n - exact;
      // While the force has not clipped the recurrence e_k = -(K/k_rod) e_{k-1} holds up to the
      // round-off of the forces themselves (cond eps ~ 1e-13 of the force; the staggered fixed
      // point and 3EI/L^3 differ by that much), so the bound is absolute: 1e-11 of the force.
      if (std::abs(error) < exact) {
        EXPECT_NEAR(error, -ratio * previous_error, 1e-11 * exact) << "tick " << tick;
        if (std::abs(error) > std::abs(previous_error) && std::abs(previous_error) > 1e-9 * exact) {
          ++grew;
        }
      }
      previous_error = error;
    }
    if (ratio < 1.0) {
      // Converged: 0.5^40 ~ 1e-12 of the 1e-6 step.
      EXPECT_LE(std::abs(previous_error), kForceTol * exact);
      EXPECT_EQ(grew, 0);
    } else {
      // Diverged: the error grew by 2 per tick (about 20 ticks from 1e-6 to 1) and never settles.
      EXPECT_GE(grew, 15);
      EXPECT_GE(std::abs(previous_error), 0.5 * exact);
    }
  }
}

TEST(RodContact, TipFrictionSticksBreaksAwayAtStaticLimitSlipsAtDynamicAndResticks) {
  // The tip pressed with normal force N = k_s delta; then the handle moves along y. Sticking, the
  // friction spring K_t and the rod's lateral tip stiffness act in series: F_t = k_st |dy| with
  // k_st = K_t k_rod / (K_t + k_rod). Above mu_s N it breaks away and slips at mu_d N; when the
  // handle stops it re-sticks and a small move back is taken by the springs (force changes by
  // k_st per metre, no slip).
  Cantilever c;
  c.Build();
  const double k_rod = c.TipStiffness(), k = 1e4, delta = 1e-3;
  const double mu_s = 0.5, mu_d = 0.3;
  RodContactOptions opt;
  Harness h;
  h.Init(c, opt);
  h.materials = {Material(k, 0.0, mu_s, mu_d)};
  Plane plane;
  plane.origin = Eigen::Vector3d(c.length, 0, 0);
  const double n_force = k * k_rod / (k + k_rod) * delta;
  const double k_st = k * k_rod / (k + k_rod);  // K_t = K (tangential_stiffness_ratio 1)
  const double step = 1e-5;                      // 10 um per tick = 10 mm/s, above re-stick speed
  double y = 0.0;
  h.Tick(HandleAt({0, y, -delta}), {c.elements}, {plane});
  bool broke = false;
  int slipping_ticks = 0;
  for (int tick = 1; tick <= 100; ++tick) {
    y += step;
    h.Tick(HandleAt({0, y, -delta}), {c.elements}, {plane});
    const ContactForce& f = h.result.contacts[0];
    ASSERT_TRUE(RelNear(f.normal_force_n, n_force, kForceTol)) << tick;
    const double ft = -f.tangential_force_n.y();  // opposes the +y motion
    EXPECT_LE(std::abs(f.tangential_force_n.x()), 1e-12 * n_force);
    if (!broke && k_st * y <= mu_s * n_force) {
      EXPECT_EQ(f.phase, ContactPhase::kSticking) << tick;
      EXPECT_TRUE(RelNear(ft, k_st * y, kForceTol)) << tick;
    } else {
      broke = true;
      EXPECT_EQ(f.phase, ContactPhase::kSlipping) << tick;
      EXPECT_TRUE(RelNear(ft, mu_d * n_force, kForceTol)) << tick;
      ++slipping_ticks;
    }
  }
  EXPECT_GT(slipping_ticks, 40);  // broke away near y = mu_s N / k_st = 0.5 mm, tick 50
  // Handle stops: the force stays at mu_d N and the contact sticks again within two ticks.
  for (int tick = 0; tick < 3; ++tick) {
    h.Tick(HandleAt({0, y, -delta}), {c.elements}, {plane});
    EXPECT_TRUE(RelNear(-h.result.contacts[0].tangential_force_n.y(), mu_d * n_force, kForceTol));
  }
  EXPECT_EQ(h.result.contacts[0].phase, ContactPhase::kSticking);
  // A move back of 0.1 mm is held by the springs: F_t = mu_d N - k_st 0.1 mm.
  h.Tick(HandleAt({0, y - 1e-4, -delta}), {c.elements}, {plane});
  EXPECT_EQ(h.result.contacts[0].phase, ContactPhase::kSticking);
  EXPECT_TRUE(RelNear(-h.result.contacts[0].tangential_force_n.y(), mu_d * n_force - k_st * 1e-4,
                      kForceTol, n_force));
}

TEST(RodContact, TwoContactsMatchCantileverComplianceIncludingLiftOff) {
  // Contacts at mid-length (node 5 of 10) and at the tip, each on its own plane, handle lowered by
  // delta; the tip's plane is either level with the mid one (imposed penetrations delta, delta) or
  // 2 delta higher (delta, 3 delta). Closed form: the 2 x 2 linear complementarity problem with W
  // from the cantilever's influence coefficients, W_ij = a^2 (3 b - a) / (6 EI), solved by
  // enumerating the active sets. Level planes: stiff contacts lift the tip off (the mid contact
  // alone bends the tip above its plane), which the projection must find; the raised tip plane
  // keeps both pressed at every stiffness (lambda_2 > 0 needs pen_2 / pen_1 > W12 / W11 = 2.5).
  Cantilever c;
  c.Build();
  const double k_rod = c.TipStiffness(), delta = 1e-3;
  const double a[2] = {c.length / 2, c.length};
  for (double raise : {0.0, 2.0 * delta}) {
    for (double ratio : {1e-3, 1e-1, 1.0, 10.0, 1e3, 1e6}) {
      SCOPED_TRACE(testing::Message() << "raise " << raise << " ratio " << ratio);
      const double k = ratio * k_rod;
      const double pen[2] = {delta, delta + raise};
      // Closed form by enumeration of the active sets.
      const double w11 = c.Influence(a[0], a[0]) + 1 / k, w22 = c.Influence(a[1], a[1]) + 1 / k;
      const double w12 = c.Influence(a[0], a[1]);
      const double det = w11 * w22 - w12 * w12;
      double f[2] = {(w22 * pen[0] - w12 * pen[1]) / det, (w11 * pen[1] - w12 * pen[0]) / det};
      if (f[1] < 0) {
        f[1] = 0;
        f[0] = pen[0] / w11;
        ASSERT_LE(pen[1] - w12 * f[0], 0.0);  // the tip's gap is open
      } else if (f[0] < 0) {
        f[0] = 0;
        f[1] = pen[1] / w22;
        ASSERT_LE(pen[0] - w12 * f[1], 0.0);
      }
      for (DelassusMode mode : {DelassusMode::kDense, DelassusMode::kSolvePerContact}) {
        RodContactOptions opt;
        opt.delassus = mode;
        Harness h;
        h.Init(c, opt);
        h.materials = {Material(k)};
        Plane mid, tip;
        mid.origin = Eigen::Vector3d(a[0], 0, 0);
        tip.origin = Eigen::Vector3d(a[1], 0, raise);
        h.Tick(HandleAt({0, 0, -delta}), {5, 10}, {mid, tip});
        const double scale = std::max(f[0], f[1]);
        EXPECT_TRUE(RelNear(h.result.contacts[0].normal_force_n, f[0], kForceTol, scale));
        EXPECT_TRUE(RelNear(h.result.contacts[1].normal_force_n, f[1], kForceTol, scale));
        EXPECT_EQ(h.result.contacts[1].phase,
                  f[1] > 0 ? ContactPhase::kSticking : ContactPhase::kSeparated);
        EXPECT_TRUE(h.result.converged);
        EXPECT_LE(h.result.residual_m, 1e-9 * delta);
        // Plain PGS contracts by at worst W12^2 / (W11 W22) = 0.78 per sweep (the rigid limit):
        // the 1e-13 tolerance took 117-121 sweeps at K/k_rod >= 1e3. The polish (rod_contact.cpp)
        // solves the held contacts' equations once the sweeps have found which are held: 4
        // sweeps at every ratio.
        EXPECT_LE(h.result.sweeps, 6);
        if (test::PrintTables() && mode == DelassusMode::kDense) {
          std::printf("two contacts raise %g K/k_rod %g: F %.6e %.6e N, sweeps %d, residual "
                      "%.2e m\n",
                      raise, ratio, f[0], f[1], h.result.sweeps, h.result.residual_m);
        }
      }
    }
  }
}

TEST(RodContact, ContactsSlidingTogetherConvergeInFewSweepsAndObeyCoulomb) {
  // The outer half of the cantilever (nodes 6..10) pressed onto planes that rise by delta / 2 per
  // node, so that all five carry load, then dragged sideways at 10 um per tick until all five
  // slide: the contacts are coupled through the rod. Every tick must converge to the 1e-13
  // tolerance, each sliding contact carry mu_d times its normal force, each sticking one at most
  // mu_s times it. Plain PGS took 28 sweeps for the press (measured with the polish switched
  // off); with the polish 4.
  Cantilever c;
  c.Build();
  const double k = 1e3, delta = 1e-4, mu_s = 0.5, mu_d = 0.3;
  RodContactOptions opt;
  Harness h;
  h.Init(c, opt);
  h.materials = {Material(k, 0.0, mu_s, mu_d)};
  const std::vector<int> nodes = {6, 7, 8, 9, 10};
  std::vector<Plane> planes(nodes.size());
  for (std::size_t i = 0; i < nodes.size(); ++i) planes[i].origin.z() = 0.5 * delta * i;
  int max_sweeps = 0, sliding_ticks = 0;
  long allocations = 0;
  for (int tick = 0; tick <= 120; ++tick) {
    const double y = 1e-5 * tick;
    // The press (tick 0) is polished (sweeps > kPolishFirstSweep): the polish's fixed-capacity
    // storage must not allocate either.
    allocations += pliant::test::CountAllocations(
        [&] { h.Tick(HandleAt({0, y, -delta}), nodes, planes); });
    ASSERT_TRUE(h.result.converged) << tick;
    max_sweeps = std::max(max_sweeps, h.result.sweeps);
    int sliding = 0;
    for (const ContactForce& f : h.result.contacts) {
      const double n = f.normal_force_n, t = f.tangential_force_n.norm();
      ASSERT_GE(n, 0.0) << tick;
      if (f.phase == ContactPhase::kSlipping) {
        ++sliding;
        EXPECT_NEAR(t, mu_d * n, 1e-9 * n) << tick;
      } else if (f.phase == ContactPhase::kSticking) {
        EXPECT_LE(t, mu_s * n * (1.0 + 1e-9)) << tick;
      }
    }
    if (sliding == static_cast<int>(nodes.size())) ++sliding_ticks;
  }
  EXPECT_GT(sliding_ticks, 60);  // all five slide from about tick 20 (measured: 108 of 121)
  EXPECT_LE(max_sweeps, 8);
  EXPECT_GT(max_sweeps, 3);  // a polish ran (after sweep 3)
  EXPECT_EQ(allocations, 0);
  if (test::PrintTables()) {
    std::printf("five sliding contacts: most sweeps in a tick %d, ticks all sliding %d\n",
                max_sweeps, sliding_ticks);
  }
}

// Displacement at local coordinate xi of a straight element from its nodal solution, written here
// independently of the library: axial part linear, transverse part the cubic Hermite
// w(xi) = N1 w1 + N2 w1' + N3 w2 + N4 w2', where the slope of a node rotated by theta is
// theta x e1 (a rotation about y of a beam along x lowers it: dw/dx = -theta_y).
Eigen::Vector3d HermiteDisplacement(const RodSolution& s, const RodModel& m, const Pose& h, int e,
                                    double xi) {
  const double l = m.element_length_m[e];
  const double x2 = xi * xi, x3 = x2 * xi;
  const double n1 = 1 - 3 * x2 + 2 * x3, n2 = l * (xi - 2 * x2 + x3), n3 = 3 * x2 - 2 * x3,
               n4 = l * (x3 - x2);
  const Eigen::Vector3d e1 = h.rotation * m.element_frame[e].col(0);
  const Eigen::Vector3d u1 = s.node_position_m[e] - h.position_m - h.rotation * m.rest_position_m[e];
  const Eigen::Vector3d u2 =
      s.node_position_m[e + 1] - h.position_m - h.rotation * m.rest_position_m[e + 1];
  const Eigen::Vector3d th1 = LogSO3(s.node_rotation[e] * (h.rotation * m.node_frame[e]).transpose());
  const Eigen::Vector3d th2 =
      LogSO3(s.node_rotation[e + 1] * (h.rotation * m.node_frame[e + 1]).transpose());
  // Axial part linear; transverse part cubic, the slope of a rotation theta being theta x e1.
  const Eigen::Vector3d axial = ((1 - xi) * u1.dot(e1) + xi * u2.dot(e1)) * e1;
  const Eigen::Vector3d t1 = u1 - u1.dot(e1) * e1, t2 = u2 - u2.dot(e1) * e1;
  return axial + n1 * t1 + n2 * th1.cross(e1) + n3 * t2 + n4 * th2.cross(e1);
}

TEST(RodContact, ContactPointDisplacementIsTheConsistentPointLoadTranspose) {
  // (a) J d equals an independent Hermite interpolation of the nodal solution at interior points;
  // (b) Maxwell-Betti: the displacement at q under a unit consistent load at p equals that at p
  //     under a unit load at q (J K^-1 J^T is symmetric only if J is the load map's transpose);
  // (c) a stiff contact at an interior point gives F = c / (W + 1/K), W from (a).
  for (TorsionMode torsion : {TorsionMode::kAuto, TorsionMode::kOn}) {
    Cantilever c;
    c.torsion = torsion;
    c.Build();
    const Pose pose = HandleAt({0.01, -0.02, 0.03}, ExpSO3(Eigen::Vector3d(0.2, 0.4, -0.3)));
    LinearRodWorkspace ws = c.rod.MakeWorkspace();
    RodSolution sol;
    sol.Resize(c.model.num_nodes);
    struct Point {
      int e;
      double t;
    };
    const Point pts[] = {{0, 0.37}, {3, 0.5}, {7, 0.81}, {9, 0.13}};
    const Eigen::Vector3d dir = pose.rotation * Eigen::Vector3d(0.1, 0.6, -0.8).normalized();
    double w[4][4];
    for (int p = 0; p < 4; ++p) {
      NodalLoads loads, world;
      loads.Resize(c.model.num_nodes);
      world.Resize(c.model.num_nodes);
      LoadDef l;
      l.kind = LoadDef::Kind::kPoint;
      l.arc_fraction = (c.model.node_arc_length_m[pts[p].e] +
                        pts[p].t * c.model.element_length_m[pts[p].e]) / c.length;
      l.force_n = pose.rotation.transpose() * dir;
      RestNodalLoads(c.model, {l}, &loads);
      for (int i = 0; i < c.model.num_nodes; ++i) {
        world.force_n[i] = pose.rotation * loads.force_n[i];
        world.moment_nm[i] = pose.rotation * loads.moment_nm[i];
      }
      c.rod.Solve(pose, world, &ws, &sol);
      for (int q = 0; q < 4; ++q) {
        const Eigen::Vector3d jd = ContactPointDisplacement(c.rod, pose, pts[q].e, pts[q].t, ws.d);
        const Eigen::Vector3d hermite = HermiteDisplacement(sol, c.model, pose, pts[q].e, pts[q].t);
        // Rotations through LogSO3 of a rotation ~1e-4 rad: exact to a few eps of it.
        EXPECT_TRUE(test::VecNear(jd, hermite, 1e-10, sol.tip_displacement_m.norm()));
        w[p][q] = dir.dot(jd);
      }
    }
    for (int p = 0; p < 4; ++p) {
      for (int q = 0; q < p; ++q) EXPECT_TRUE(RelNear(w[p][q], w[q][p], 1e-10, w[p][p]));
    }
    // (c) A stiff contact at point 2 along -dir: plane through its rest position.
    RodContactOptions opt;
    RodContactModel model;
    ASSERT_TRUE(RodContactModel::Create(c.rod, opt, &model).ok());
    RodContactState state = model.MakeState();
    RodContactResult result = model.MakeResult();
    NodalLoads ext;
    ext.Resize(c.model.num_nodes);
    ASSERT_TRUE(model.Predict(pose, ext, &state, &sol));
    RodContact rc;
    rc.object = 0;
    rc.element = pts[2].e;
    rc.segment_t = pts[2].t;
    rc.normal = -dir;
    rc.penetration_depth_m = 1e-4;
    rc.point_on_rod_m = pose.position_m;  // only used for the friction anchor
    rc.key = 7;
    const double k = 1e6;
    model.Solve(pose, ext, {rc}, {Material(k)}, 1e-3, &state, &result);
    EXPECT_TRUE(RelNear(result.contacts[0].normal_force_n, 1e-4 / (w[2][2] + 1 / k), kForceTol));
  }
}

TEST(RodContact, DamperGivesStiffnessTimesDepthPlusDampingTimesRate) {
  // The handle descends at constant speed u onto a plane. Every tick after the first penetrating
  // one, F = K pen + B (pen - pen_prev) / dt holds for the reported penetrations, and after the
  // transient (decaying by (B/dt) / (k_rod + K + B/dt) = 0.31 per tick) the closed form of the
  // series spring-damper, pen = a delta_imposed + b with a = k_rod / (k_rod + K),
  // b = -B u a / (k_rod + K), F = K pen + B u a.
  Cantilever c;
  c.Build();
  const double k_rod = c.TipStiffness(), k = 1e4, b = 5.0, u = 0.02;
  RodContactOptions opt;
  Harness h;
  h.Init(c, opt);
  h.materials = {Material(k, b)};
  Plane plane;
  plane.origin = Eigen::Vector3d(c.length, 0, 0);
  double previous_pen = 0.0;
  bool was_in = false;
  int checked = 0;
  for (int tick = 0; tick < 120; ++tick) {
    const double imposed = -1e-4 + u * h.dt * tick;  // rest-tip penetration, starts 0.1 mm above
    h.Tick(HandleAt({0, 0, -imposed}), {c.elements}, {plane});
    const ContactForce& f = h.result.contacts[0];
    if (imposed <= 0.0) {
      EXPECT_EQ(f.normal_force_n, 0.0);
    }
    if (was_in && f.normal_force_n > 0.0) {
      const double law = k * f.penetration_m + b * (f.penetration_m - previous_pen) / h.dt;
      EXPECT_TRUE(RelNear(f.normal_force_n, law, kForceTol, f.normal_force_n)) << tick;
      EXPECT_TRUE(RelNear(f.penetration_rate_m_per_s, (f.penetration_m - previous_pen) / h.dt,
                          1e-9, u));
    }
    if (tick >= 60) {
      const double alpha = k_rod / (k_rod + k), beta = -b * u * alpha / (k_rod + k);
      const double expected = k * (alpha * imposed + beta) + b * u * alpha;
      EXPECT_TRUE(RelNear(f.normal_force_n, expected, kForceTol)) << tick;
      ++checked;
    }
    was_in = f.penetration_m > 0.0;
    previous_pen = std::max(0.0, f.penetration_m);
  }
  EXPECT_EQ(checked, 60);
}

// A scripted run with two frictional, damped contacts and a wandering handle.
void ScriptedRun(const Cantilever& c, const RodContactOptions& opt, int ticks, Harness* h,
                 std::vector<double>* trace) {
  h->Init(c, opt);
  h->materials = {Material(5e3, 2.0, 0.6, 0.4), Material(2e4, 1.0, 0.3, 0.2)};
  Plane lower, upper;
  lower.origin = Eigen::Vector3d(c.length, 0, 0);
  upper.origin = Eigen::Vector3d(0.6 * c.length, 0, 0.2e-3);
  upper.normal = Eigen::Vector3d(0.2, 0.1, -1).normalized();
  upper.object = 1;
  for (int tick = 0; tick < ticks; ++tick) {
    const double s = tick * h->dt;
    const Pose pose = HandleAt({1e-4 * std::sin(7 * s), 4e-3 * std::sin(3 * s),
                                -1.2e-3 * std::sin(5 * s)},
                               ExpSO3(Eigen::Vector3d(0.0, 0.05 * std::sin(2 * s), 0.0)));
    h->Tick(pose, {c.elements, 6}, {lower, upper});
    if (trace) {
      for (const ContactForce& f : h->result.contacts) {
        for (int i = 0; i < 3; ++i) trace->push_back(f.force_n[i]);
      }
      for (int i = 0; i < 3; ++i) trace->push_back(h->result.handle_force_n[i]);
    }
  }
}

TEST(RodContact, TickAllocatesNothing) {
  Cantilever c;
  c.Build();
  for (ContactScheme scheme : {ContactScheme::kImplicit, ContactScheme::kStaggered}) {
    for (DelassusMode mode : {DelassusMode::kDense, DelassusMode::kSolvePerContact}) {
      RodContactOptions opt;
      opt.scheme = scheme;
      opt.delassus = mode;
      Harness h;
      ScriptedRun(c, opt, 5, &h, nullptr);
      Plane lower, upper;
      lower.origin = Eigen::Vector3d(c.length, 0, 0);
      upper.origin = Eigen::Vector3d(0.6 * c.length, 0, 0.2e-3);
      upper.normal = -Eigen::Vector3d::UnitZ();
      upper.object = 1;
      const std::vector<int> nodes = {10, 6};
      const std::vector<Plane> planes = {lower, upper};
      const long n = pliant::test::CountAllocations([&] {
        for (int tick = 0; tick < 20; ++tick) {
          h.Tick(HandleAt({0, 1e-5 * tick, -1e-3}), nodes, planes);
        }
      });
      EXPECT_EQ(n, 0);
    }
  }
}

TEST(RodContact, RepeatedRunIsBitIdentical) {
  Cantilever c;
  c.Build();
  std::vector<double> a, b;
  Harness h1, h2;
  ScriptedRun(c, RodContactOptions(), 400, &h1, &a);
  ScriptedRun(c, RodContactOptions(), 400, &h2, &b);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), a.size() * sizeof(double)), 0);
  // The script touches, slides and lifts off: it exercises more than one phase.
  double largest = 0.0;
  for (double v : a) largest = std::max(largest, std::abs(v));
  EXPECT_GT(largest, 0.1);
  EXPECT_EQ(h1.state.warnings().not_converged, 0);
}

TEST(RodContact, BadInputRejectedWithMessageAndZeroForce) {
  // Materials: messages name the field and the rule.
  Status st = ValidateContactMaterial(Material(0.0));
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("stiffness_n_per_m"), std::string::npos) << st.message();
  st = ValidateContactMaterial(Material(1e3, -1.0));
  EXPECT_NE(st.message().find("damping_n_s_per_m"), std::string::npos) << st.message();
  st = ValidateContactMaterial(Material(1e3, 0.0, 0.2, 0.3));
  EXPECT_NE(st.message().find("mu_dynamic"), std::string::npos) << st.message();
  st = ValidateContactMaterial(Material(std::nan("")));
  EXPECT_FALSE(st.ok());
  EXPECT_TRUE(ValidateContactMaterial(Material(1e3, 1.0, 0.5, 0.3)).ok());
  // Options.
  Cantilever c;
  c.Build();
  RodContactOptions bad;
  bad.max_contacts = 0;
  RodContactModel m;
  st = RodContactModel::Create(c.rod, bad, &m);
  EXPECT_NE(st.message().find("max_contacts"), std::string::npos) << st.message();

  // In the tick: a NaN depth and a bad material reject only their contact.
  Harness h;
  h.Init(c, RodContactOptions());
  h.materials = {Material(1e4), Material(-5.0), Material(1e4, 0.0, 0.2, 0.4)};
  Plane plane;
  plane.origin = Eigen::Vector3d(c.length, 0, 0);
  const Pose pose = HandleAt({0, 0, -1e-3});
  ASSERT_TRUE(h.model.Predict(pose, h.external, &h.state, &h.predicted));
  std::vector<RodContact> contacts(4, NodeContact(h.predicted, c.model, 10, plane, 1));
  contacts[1].penetration_depth_m = std::nan("");
  contacts[1].key = 2;
  contacts[2].object = 1;  // K < 0
  contacts[2].key = 3;
  contacts[3].object = 2;  // mu_d > mu_s
  contacts[3].key = 4;
  h.model.Solve(pose, h.external, contacts, h.materials, 1e-3, &h.state, &h.result);
  const double k_rod = c.TipStiffness(), expected = 1e4 * k_rod / (1e4 + k_rod) * 1e-3;
  EXPECT_TRUE(RelNear(h.result.contacts[0].normal_force_n, expected, kForceTol));
  for (int i = 1; i < 4; ++i) {
    EXPECT_EQ(h.result.contacts[i].phase, ContactPhase::kRejected) << i;
    EXPECT_EQ(h.result.contacts[i].force_n, Eigen::Vector3d::Zero()) << i;
  }
  EXPECT_TRUE(h.result.flags & kContactFlagBadContact);
  EXPECT_TRUE(h.result.flags & kContactFlagBadMaterial);
  EXPECT_EQ(h.state.warnings().bad_contacts, 1);
  EXPECT_EQ(h.state.warnings().bad_materials, 2);
  // A NaN pose or dt <= 0: a bad tick, zero force everywhere, counted.
  Pose nan_pose = pose;
  nan_pose.position_m.x() = std::nan("");
  EXPECT_FALSE(h.model.Predict(nan_pose, h.external, &h.state, &h.predicted));
  h.model.Solve(nan_pose, h.external, contacts, h.materials, 1e-3, &h.state, &h.result);
  EXPECT_TRUE(h.result.flags & kContactFlagBadTick);
  EXPECT_EQ(h.result.handle_force_n, Eigen::Vector3d::Zero());
  EXPECT_EQ(h.result.contacts[0].force_n, Eigen::Vector3d::Zero());
  h.model.Solve(pose, h.external, contacts, h.materials, 0.0, &h.state, &h.result);
  EXPECT_TRUE(h.result.flags & kContactFlagBadTick);
  EXPECT_EQ(h.result.handle_force_n, Eigen::Vector3d::Zero());
  EXPECT_EQ(h.state.warnings().bad_ticks, 3);
  // Solve() without Predict(): predicted on the spot, flagged.
  h.model.Solve(pose, h.external, {contacts[0]}, h.materials, 1e-3, &h.state, &h.result);
  EXPECT_TRUE(h.result.flags & kContactFlagNotPredicted);
  // More contacts than the capacity: the rest ignored and counted.
  RodContactOptions small;
  small.max_contacts = 2;
  Harness s;
  s.Init(c, small);
  s.materials = {Material(1e4)};
  ASSERT_TRUE(s.model.Predict(pose, s.external, &s.state, &s.predicted));
  std::vector<RodContact> three(3, NodeContact(s.predicted, c.model, 10, plane, 1));
  s.model.Solve(pose, s.external, three, s.materials, 1e-3, &s.state, &s.result);
  EXPECT_TRUE(s.result.flags & kContactFlagOverflow);
  EXPECT_EQ(s.result.contacts.size(), 2u);
  EXPECT_EQ(s.state.warnings().overflowed, 1);
}

TEST(RodContact, SeventyContactsStickingThenSlidingConvergeToTheClosedForm) {
  // 70 nodes of an 80-element cantilever (11..80) pressed onto 70 stiff planes (10 x the tip
  // stiffness each), placed so that each carries a chosen load: more unknowns than the dense
  // polish takes (kPolishMaxUnknowns 60), so the banded polish of rod_contact.cpp solves them.
  // Closed form: all pressed and no tangential load on the normal problem (a transverse load
  // moves the linear beam's points only transversely), so (W + I / k) f = pen with the
  // cantilever's influence coefficients W_ij; the planes are set from a chosen f > 0 through it.
  // Tick 0 presses (every contact sticks: 210 unknowns); tick 1 moves the handle 1 mm sideways
  // (every contact slides: the banded polish's unsymmetric sliding rows) and raises the planes
  // for 1.5 f (a coupled normal problem again). Measured: 6 sweeps each, forces within 1.6e-11 N
  // of the closed form; with the banded polish switched off PGS ran out of its 200 sweeps on
  // both ticks, 0.68 mN and 30 uN off.
  for (TorsionMode torsion : {TorsionMode::kOff, TorsionMode::kOn}) {
    SCOPED_TRACE(torsion == TorsionMode::kOff ? "5 DOF per node" : "6 DOF per node");
    Cantilever c;
    c.elements = 80;
    c.torsion = torsion;
    c.Build();
    const double k = 10.0 * c.TipStiffness(), delta = 1e-4, mu_s = 0.5, mu_d = 0.3;
    std::vector<int> nodes;
    for (int n = 11; n <= 80; ++n) nodes.push_back(n);
    const int m = static_cast<int>(nodes.size());
    Eigen::MatrixXd w(m, m);
    Eigen::VectorXd f(m);
    for (int i = 0; i < m; ++i) {
      f[i] = 1e-3 * (1.0 + 0.02 * i);  // N
      for (int j = 0; j < m; ++j) {
        w(i, j) = c.Influence(c.model.node_arc_length_m[nodes[i]], c.model.node_arc_length_m[nodes[j]]);
      }
      w(i, i) += 1.0 / k;
    }
    RodContactOptions opt;
    opt.contact_patch_m = 0.0;  // each contact its plane's full stiffness, as the closed form
    Harness h;
    h.Init(c, opt);
    h.materials = {Material(k, 0.0, mu_s, mu_d)};
    for (int tick = 0; tick < 2; ++tick) {
      SCOPED_TRACE(tick == 0 ? "press, sticking" : "sideways, sliding");
      const Eigen::VectorXd target = (tick == 0 ? 1.0 : 1.5) * f;
      const Eigen::VectorXd pen = w * target;
      std::vector<Plane> planes(m);
      // The node is at z = -delta with the handle lowered by delta: depth = delta + plane height.
      for (int i = 0; i < m; ++i) planes[i].origin.z() = pen[i] - delta;
      // The banded polish's storage is sized at MakeState: no allocation in the tick.
      const long allocations = pliant::test::CountAllocations(
          [&] { h.Tick(HandleAt({0, tick == 0 ? 0.0 : 1e-3, -delta}), nodes, planes); });
      EXPECT_EQ(allocations, 0);
      ASSERT_TRUE(h.result.converged);
      EXPECT_LE(h.result.sweeps, 12);
      for (int i = 0; i < m; ++i) {
        const ContactForce& cf = h.result.contacts[i];
        // Within 1e-10 N (measured: 1.6e-11 N): these millinewton forces stop at PGS's absolute
        // floor (no force changed by more than 1e-9 N in a sweep), not its relative tolerance.
        EXPECT_NEAR(cf.normal_force_n, target[i], 1e-10) << i;
        if (tick == 0) {
          EXPECT_EQ(cf.phase, ContactPhase::kSticking) << i;
        } else {
          EXPECT_EQ(cf.phase, ContactPhase::kSlipping) << i;
          EXPECT_NEAR(cf.tangential_force_n.norm(), mu_d * cf.normal_force_n, 1e-9 * cf.normal_force_n) << i;
        }
      }
      if (test::PrintTables()) {
        double worst = 0.0;
        for (int i = 0; i < m; ++i) worst = std::max(worst, std::abs(h.result.contacts[i].normal_force_n - target[i]));
        std::printf("70 contacts, tick %d: %d sweeps, worst force error %.2e N\n", tick, h.result.sweeps, worst);
      }
    }
  }
}

}  // namespace
}  // namespace pliant::core
