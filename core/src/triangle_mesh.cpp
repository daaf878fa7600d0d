#include "pliant/core/triangle_mesh.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <utility>

namespace pliant::core {

Status ValidateTriangleMesh(const TriangleMesh& mesh) {
  // Non-empty.
  if (mesh.triangles.empty()) {
    return Status::Error("triangle mesh: \"triangles\" must hold >= 1 triangle (got 0)");
  }
  // Finite vertices.
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    if (!mesh.vertices_m[v].allFinite()) {
      return Status::Error("triangle mesh: vertex " + std::to_string(v) + " must be finite");
    }
  }
  const int nv = mesh.num_vertices();
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    const Eigen::Vector3i& tri = mesh.triangles[t];
    // Indices in range and distinct.
    for (int k = 0; k < 3; ++k) {
      if (tri[k] < 0 || tri[k] >= nv) {
        return Status::Error("triangle mesh: triangle " + std::to_string(t) + " index " +
                             std::to_string(tri[k]) + " must be in [0, " + std::to_string(nv) +
                             ")");
      }
    }
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[2] == tri[0]) {
      return Status::Error("triangle mesh: triangle " + std::to_string(t) +
                           " is degenerate (repeated vertex index)");
    }
    // Positive area relative to the triangle's own scale.
    const Eigen::Vector3d& a = mesh.vertices_m[tri[0]];
    const Eigen::Vector3d& b = mesh.vertices_m[tri[1]];
    const Eigen::Vector3d& c = mesh.vertices_m[tri[2]];
    const double longest2 =
        std::max({(b - a).squaredNorm(), (c - b).squaredNorm(), (a - c).squaredNorm()});
    const double twice_area = (b - a).cross(c - a).norm();
    if (!(twice_area > 1e-14 * longest2)) {
      return Status::Error("triangle mesh: triangle " + std::to_string(t) +
                           " is degenerate (zero area)");
    }
  }
  return Status::Ok();
}

namespace {

// Face normals, and per vertex the sum of its faces' normals weighted by the corner angles (the
// pseudo-normal before normalisation) and, when `angle_sums` is not null, the sum of those angles.
void AccumulateAngleWeightedNormals(const TriangleMesh& mesh,
                                    std::vector<Eigen::Vector3d>* face_normals,
                                    std::vector<Eigen::Vector3d>* vertex_sums,
                                    std::vector<double>* angle_sums) {
  const int nt = mesh.num_triangles();
  face_normals->assign(nt, Eigen::Vector3d::Zero());
  vertex_sums->assign(mesh.num_vertices(), Eigen::Vector3d::Zero());
  if (angle_sums != nullptr) angle_sums->assign(mesh.num_vertices(), 0.0);
  for (int t = 0; t < nt; ++t) {
    const Eigen::Vector3i& tri = mesh.triangles[t];
    const Eigen::Vector3d p[3] = {mesh.vertices_m[tri[0]], mesh.vertices_m[tri[1]],
                                  mesh.vertices_m[tri[2]]};
    const Eigen::Vector3d n = (p[1] - p[0]).cross(p[2] - p[0]).normalized();
    (*face_normals)[t] = n;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d u = p[(k + 1) % 3] - p[k];
      const Eigen::Vector3d w = p[(k + 2) % 3] - p[k];
      // atan2(|u x w|, u . w) is accurate for all angles, unlike acos of the normalised dot.
      const double angle = std::atan2(u.cross(w).norm(), u.dot(w));
      (*vertex_sums)[tri[k]] += angle * n;
      if (angle_sums != nullptr) (*angle_sums)[tri[k]] += angle;
    }
  }
}

}  // namespace

void ComputeMeshNormals(TriangleMesh* mesh) {
  const int nt = mesh->num_triangles();
  mesh->edge_normals.assign(3 * static_cast<size_t>(nt), Eigen::Vector3d::Zero());

  // Face normals; vertex pseudo-normals accumulate the face normal weighted by the corner angle.
  AccumulateAngleWeightedNormals(*mesh, &mesh->face_normals, &mesh->vertex_normals, nullptr);
  for (auto& n : mesh->vertex_normals) {
    const double len = n.norm();
    if (len > 0.0) n /= len;
  }

  // Edge pseudo-normals: sort the directed corner edges by their undirected key so that the faces
  // sharing an edge are adjacent, then give every face of a run the normalised sum (each face of an
  // edge has incidence angle pi, so the angle weights are equal).
  std::vector<std::pair<std::uint64_t, int>> keyed(3 * static_cast<size_t>(nt));
  for (int t = 0; t < nt; ++t) {
    for (int k = 0; k < 3; ++k) {
      const std::uint64_t i = static_cast<std::uint32_t>(mesh->triangles[t][k]);
      const std::uint64_t j = static_cast<std::uint32_t>(mesh->triangles[t][(k + 1) % 3]);
      keyed[3 * t + k] = {(std::min(i, j) << 32) | std::max(i, j), 3 * t + k};
    }
  }
  std::sort(keyed.begin(), keyed.end());
  for (size_t begin = 0; begin < keyed.size();) {
    size_t end = begin + 1;
    while (end < keyed.size() && keyed[end].first == keyed[begin].first) ++end;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (size_t e = begin; e < end; ++e) sum += mesh->face_normals[keyed[e].second / 3];
    const double len = sum.norm();
    for (size_t e = begin; e < end; ++e) {
      // Two opposite faces (a zero-thickness sheet) cancel: fall back to the face's own normal.
      mesh->edge_normals[keyed[e].second] =
          len > 1e-12 ? Eigen::Vector3d(sum / len) : mesh->face_normals[keyed[e].second / 3];
    }
    begin = end;
  }
}

Status CheckMeshThickness(const TriangleMesh& mesh) {
  // The angle-weighted sum of the face normals at each vertex against the sum of its angles: a
  // ratio below kThinRatio means the faces cancel. A cone of half-angle t has ratio sin t, so the
  // bound stands for a spike of 6e-5 degrees; no anatomy has one.
  constexpr double kThinRatio = 1e-6;
  const std::size_t nv = mesh.vertices_m.size();
  std::vector<Eigen::Vector3d> faces, sum;
  std::vector<double> total;
  AccumulateAngleWeightedNormals(mesh, &faces, &sum, &total);
  int flat = 0;
  std::size_t first = 0;
  for (std::size_t v = 0; v < nv; ++v) {
    if (total[v] > 0.0 && !(sum[v].norm() > kThinRatio * total[v])) {
      if (flat == 0) first = v;
      ++flat;
    }
  }
  if (flat == 0) return Status::Ok();
  const Eigen::Vector3d& p = mesh.vertices_m[first];
  char at[96];
  std::snprintf(at, sizeof(at), "(%.6g, %.6g, %.6g)", p.x(), p.y(), p.z());
  return Status::Error("the mesh has no thickness at " + std::to_string(flat) + " of its " +
                       std::to_string(nv) + " vertices, the first at " + at +
                       " m: faces of opposite sides lie on each other there (a flattened or "
                       "zero-thickness mesh), so inside and outside are undefined; give a solid "
                       "or a one-sided sheet");
}

Status MakeTriangleMesh(std::vector<Eigen::Vector3d> vertices_m,
                        std::vector<Eigen::Vector3i> triangles, TriangleMesh* mesh) {
  mesh->vertices_m = std::move(vertices_m);
  mesh->triangles = std::move(triangles);
  Status s = ValidateTriangleMesh(*mesh);
  if (!s.ok()) return s;
  ComputeMeshNormals(mesh);
  return Status::Ok();
}

}  // namespace pliant::core
