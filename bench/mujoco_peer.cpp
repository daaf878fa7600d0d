/// \file mujoco_peer.cpp
/// MuJoCo peer of the tick (mujoco_peer.h has the design note).
///
/// [SECTION] index
///   1. tube: the lumen's centreline and radius from the anatomy sidecar, in the world
///   2. MJCF: the rod chain, the handle, the weld and the staves as one XML text
///   3. MuJoCo runs: the model from the text, one run along the handle poses, the sweep
///   4. Pliant's run of the same scene (the poses and its own tick cost)
///   5. the report (table, JSON) and `pliant_bench mujoco`

#include "mujoco_peer.h"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <locale>
#include <memory>
#include <sstream>

#include <Eigen/Eigenvalues>

#include "pliant/core/force_filter.h"
#include "pliant/core/rod_model.h"
#include "pliant/haptics/scene_run.h"

namespace pliant::bench {
namespace {

namespace fs = std::filesystem;
using Eigen::Matrix3d;
using Eigen::Vector3d;

constexpr double kPi = 3.14159265358979323846;
constexpr int kElements = 20;            // the element count (20 links)
constexpr int kStaves = 12;              // capsules around the lumen
constexpr double kMinStaveRadius = 1e-3;  // staves at least 1 mm thick (see BuildMjcf)
// Constant contact impedance d. The soft contact carries an added mass d / (1 - d) M besides its
// spring and damper (ApplyContactSolref). At MuJoCo's default 0.9 the canal's 1400 N/m contacts on
// the file's real translational mass popped through the staves within a tick (penetration 0 to
// 1 mm); at 0.99 they stay near 0.2 mm.
constexpr double kImpedance = 0.99;
// m/s: a rod body faster than this is not following the hand (the scripts move the handle at a
// few cm/s at most, the handle speed reported). Runs that met it peaked at 0.02-0.13 m/s; runs that
// came within 50 m/s but not within this bounced at 1.7-9 m/s with clamp force bursts of 3-12 N.
constexpr double kMaxSpeed = 0.5;
constexpr double kMaxForce = 1000.0;     // N: a clamp force above this has diverged
// MuJoCo's compiler rejects a body whose smallest principal inertia is below mjEPS (1e-14 kg m^2);
// a 0.3 mm NiTi link's axial inertia is about 6e-15, so real inertia needs this floor.
constexpr double kInertiaFloor = 1.5e-14;

// =============================================================================================
// 1. tube
// =============================================================================================

// The lumen of a tube scene in the world frame (m).
struct Tube {
  std::vector<Vector3d> centre;  // centreline points, entry first
  std::vector<double> radius;    // lumen radius at each point
};

// Reads the sidecar next to the object's mesh (NAME.stl -> NAME.json, metres in the anatomy frame:
// "centreline_m" and "radius_m" per point or "inner_radius_m") and poses it like the mesh.
bool LoadTube(const haptics::SceneObjectSpec& object, Tube* out, std::string* error) {
  const fs::path sidecar = fs::path(object.mesh_path).replace_extension(".json");
  std::ifstream in(sidecar);
  if (!in) { *error = "no anatomy sidecar " + sidecar.string(); return false; }
  nlohmann::json j;
  try {
    in >> j;
    const auto& c = j.at("centreline_m");
    for (const auto& p : c) {
      const Vector3d local(p.at(0).get<double>(), p.at(1).get<double>(), p.at(2).get<double>());
      out->centre.push_back(object.pose.rotation * local + object.pose.position_m);
    }
    if (j.contains("radius_m")) {
      for (const auto& r : j.at("radius_m")) out->radius.push_back(r.get<double>());
    } else {
      out->radius.assign(out->centre.size(), j.at("inner_radius_m").get<double>());
    }
  } catch (const std::exception& e) {
    *error = sidecar.string() + ": " + e.what();
    return false;
  }
  if (out->centre.size() < 2 || out->radius.size() != out->centre.size()) {
    *error = sidecar.string() + ": centreline needs >= 2 points and one radius per point";
    return false;
  }
  return true;
}

// Keeps the points a stave segment needs: the next kept point is the first at least
// clamp(2 R, 0.25 mm, 2.5 mm) along the centreline from the last kept one (the chord's sag on the
// vessel's 25 mm bend is then under 0.05 mm); the last point is always kept.
Tube Resample(const Tube& t) {
  Tube r;
  r.centre.push_back(t.centre[0]);
  r.radius.push_back(t.radius[0]);
  double run = 0.0;
  for (size_t i = 1; i < t.centre.size(); ++i) {
    run += (t.centre[i] - t.centre[i - 1]).norm();
    const double step = std::clamp(2.0 * r.radius.back(), 0.25e-3, 2.5e-3);
    if (run >= step || i + 1 == t.centre.size()) {
      r.centre.push_back(t.centre[i]);
      r.radius.push_back(t.radius[i]);
      run = 0.0;
    }
  }
  return r;
}

// =============================================================================================
// 2. MJCF
// =============================================================================================

// Settings of one MuJoCo model.
struct PeerConfig {
  double mass_scale = 1.0;       // times the real link mass and inertia (density)
  double armature_scale = 1.0;   // hinge armature (s - 1) times the link's inertia about the hinge
  double joint_damping_s = 0.0;  // hinge damping b = joint_damping_s * k
  double density_kg_m3 = 6450.0;
  double contact_stiffness = 0.0, contact_damping = 0.0, friction = 0.0;  // the scene's (SI)
};

std::string Num(double v) {
  std::ostringstream s;
  s.imbue(std::locale::classic());
  s << std::setprecision(17) << v;
  return s.str();
}
std::string Vec(const Vector3d& v) { return Num(v.x()) + " " + Num(v.y()) + " " + Num(v.z()); }
std::string Quat(const Matrix3d& r) {
  Eigen::Quaterniond q(r);
  q.normalize();
  return Num(q.w()) + " " + Num(q.x()) + " " + Num(q.y()) + " " + Num(q.z());
}

struct Segment {
  Vector3d a, b;  // handle frame (m)
  double radius = 0.0;
};

// Mass, centre and inertia (about the centre, body frame) of a body's solid cylinders.
struct Inertial {
  double mass = 0.0;
  Vector3d com = Vector3d::Zero();
  Matrix3d inertia = Matrix3d::Zero();
};
Inertial CylindersInertial(const std::vector<Segment>& local, double density) {
  Inertial in;
  std::vector<double> m(local.size());
  for (size_t i = 0; i < local.size(); ++i) {
    const double len = (local[i].b - local[i].a).norm();
    m[i] = density * kPi * local[i].radius * local[i].radius * len;
    in.mass += m[i];
    in.com += m[i] * 0.5 * (local[i].a + local[i].b);
  }
  in.com /= in.mass;
  for (size_t i = 0; i < local.size(); ++i) {
    const double len = (local[i].b - local[i].a).norm();
    const Vector3d u = (local[i].b - local[i].a) / len;
    const double r = local[i].radius;
    // Solid cylinder about its centre, then the parallel-axis term to the common centre.
    in.inertia += m[i] * (3 * r * r + len * len) / 12.0 * (Matrix3d::Identity() - u * u.transpose()) +
                  0.5 * m[i] * r * r * u * u.transpose();
    const Vector3d d = 0.5 * (local[i].a + local[i].b) - in.com;
    in.inertia += m[i] * (d.squaredNorm() * Matrix3d::Identity() - d * d.transpose());
  }
  return in;
}

// What BuildMjcf made, for the run and the report.
struct MjcfInfo {
  int stave_geoms = 0;
  int inertia_floored = 0;  // bodies whose principal inertia was raised to kInertiaFloor
};

// The MJCF text of the rod chain (see the design note), the mocap handle at `handle0`, the weld,
// and the tube's staves. Each resampled centreline segment is one static body holding kStaves
// capsules parallel to it: a stave of radius rs = max(R, 1 mm) at distance R + rs from the centre
// touches the lumen radius R at its ends, and twelve of them leave valleys only 4 % deeper than R.
// At least 1 mm because the canal's 1400 N/m wall under a 0.5 N press is pressed in 0.36 mm, deeper
// than the canal is wide; a thinner stave would let the rod through to its far side.
std::string BuildMjcf(const core::RodModel& rod, const core::Pose& handle0, const Tube& tube_in,
                      const PeerConfig& cfg, MjcfInfo* info) {
  const int n = rod.num_elements;
  const double d = kImpedance;
  const std::string solimp = Num(d) + " " + Num(d) + " 0.001 0.5 2";
  const std::string fric = Num(cfg.friction) + " 0 0";
  std::ostringstream x;
  x.imbue(std::locale::classic());
  x << "<mujoco model=\"pliant_peer\">\n"
    << "  <compiler angle=\"radian\" inertiafromgeom=\"false\" fusestatic=\"false\"/>\n"
    // MuJoCo's defaults but the cone: the pyramidal cone gives each of its 2 (dim - 1) edges the
    // regulariser 2 mu^2 R, so at mu = 0.05 the normal came out hundreds of times stiffer than asked.
    << "  <option timestep=\"0.001\" gravity=\"0 0 0\" integrator=\"Euler\" solver=\"Newton\""
       " iterations=\"100\" tolerance=\"1e-8\" cone=\"elliptic\"/>\n"
    // Room for 600 elliptic contacts (3 rows each; the file pressed into the canal touches a few
    // hundred stave pieces). MuJoCo 2.2's default stack is 5 (njmax + nv)^2 numbers (170 MB here,
    // zeroed at every reset); the Newton solver needs far less (maxuse_stack is reported).
    << "  <size njmax=\"2000\" nconmax=\"600\" nstack=\"3000000\"/>\n"
    << "  <worldbody>\n";

  // Body frames in the handle frame: origin and rotation.
  std::vector<Vector3d> origin(n + 1);
  std::vector<Matrix3d> frame(n + 1);
  std::vector<Vector3d> mid(n);
  for (int e = 0; e < n; ++e) mid[e] = 0.5 * (rod.rest_position_m[e] + rod.rest_position_m[e + 1]);
  origin[0] = rod.rest_position_m[0];
  frame[0] = rod.element_frame[0];
  for (int j = 1; j <= n; ++j) {
    origin[j] = mid[j - 1];
    frame[j] = rod.element_frame[j - 1];
  }
  // Segments of each body (handle frame): half elements either side of its node.
  auto segments = [&](int j) {
    std::vector<Segment> s;
    const auto& p = rod.rest_position_m;
    if (j == 0) {
      s.push_back({p[0], mid[0], rod.element_section[0].radius_m});
    } else if (j == n) {
      s.push_back({mid[n - 1], p[n], rod.element_section[n - 1].radius_m});
    } else {
      const double r0 = rod.element_section[j - 1].radius_m, r1 = rod.element_section[j].radius_m;
      const Vector3d u0 = (p[j] - mid[j - 1]).normalized(), u1 = (mid[j] - p[j]).normalized();
      if (u0.cross(u1).norm() < 1e-9) {
        s.push_back({mid[j - 1], mid[j], 0.5 * (r0 + r1)});  // straight: one capsule
      } else {
        s.push_back({mid[j - 1], p[j], r0});
        s.push_back({p[j], mid[j], r1});
      }
    }
    return s;
  };

  // The rod, nested: body 0 free (welded to the handle), bodies 1..n on hinges at their origin.
  const double density = cfg.density_kg_m3 * cfg.mass_scale;
  for (int j = 0; j <= n; ++j) {
    const std::string indent(4 + 2 * j, ' ');
    Vector3d pos;
    Matrix3d rot;
    if (j == 0) {
      pos = handle0.position_m + handle0.rotation * origin[0];
      rot = handle0.rotation * frame[0];
    } else {
      pos = frame[j - 1].transpose() * (origin[j] - origin[j - 1]);
      rot = frame[j - 1].transpose() * frame[j];
    }
    x << indent << "<body name=\"rod" << j << "\" pos=\"" << Vec(pos) << "\" quat=\"" << Quat(rot) << "\">\n";
    std::vector<Segment> local = segments(j);
    for (Segment& s : local) {
      s.a = frame[j].transpose() * (s.a - origin[j]);
      s.b = frame[j].transpose() * (s.b - origin[j]);
    }
    Inertial in = CylindersInertial(local, density);
    // MuJoCo's floor on the principal inertia (kInertiaFloor): raise the small ones.
    Eigen::SelfAdjointEigenSolver<Matrix3d> eig(in.inertia);
    Eigen::Vector3d ev = eig.eigenvalues();
    if (ev.minCoeff() < kInertiaFloor) {
      ++info->inertia_floored;
      ev = ev.cwiseMax(kInertiaFloor);
      in.inertia = eig.eigenvectors() * ev.asDiagonal() * eig.eigenvectors().transpose();
    }
    if (j == 0) {
      x << indent << "  <freejoint name=\"clamp\"/>\n";
    } else {
      const int e = j - 1;
      const core::ElementSection& sec = rod.element_section[e];
      const double h = rod.element_length_m[e];
      struct Hinge { Vector3d axis; double k; const char* name; };
      std::vector<Hinge> hinges = {{Vector3d::UnitY(), rod.youngs_modulus_pa * sec.iy_m4 / h, "y"},
                                   {Vector3d::UnitZ(), rod.youngs_modulus_pa * sec.iz_m4 / h, "z"}};
      if (rod.torsion) hinges.push_back({Vector3d::UnitX(), rod.shear_modulus_pa * sec.j_m4 / h, "x"});
      // The body's inertia about the hinge axis through the joint (its origin), for the armature.
      const Matrix3d about_joint =
          in.inertia + in.mass * (in.com.squaredNorm() * Matrix3d::Identity() - in.com * in.com.transpose());
      for (const Hinge& hg : hinges) {
        const double armature = (cfg.armature_scale - 1.0) * hg.axis.dot(about_joint * hg.axis);
        x << indent << "  <joint name=\"j" << e << hg.name << "\" type=\"hinge\" pos=\"0 0 0\" axis=\""
          << Vec(hg.axis) << "\" stiffness=\"" << Num(hg.k) << "\" damping=\"" << Num(cfg.joint_damping_s * hg.k)
          << "\" armature=\"" << Num(armature) << "\"/>\n";
      }
    }
    const Matrix3d& I = in.inertia;
    x << indent << "  <inertial pos=\"" << Vec(in.com) << "\" mass=\"" << Num(in.mass) << "\" fullinertia=\""
      << Num(I(0, 0)) << " " << Num(I(1, 1)) << " " << Num(I(2, 2)) << " " << Num(I(0, 1)) << " "
      << Num(I(0, 2)) << " " << Num(I(1, 2)) << "\"/>\n";
    for (const Segment& s : local) {
      // The contact's solref is set per geom after compiling (ApplyContactSolref).
      x << indent << "  <geom type=\"capsule\" fromto=\"" << Vec(s.a) << " " << Vec(s.b) << "\" size=\""
        << Num(s.radius) << "\" contype=\"1\" conaffinity=\"0\" condim=\"3\" friction=\"" << fric
        << "\" solimp=\"" << solimp << "\"/>\n";
    }
  }
  for (int j = n; j >= 0; --j) x << std::string(4 + 2 * j, ' ') << "</body>\n";

  // The handle (mocap) at the first pose.
  x << "    <body name=\"handle\" mocap=\"true\" pos=\"" << Vec(handle0.position_m) << "\" quat=\""
    << Quat(handle0.rotation) << "\"/>\n";

  // Staves: ring frames parallel-transported along the resampled centreline.
  const Tube tube = Resample(tube_in);
  const size_t m = tube.centre.size();
  std::vector<Vector3d> tangent(m), normal(m);
  for (size_t i = 0; i < m; ++i) {
    const Vector3d a = tube.centre[i == 0 ? 0 : i - 1], b = tube.centre[i + 1 == m ? i : i + 1];
    tangent[i] = (b - a).normalized();
  }
  normal[0] = tangent[0].unitOrthogonal();
  for (size_t i = 1; i < m; ++i) {
    normal[i] = Eigen::Quaterniond::FromTwoVectors(tangent[i - 1], tangent[i]) * normal[i - 1];
    normal[i] = (normal[i] - normal[i].dot(tangent[i]) * tangent[i]).normalized();
  }
  int staves = 0;
  for (size_t i = 0; i + 1 < m; ++i) {
    const double rs = std::max(0.5 * (tube.radius[i] + tube.radius[i + 1]), kMinStaveRadius);
    x << "    <body name=\"tube" << i << "\">\n";
    for (int k = 0; k < kStaves; ++k) {
      const double a = 2.0 * kPi * k / kStaves;
      auto ring = [&](size_t p) {
        const Vector3d b = tangent[p].cross(normal[p]);
        return Vector3d(tube.centre[p] + (tube.radius[p] + rs) * (std::cos(a) * normal[p] + std::sin(a) * b));
      };
      x << "      <geom type=\"capsule\" fromto=\"" << Vec(ring(i)) << " " << Vec(ring(i + 1)) << "\" size=\""
        << Num(rs) << "\" contype=\"0\" conaffinity=\"1\" condim=\"3\" friction=\"" << fric << "\" solimp=\""
        << solimp << "\"/>\n";
      ++staves;
    }
    x << "    </body>\n";
  }
  info->stave_geoms = staves;
  x << "  </worldbody>\n"
    // The clamp: MuJoCo's stiffest reference its integrator safety allows (2 dt, critically damped)
    // at its largest impedance 0.9999. At the default impedance (0.9-0.95) the weld itself yields: a
    // cantilever's tip deflection came out 18 % over the beam's, against -0.05 % at 0.9999.
    << "  <equality>\n    <weld name=\"clamp\" body1=\"rod0\" body2=\"handle\" solref=\"0.002 1\""
       " solimp=\"0.9999 0.9999 0.001 0.5 2\"/>\n  </equality>\n"
    << "</mujoco>\n";
  return x.str();
}

// =============================================================================================
// 3. MuJoCo runs
// =============================================================================================

void QuietWarning(const char*) {}  // read from mjData::warning instead (the default prints to stdout)
void FatalError(const char* msg) {
  std::fprintf(stderr, "pliant_bench: MuJoCo error: %s\n", msg);
  std::exit(3);
}

struct ModelDeleter { void operator()(mjModel* m) const { mj_deleteModel(m); } };
struct DataDeleter { void operator()(mjData* d) const { mj_deleteData(d); } };
using ModelPtr = std::unique_ptr<mjModel, ModelDeleter>;
using DataPtr = std::unique_ptr<mjData, DataDeleter>;

// Compiles `xml` through MuJoCo's virtual file system.
ModelPtr LoadModel(const std::string& xml, std::string* error) {
  auto vfs = std::make_unique<mjVFS>();  // ~2 MB of file name slots: not on the stack
  mj_defaultVFS(vfs.get());
  const char* name = "pliant_peer.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), name, static_cast<int>(xml.size())) != 0) {
    *error = "mjVFS: cannot make the model file";
    return nullptr;
  }
  std::memcpy(vfs->filedata[mj_findFileVFS(vfs.get(), name)], xml.data(), xml.size());
  char err[1000] = "";
  ModelPtr m(mj_loadXML(name, vfs.get(), err, sizeof(err)));
  mj_deleteVFS(vfs.get());
  if (!m) *error = std::string("mj_loadXML: ") + err;
  return m;
}

// The scene's contact stiffness K and damping B (N/m, N s/m) as MuJoCo's direct reference per rod
// geom. MuJoCo's soft contact force (engine_core_constraint.c) is f = (a_ref - a) / R with
// a_ref = -b v - k r, k = K' / d^2, b = B' / d (K', B' = -solref) and R = (1 - d) / (d M), M the
// solver's own estimate of the contact's mass, 1 / body_invweight0: a spring k / R, a damper b / R
// and an added mass 1 / R. So K' = K d (1 - d) / M and B' = B (1 - d) / M. The staves keep the
// default (positive) solref: for a direct reference MuJoCo takes the smaller of the two geoms'
// values, the rod's.
void ApplyContactSolref(mjModel* m, const PeerConfig& cfg) {
  const double d = kImpedance;
  for (int g = 0; g < m->ngeom; ++g) {
    if (m->geom_contype[g] != 1) continue;  // rod geoms only
    const int b = m->geom_bodyid[g];
    const double mass = 1.0 / std::max(m->body_invweight0[2 * b], mjMINVAL);
    m->geom_solref[mjNREF * g] = -cfg.contact_stiffness * d * (1 - d) / mass;
    m->geom_solref[mjNREF * g + 1] = -cfg.contact_damping * (1 - d) / mass;
  }
}

// What one run along the handle poses measured.
struct RunResult {
  bool stable = true;
  std::string reason;
  std::int64_t ticks = 0;
  std::vector<std::int64_t> step_ns;
  std::vector<Vector3d> force;  // handle force (N), the weld's reaction on the handle
  double solver_iter_sum = 0.0;
  int solver_iter_max = 0;
  std::int64_t contact_ticks = 0;
  int max_contacts = 0;
  int max_efc = 0;
  std::int64_t max_stack_bytes = 0;
  double max_speed = 0.0;  // fastest rod body (m/s)
  std::vector<std::string> warnings;
  MujocoStepProfile profile;  // with `profile` only
};

// MuJoCo's own timers (mjcb_time) in microseconds.
mjtNum TimerMicroseconds() {
  return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// One run along the handle poses from rest. `profile`: with MuJoCo's timers on (a separate run:
// they add clock reads to the step), their means per step in r.profile.
RunResult RunAlong(const mjModel* m, const std::vector<core::Pose>& handle, bool profile = false) {
  RunResult r;
  mjfTime old_time = mjcb_time;
  if (profile) mjcb_time = TimerMicroseconds;
  DataPtr d(mj_makeData(m));
  mj_resetData(m, d.get());
  const int weld = mj_name2id(m, mjOBJ_EQUALITY, "clamp");
  std::vector<double> prev(3 * m->nbody);
  std::memcpy(prev.data(), d->xpos, sizeof(double) * 3 * m->nbody);
  bool have_prev = false;
  r.step_ns.reserve(handle.size());
  r.force.reserve(handle.size());
  for (size_t k = 0; k < handle.size(); ++k) {
    // The handle pose of tick k drives the mocap; one step of 1 ms.
    const Eigen::Quaterniond q(handle[k].rotation);
    for (int i = 0; i < 3; ++i) d->mocap_pos[i] = handle[k].position_m[i];
    d->mocap_quat[0] = q.w(); d->mocap_quat[1] = q.x(); d->mocap_quat[2] = q.y(); d->mocap_quat[3] = q.z();
    const auto t0 = std::chrono::steady_clock::now();
    mj_step(m, d.get());
    const auto t1 = std::chrono::steady_clock::now();
    r.step_ns.push_back(std::chrono::duration_cast<std::chrono::nanoseconds>(t1 - t0).count());
    ++r.ticks;
    // The weld's first three rows are its force on rod0 (world); the handle feels the opposite.
    Vector3d f = Vector3d::Zero();
    for (int i = 0; i < d->nefc; ++i) {
      if (d->efc_type[i] == mjCNSTR_EQUALITY && d->efc_id[i] == weld) {
        f = -Vector3d(d->efc_force[i], d->efc_force[i + 1], d->efc_force[i + 2]);
        break;
      }
    }
    r.force.push_back(f);
    r.solver_iter_sum += d->solver_iter;
    r.solver_iter_max = std::max(r.solver_iter_max, d->solver_iter);
    if (d->ncon > 0) ++r.contact_ticks;
    r.max_contacts = std::max(r.max_contacts, d->ncon);
    // Divergence: a bad number (MuJoCo resets the state and counts it), a body faster than
    // kMaxSpeed, or a clamp force above kMaxForce.
    if (d->warning[mjWARN_BADQACC].number > 0 || !std::isfinite(f.squaredNorm())) {
      r.stable = false;
      r.reason = "bad qacc (NaN/Inf) at tick " + std::to_string(k);
      break;
    }
    double vmax = 0.0;
    for (int b = 1; b < m->nbody; ++b) {
      const Vector3d now(d->xpos[3 * b], d->xpos[3 * b + 1], d->xpos[3 * b + 2]);
      const Vector3d before(prev[3 * b], prev[3 * b + 1], prev[3 * b + 2]);
      if (have_prev) vmax = std::max(vmax, (now - before).norm() / m->opt.timestep);
    }
    std::memcpy(prev.data(), d->xpos, sizeof(double) * 3 * m->nbody);
    have_prev = true;
    r.max_speed = std::max(r.max_speed, vmax);
    if (!(vmax <= kMaxSpeed)) {
      std::ostringstream s;
      s << "body speed " << std::setprecision(3) << vmax << " m/s at tick " << k;
      r.stable = false;
      r.reason = s.str();
      break;
    }
    if (f.norm() > kMaxForce) {
      std::ostringstream s;
      s << "clamp force " << std::setprecision(3) << f.norm() << " N at tick " << k;
      r.stable = false;
      r.reason = s.str();
      break;
    }
  }
  mjcb_time = old_time;
  if (profile && r.ticks > 0) {
    const double n = static_cast<double>(r.ticks);
    r.profile.step_us = d->timer[mjTIMER_STEP].duration / n;
    r.profile.collision_us = d->timer[mjTIMER_POS_COLLISION].duration / n;
    r.profile.make_constraint_us = (d->timer[mjTIMER_POS_MAKE].duration + d->timer[mjTIMER_POS_PROJECT].duration) / n;
    r.profile.solver_us = d->timer[mjTIMER_CONSTRAINT].duration / n;
  }
  r.max_efc = d->maxuse_efc;
  r.max_stack_bytes = static_cast<std::int64_t>(d->maxuse_stack) * static_cast<std::int64_t>(sizeof(mjtNum));
  const char* names[mjNWARNING] = {"inertia", "contactfull", "cnstrfull", "vgeomfull", "badqpos",
                                   "badqvel", "badqacc", "badctrl"};
  for (int w = 0; w < mjNWARNING; ++w)
    if (d->warning[w].number > 0)
      r.warnings.push_back(std::string(w < 8 ? names[w] : "warning") + " x" + std::to_string(d->warning[w].number));
  return r;
}

std::int64_t Median(std::vector<std::int64_t> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}
std::int64_t Percentile(std::vector<std::int64_t> v, double p) {
  if (v.empty()) return 0;
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(p * static_cast<double>(v.size())));
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(i), v.end());
  return v[i];
}

