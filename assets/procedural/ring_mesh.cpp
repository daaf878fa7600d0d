#include "procedural/ring_mesh.h"

#include <algorithm>
#include <cstdint>
#include <string>
#include <unordered_map>
#include <utility>

namespace pliant::assets {

using core::Status;

void RingMeshBuilder::StartPole(const Eigen::Vector3d& pole_m) {
  has_start_ = true;
  start_m_ = pole_m;
}

void RingMeshBuilder::AddRing(const std::vector<Eigen::Vector3d>& ring_m, int label) {
  if (static_cast<int>(ring_m.size()) != ring_size_) bad_ring_ = true;
  points_.insert(points_.end(), ring_m.begin(), ring_m.end());
  ring_labels_.push_back(label);
}

void RingMeshBuilder::EndPole(const Eigen::Vector3d& pole_m, int label) {
  has_end_ = true;
  end_m_ = pole_m;
  end_label_ = label;
}

void RingMeshBuilder::CloseCycle(int label) {
  cyclic_ = true;
  cycle_label_ = label;
}

Status RingMeshBuilder::Build(core::TriangleMesh* mesh, std::vector<int>* labels) const {
  const int n = ring_size_;
  const int rings = num_rings();
  // The stack must be closed: two poles, or a cycle without poles.
  if (n < 3) return Status::Error("ring mesh: ring_size must be >= 3 (got " + std::to_string(n) + ")");
  if (bad_ring_) return Status::Error("ring mesh: every ring must hold ring_size points");
  if (rings < 1 || (cyclic_ && (has_start_ || has_end_ || rings < 2)) ||
      (!cyclic_ && !(has_start_ && has_end_))) {
    return Status::Error("ring mesh: the stack must be closed by two poles or by a cycle");
  }
  std::vector<Eigen::Vector3d> vertices = points_;
  std::vector<Eigen::Vector3i> triangles;
  std::vector<int> tri_labels;
  triangles.reserve(static_cast<size_t>(2 * n * (rings + 1)));
  auto id = [n](int ring, int j) { return ring * n + (j % n); };
  // Start fan: pole, ring 0 at j + 1, ring 0 at j (normal = ring tangent x stack direction).
  if (has_start_) {
    const int pole = static_cast<int>(vertices.size());
    vertices.push_back(start_m_);
    for (int j = 0; j < n; ++j) {
      triangles.emplace_back(pole, id(0, j + 1), id(0, j));
      tri_labels.push_back(ring_labels_[0]);
    }
  }
  // Bands: quad (a_j, a_j+1, b_j+1, b_j) split along a_j - b_j+1.
  const int bands = cyclic_ ? rings : rings - 1;
  for (int k = 0; k < bands; ++k) {
    const int a = k, b = (k + 1) % rings;
    const int label = (k + 1 < rings) ? ring_labels_[k + 1] : cycle_label_;
    for (int j = 0; j < n; ++j) {
      triangles.emplace_back(id(a, j), id(a, j + 1), id(b, j + 1));
      triangles.emplace_back(id(a, j), id(b, j + 1), id(b, j));
      tri_labels.push_back(label);
      tri_labels.push_back(label);
    }
  }
  // End fan: last ring at j, at j + 1, pole.
  if (has_end_) {
    const int pole = static_cast<int>(vertices.size());
    vertices.push_back(end_m_);
    for (int j = 0; j < n; ++j) {
      triangles.emplace_back(id(rings - 1, j), id(rings - 1, j + 1), pole);
      tri_labels.push_back(end_label_);
    }
  }
  const Status status = core::MakeTriangleMesh(std::move(vertices), std::move(triangles), mesh);
  if (!status.ok()) return Status::Error("ring mesh: " + status.message());
  if (labels != nullptr) *labels = std::move(tri_labels);
  return Status::Ok();
}

MeshTopology ComputeMeshTopology(const core::TriangleMesh& mesh) {
  // Count each directed edge; an undirected edge is fine when it is used once each way.
  std::unordered_map<std::uint64_t, int> directed;
  directed.reserve(mesh.triangles.size() * 3);
  auto key = [](int from, int to) {
    return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(from)) << 32) |
           static_cast<std::uint32_t>(to);
  };
  for (const Eigen::Vector3i& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) ++directed[key(t[k], t[(k + 1) % 3])];
  }
  MeshTopology topo;
  for (const auto& [edge, count] : directed) {
    const int from = static_cast<int>(edge >> 32);
    const int to = static_cast<int>(edge & 0xffffffffu);
    const auto reverse = directed.find(key(to, from));
    const int back = reverse == directed.end() ? 0 : reverse->second;
    // Visit each undirected edge once, from its smaller endpoint (or alone if only one way).
    if (back > 0 && from > to) continue;
    ++topo.edges;
    const int uses = count + back;
    if (uses == 1) {
      ++topo.boundary_edges;
    } else if (uses > 2) {
      ++topo.nonmanifold_edges;
    } else if (count != 1 || back != 1) {
      ++topo.misoriented_edges;
    }
  }
  return topo;
}

double SignedVolume(const core::TriangleMesh& mesh) {
  // Divergence theorem: V = sum over faces of a . (b x c) / 6.
  double volume = 0.0;
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const Eigen::Vector3d& a = mesh.vertices_m[t[0]];
    const Eigen::Vector3d& b = mesh.vertices_m[t[1]];
    const Eigen::Vector3d& c = mesh.vertices_m[t[2]];
    volume += a.dot(b.cross(c)) / 6.0;
  }
  return volume;
}

}  // namespace pliant::assets