ForceJumps Jumps(const std::vector<Vector3d>& f) {
  ForceJumps j;
  std::vector<double> dj;
  for (size_t k = 0; k < f.size(); ++k) {
    j.peak_n = std::max(j.peak_n, f[k].norm());
    if (k > 0) dj.push_back((f[k] - f[k - 1]).norm());
  }
  if (!dj.empty()) {
    j.jump_max_n = *std::max_element(dj.begin(), dj.end());
    const size_t i = std::min(dj.size() - 1, static_cast<size_t>(0.99 * static_cast<double>(dj.size())));
    std::nth_element(dj.begin(), dj.begin() + static_cast<std::ptrdiff_t>(i), dj.end());
    j.jump_p99_n = dj[i];
  }
  return j;
}

// =============================================================================================
// 4. Pliant's run
// =============================================================================================

struct PliantRun {
  std::vector<core::Pose> handle;  // world <- handle per tick: stylus * mount
  std::vector<Vector3d> force;     // client_force_n per tick
  std::int64_t p50_ns = 0, p99_ns = 0, max_ns = 0, contact_ticks = 0;
  std::string error;
};

PliantRun RunPliant(const MujocoPeerScene& s, int runs, std::int64_t max_ticks) {
  PliantRun p;
  std::vector<std::int64_t> p50, p99, mx;
  const core::Pose mount = s.loaded->spec.instrument.mount;
  for (int r = 0; r < runs; ++r) {
    haptics::SceneRunOptions o = haptics::DefaultRunOptions(s.loaded->spec);
    o.device = haptics::DeviceKind::kScripted;
    o.realtime = false;
    o.client.simulation.elements = kElements;
    o.max_ticks = max_ticks;
    if (r == 0) {
      o.consumer = [&](const haptics::ServoSample& x) {
        core::Pose h;
        h.rotation = x.pose.rotation * mount.rotation;
        h.position_m = x.pose.position_m + x.pose.rotation * mount.position_m;
        p.handle.push_back(h);
        p.force.push_back(x.client_force_n);
      };
    }
    haptics::SceneRunResult result;
    const core::Status st = haptics::RunScene(*s.loaded, *s.script, o, &result);
    if (!st.ok()) { p.error = st.message(); return p; }
    const haptics::DurationPercentiles d = result.summary.tick_cost();
    p50.push_back(d.p50_ns);
    p99.push_back(d.p99_ns);
    mx.push_back(d.max_ns);
    p.contact_ticks = result.summary.contact_ticks();
  }
  p.p50_ns = Median(p50);
  p.p99_ns = Median(p99);
  p.max_ns = Median(mx);
  return p;
}

// One variant on one scene: the sweep of added-inertia factors (1, 10, 100, ...; through the
// link density when `mass`, else through the hinge armature), then the timing runs at the smallest
// stable one.
MujocoPeerVariant RunVariant(bool mass, double joint_damping_s, const core::RodModel& rod,
                             const Tube& tube, PeerConfig cfg, const PliantRun& pliant,
                             const core::ForceFilterDef& filter_def, int runs, MujocoPeerCase* c) {
  MujocoPeerVariant v;
  v.scaling = mass ? "mass" : "armature";
  v.name = v.scaling + (joint_damping_s > 0 ? "+damp" : "");
  v.joint_damping_s = joint_damping_s;
  cfg.joint_damping_s = joint_damping_s;
  RunResult first;
  ModelPtr model;
  for (double scale = 1.0; scale <= 1e9; scale *= 10.0) {
    cfg.mass_scale = mass ? scale : 1.0;
    cfg.armature_scale = mass ? 1.0 : scale;
    MjcfInfo info;
    std::string error;
    const std::string xml = BuildMjcf(rod, pliant.handle[0], tube, cfg, &info);
    ModelPtr m = LoadModel(xml, &error);
    if (!m) { c->error = error; return v; }
    ApplyContactSolref(m.get(), cfg);
    c->bodies = m->nbody;
    c->dofs = m->nv;
    c->stave_geoms = info.stave_geoms;
    if (scale == 1.0) c->inertia_floored = info.inertia_floored;
    RunResult r = RunAlong(m.get(), pliant.handle);
    MujocoStabilityTry t;
    t.inertia_scale = scale;
    t.stable = r.stable;
    t.ticks = r.ticks;
    t.reason = r.reason;
    v.tries.push_back(t);
    if (r.stable) {
      // PLIANT_MUJOCO_MJCF_DIR=DIR keeps the model that was timed (DIR/SCENE-VARIANT.xml; the rod
      // geoms' contact solref is set after loading, see ApplyContactSolref).
      if (const char* dir = std::getenv("PLIANT_MUJOCO_MJCF_DIR"))
        std::ofstream(fs::path(dir) / (c->scene + "-" + v.name + ".xml")) << xml;
      v.stable = true;
      v.inertia_scale = scale;
      first = std::move(r);
      model = std::move(m);
      break;
    }
  }
  if (!v.stable) return v;
  // Timing: the stable sweep run and runs - 1 more; medians of the per-run percentiles.
  std::vector<std::int64_t> p50 = {Median(first.step_ns)}, p99 = {Percentile(first.step_ns, 0.99)},
                            mx = {*std::max_element(first.step_ns.begin(), first.step_ns.end())};
  for (int i = 1; i < runs; ++i) {
    const RunResult r = RunAlong(model.get(), pliant.handle);
    p50.push_back(Median(r.step_ns));
    p99.push_back(Percentile(r.step_ns, 0.99));
    mx.push_back(*std::max_element(r.step_ns.begin(), r.step_ns.end()));
  }
  v.p50_ns = Median(p50);
  v.p99_ns = Median(p99);
  v.max_ns = Median(mx);
  v.profile = RunAlong(model.get(), pliant.handle, true).profile;
  // The clamp force: raw, and through the scene's filter (what Pliant's handle force went through).
  v.weld = Jumps(first.force);
  core::ForceFilter filter;
  std::vector<Vector3d> filtered;
  if (core::ForceFilter::Create(filter_def, &filter).ok()) {
    for (const Vector3d& f : first.force) filtered.push_back(filter.Update(f));
    v.weld_filtered = Jumps(filtered);
    for (size_t k = 0; k < filtered.size() && k < pliant.force.size(); ++k)
      v.max_diff_from_pliant_n = std::max(v.max_diff_from_pliant_n, (filtered[k] - pliant.force[k]).norm());
  }
  v.solver_iterations_mean = first.ticks > 0 ? first.solver_iter_sum / static_cast<double>(first.ticks) : 0.0;
  v.solver_iterations_max = first.solver_iter_max;
  v.contact_ticks = first.contact_ticks;
  v.max_contacts = first.max_contacts;
  v.max_constraint_rows = first.max_efc;
  v.max_body_speed = first.max_speed;
  v.max_stack_bytes = first.max_stack_bytes;
  v.warnings = first.warnings;
  return v;
}

MujocoPeerCase RunCase(const MujocoPeerScene& s, bool quick, int runs) {
  MujocoPeerCase c;
  c.scene = s.name;
  c.elements = kElements;
  const haptics::SceneSpec& spec = s.loaded->spec;
  if (spec.objects.empty()) { c.error = "scene has no objects"; return c; }
  Tube tube;
  if (!LoadTube(spec.objects[0], &tube, &c.error)) return c;
  core::RodDef def = spec.instrument.rod;
  def.elements = kElements;
  core::RodModel rod;
  const core::Status st = core::CompileRod(def, &rod);
  if (!st.ok()) { c.error = st.message(); return c; }

  const PliantRun pliant = RunPliant(s, runs, quick ? 1500 : -1);
  if (!pliant.error.empty()) { c.error = pliant.error; return c; }
  if (pliant.handle.empty()) { c.error = "Pliant's run produced no samples"; return c; }
  c.ticks = static_cast<std::int64_t>(pliant.handle.size());
  for (size_t k = 1; k < pliant.handle.size(); ++k)
    c.max_handle_speed = std::max(c.max_handle_speed, (pliant.handle[k].position_m - pliant.handle[k - 1].position_m).norm() *
                                                          spec.servo_rate_hz);
  c.pliant_p50_ns = pliant.p50_ns;
  c.pliant_p99_ns = pliant.p99_ns;
  c.pliant_max_ns = pliant.max_ns;
  c.pliant_force = Jumps(pliant.force);
  c.pliant_contact_ticks = pliant.contact_ticks;

  PeerConfig cfg;
  // No density in the rod definition: NiTi (E about 75 GPa) or steel.
  cfg.density_kg_m3 = rod.youngs_modulus_pa < 120e9 ? 6450.0 : 7900.0;
  const core::ContactMaterial& mat = spec.objects[0].material;
  cfg.contact_stiffness = mat.stiffness_n_per_m;
  cfg.contact_damping = mat.damping_n_s_per_m;
  cfg.friction = mat.mu_dynamic;
  c.contact_stiffness_n_per_m = cfg.contact_stiffness;
  c.contact_damping_n_s_per_m = cfg.contact_damping;
  c.friction = cfg.friction;
  core::ForceFilterDef filter = spec.simulation.filter;
  filter.dt_s = 1.0 / spec.servo_rate_hz;
  // Added inertia through the link density (mass and rotation) or through the hinge armature
  // (rotation only: the rod's translation keeps its real mass, so the handle's accelerations do not
  // load the clamp); pure springs (Pliant's quasi-static rod has no damping), then with
  // stiffness-proportional hinge damping b = dt k (MuJoCo's Euler integrates joint damping
  // implicitly, so it cannot destabilise).
  const double dt = 1.0 / spec.servo_rate_hz;
  for (const bool mass : {true, false}) {
    for (const double damping : {0.0, dt}) {
      c.variants.push_back(RunVariant(mass, damping, rod, tube, cfg, pliant, filter, runs, &c));
      if (!c.error.empty()) return c;
    }
  }
  return c;
}

// =============================================================================================
// 5. report
// =============================================================================================

nlohmann::json JumpsJson(const ForceJumps& j) {
  return {{"peak_n", j.peak_n}, {"jump_p99_n", j.jump_p99_n}, {"jump_max_n", j.jump_max_n}};
}

}  // namespace

bool IsMujocoPeerScene(const std::string& name) {
  return name == "canal_niti" || name == "vessel_probe" || name == "vessel_navigation";
}

MujocoPeerReport RunMujocoPeer(const std::vector<MujocoPeerScene>& scenes, bool quick) {
  void (*old_warning)(const char*) = mju_user_warning;
  void (*old_error)(const char*) = mju_user_error;
  mju_user_warning = QuietWarning;
  mju_user_error = FatalError;
  MujocoPeerReport report;
  report.mujoco_version = mj_versionString();
  report.runs = quick ? 1 : 3;
  for (const MujocoPeerScene& s : scenes) report.cases.push_back(RunCase(s, quick, report.runs));
  mju_user_warning = old_warning;
  mju_user_error = old_error;
  return report;
}

nlohmann::json MujocoPeerJson(const MujocoPeerReport& report) {
  nlohmann::json j = {{"mujoco_version", report.mujoco_version}, {"runs", report.runs}};
  j["cases"] = nlohmann::json::array();
  for (const MujocoPeerCase& c : report.cases) {
    nlohmann::json e = {{"scene", c.scene}, {"elements", c.elements}, {"ticks", c.ticks},
                        {"mujoco_bodies", c.bodies}, {"mujoco_dofs", c.dofs}, {"stave_geoms", c.stave_geoms},
                        {"inertia_floored_bodies", c.inertia_floored}, {"max_handle_speed_m_per_s", c.max_handle_speed},
                        {"contact_stiffness_n_per_m", c.contact_stiffness_n_per_m},
                        {"contact_damping_n_s_per_m", c.contact_damping_n_s_per_m}, {"friction", c.friction},
                        {"pliant", {{"p50_ns", c.pliant_p50_ns}, {"p99_ns", c.pliant_p99_ns}, {"max_ns", c.pliant_max_ns},
                                    {"contact_ticks", c.pliant_contact_ticks}, {"force", JumpsJson(c.pliant_force)}}}};
    e["mujoco"] = nlohmann::json::array();
    for (const MujocoPeerVariant& v : c.variants) {
      nlohmann::json tries = nlohmann::json::array();
      for (const MujocoStabilityTry& t : v.tries)
        tries.push_back({{"inertia_scale", t.inertia_scale}, {"stable", t.stable}, {"ticks", t.ticks},
                         {"reason", t.reason}});
      nlohmann::json ve = {{"variant", v.name}, {"scaling", v.scaling}, {"joint_damping_s", v.joint_damping_s},
                           {"stable", v.stable}, {"inertia_scale", v.inertia_scale}, {"tries", tries}};
      if (v.stable) {
        ve["step_p50_ns"] = v.p50_ns;
        ve["step_p99_ns"] = v.p99_ns;
        ve["step_max_ns"] = v.max_ns;
        ve["weld_force"] = JumpsJson(v.weld);
        ve["weld_force_filtered"] = JumpsJson(v.weld_filtered);
        ve["max_diff_from_pliant_n"] = v.max_diff_from_pliant_n;
        ve["solver_iterations_mean"] = v.solver_iterations_mean;
        ve["solver_iterations_max"] = v.solver_iterations_max;
        ve["contact_ticks"] = v.contact_ticks;
        ve["max_contacts"] = v.max_contacts;
        ve["max_constraint_rows"] = v.max_constraint_rows;
        ve["max_body_speed_m_per_s"] = v.max_body_speed;
        ve["profile_mean_us"] = {{"step", v.profile.step_us}, {"collision", v.profile.collision_us},
                                 {"make_constraint", v.profile.make_constraint_us}, {"solver", v.profile.solver_us}};
        ve["max_stack_bytes"] = v.max_stack_bytes;
        ve["warnings"] = v.warnings;
      }
      e["mujoco"].push_back(ve);
    }
    if (!c.error.empty()) e["error"] = c.error;
    j["cases"].push_back(e);
  }
  return j;
}

void PrintMujocoPeer(const MujocoPeerReport& report, std::ostream& out) {
  out << "\nMuJoCo " << report.mujoco_version << " peer (issue 13): " << kElements
      << " elements as capsule links with hinge springs k = EI/h at element midpoints, weld to a mocap "
         "handle, 1 ms Euler steps along Pliant's handle poses, tube of capsule staves; medians of "
      << report.runs << " run(s)\n";
  out << std::left << std::setw(19) << "scene" << std::setw(15) << "variant" << std::right << std::setw(8)
      << "inertia" << std::setw(10) << "p50 (us)" << std::setw(10) << "p99 (us)" << std::setw(11) << "peak (N)"
      << std::setw(13) << "jump99 (N)" << std::setw(13) << "jumpmax (N)" << std::setw(14) << "filt max (N)"
      << std::setw(9) << "iters" << "\n";
  for (const MujocoPeerCase& c : report.cases) {
    if (!c.error.empty()) { out << std::left << std::setw(19) << c.scene << "error: " << c.error << "\n"; continue; }
    out << std::left << std::setw(19) << c.scene << std::setw(15) << "Pliant" << std::right << std::setw(8) << "-"
        << std::fixed << std::setprecision(1) << std::setw(10) << c.pliant_p50_ns / 1e3 << std::setw(10)
        << c.pliant_p99_ns / 1e3 << std::setprecision(4) << std::setw(11) << c.pliant_force.peak_n << std::setw(13)
        << c.pliant_force.jump_p99_n << std::setw(13) << c.pliant_force.jump_max_n << std::setw(14)
        << c.pliant_force.jump_max_n << std::setw(9) << "-" << "\n";
    for (const MujocoPeerVariant& v : c.variants) {
      out << std::left << std::setw(19) << "" << std::setw(15) << v.name;
      if (!v.stable) {
        out << "unstable at every inertia scale up to 1e9 (last: " << (v.tries.empty() ? "" : v.tries.back().reason)
            << ")\n";
        continue;
      }
      std::ostringstream sc;
      sc << "1e" << static_cast<int>(std::lround(std::log10(v.inertia_scale)));
      out << std::right << std::setw(8) << sc.str() << std::fixed << std::setprecision(1) << std::setw(10)
          << v.p50_ns / 1e3 << std::setw(10) << v.p99_ns / 1e3 << std::setprecision(4) << std::setw(11)
          << v.weld.peak_n << std::setw(13) << v.weld.jump_p99_n << std::setw(13) << v.weld.jump_max_n
          << std::setw(14) << v.weld_filtered.jump_max_n << std::setprecision(1) << std::setw(9)
          << v.solver_iterations_mean << "\n";
    }
    out << std::left << std::setw(19) << "" << "  " << c.ticks << " ticks, MuJoCo " << c.bodies << " bodies, "
        << c.dofs << " dofs, " << c.stave_geoms << " staves; contact " << c.contact_stiffness_n_per_m
        << " N/m; handle up to " << std::setprecision(3) << c.max_handle_speed << " m/s; real inertia raised to MuJoCo's "
           "1.5e-14 kg m^2 floor on " << c.inertia_floored << " bodies\n";
    for (const MujocoPeerVariant& v : c.variants) {
      out << std::left << std::setw(19) << "" << "  " << v.name << " sweep:";
      for (const MujocoStabilityTry& t : v.tries)
        out << " 1e" << static_cast<int>(std::lround(std::log10(t.inertia_scale))) << " "
            << (t.stable ? "stable" : "diverged (" + t.reason + ")") << ";";
      if (v.stable)
        out << " mean step " << std::setprecision(1) << v.profile.step_us << " us (collision "
            << v.profile.collision_us << ", constraints " << v.profile.make_constraint_us << ", solver "
            << v.profile.solver_us << ");"
            << " fastest body " << std::setprecision(3) << v.max_body_speed << " m/s; filtered |F_mj - F_pliant| max "
            << std::setprecision(4) << v.max_diff_from_pliant_n << " N";
      for (const std::string& w : v.warnings) out << " [" << w << "]";
      out << "\n";
    }
  }
  out << "(jump = |F_k - F_{k-1}| of the handle force per 1 ms tick; Pliant's force is after its filter, "
         "MuJoCo's weld force raw, 'filt max' the largest jump of MuJoCo's through the same filter)\n";
}

int RunMujocoBench(bool json, bool quick, std::ostream& out) {
  const fs::path assets(PLIANT_SOURCE_ASSET_DIR);
  std::vector<std::string> names = {"canal_niti", "vessel_probe", "vessel_navigation"};
  std::vector<std::unique_ptr<haptics::LoadedScene>> loaded;
  std::vector<std::unique_ptr<haptics::StylusScript>> scripts;
  std::vector<MujocoPeerScene> scenes;
  for (const std::string& n : names) {
    haptics::SceneSpec spec;
    core::Status st = haptics::ParseSceneFile((assets / "scenes" / (n + ".json")).string(), &spec);
    if (!st.ok()) { std::cerr << "pliant_bench mujoco: " << st.message() << "\n"; return 2; }
    fs::path script = assets / "scripts" / (n + ".json");
    if (!fs::exists(script)) script = assets / "scripts" / (n + "-good.json");
    auto sc = std::make_unique<haptics::StylusScript>();
    st = haptics::ParseStylusScriptFile(script.string(), sc.get());
    if (!st.ok()) { std::cerr << "pliant_bench mujoco: " << st.message() << "\n"; return 2; }
    auto ls = std::make_unique<haptics::LoadedScene>();
    st = haptics::LoadScene(spec, ls.get());
    if (!st.ok()) { std::cerr << "pliant_bench mujoco: " << st.message() << "\n"; return 2; }
    scenes.push_back({spec.name, ls.get(), sc.get()});
    loaded.push_back(std::move(ls));
    scripts.push_back(std::move(sc));
  }
  const MujocoPeerReport report = RunMujocoPeer(scenes, quick);
  if (json) {
    out << MujocoPeerJson(report).dump(2) << "\n";
  } else {
    PrintMujocoPeer(report, out);
  }
  return 0;
}

}  // namespace pliant::bench
