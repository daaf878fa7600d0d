#pragma once
// Procedural test meshes, generated in code (no files): an icosphere, a flat grid in z = 0 and an
// axis-aligned box; and a straight rod's capsules. Shared by the collision tests.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>
#include <vector>

#include "pliant/core/rod_collision.h"
#include "pliant/core/triangle_mesh.h"

namespace pliant::core::test {

// Icosphere: the icosahedron subdivided `subdivisions` times, projected onto the sphere.
inline TriangleMesh Icosphere(int subdivisions, double radius) {
  const double g = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, g, 0}, {1, g, 0},  {-1, -g, 0}, {1, -g, 0},
                                    {0, -1, g}, {0, 1, g},  {0, -1, -g}, {0, 1, -g},
                                    {g, 0, -1}, {g, 0, 1},  {-g, 0, -1}, {-g, 0, 1}};
  std::vector<Eigen::Vector3i> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& p : v) p.normalize();
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int i, int j) {
      const auto key = std::make_pair(std::min(i, j), std::max(i, j));
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[i] + v[j]).normalized());
      mid[key] = static_cast<int>(v.size()) - 1;
      return static_cast<int>(v.size()) - 1;
    };
    std::vector<Eigen::Vector3i> next;
    for (const auto& t : f) {
      const int a = midpoint(t[0], t[1]), b = midpoint(t[1], t[2]), c = midpoint(t[2], t[0]);
      next.push_back({t[0], a, c});
      next.push_back({t[1], b, a});
      next.push_back({t[2], c, b});
      next.push_back({a, b, c});
    }
    f = next;
  }
  for (auto& p : v) p *= radius;
  TriangleMesh mesh;
  EXPECT_TRUE(MakeTriangleMesh(v, f, &mesh).ok());
  return mesh;
}

// n x n squares of side h in z = 0 from the origin, two triangles each, normals +z.
inline TriangleMesh FlatGrid(int n, double h) {
  std::vector<Eigen::Vector3d> v;
  std::vector<Eigen::Vector3i> f;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) v.emplace_back(i * h, j * h, 0.0);
  auto id = [n](int i, int j) { return j * (n + 1) + i; };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      f.emplace_back(id(i, j), id(i + 1, j), id(i + 1, j + 1));
      f.emplace_back(id(i, j), id(i + 1, j + 1), id(i, j + 1));
    }
  TriangleMesh mesh;
  EXPECT_TRUE(MakeTriangleMesh(v, f, &mesh).ok());
  return mesh;
}

// Axis-aligned box [-hx, hx] x [-hy, hy] x [-hz, hz], 12 outward triangles.
inline TriangleMesh Box(const Eigen::Vector3d& half) {
  std::vector<Eigen::Vector3d> v;
  for (int k = 0; k < 8; ++k)
    v.emplace_back((k & 1 ? 1 : -1) * half.x(), (k & 2 ? 1 : -1) * half.y(),
                   (k & 4 ? 1 : -1) * half.z());
  std::vector<Eigen::Vector3i> f = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6},
                                    {0, 1, 5}, {0, 5, 4}, {2, 6, 7}, {2, 7, 3},
                                    {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  TriangleMesh mesh;
  EXPECT_TRUE(MakeTriangleMesh(v, f, &mesh).ok());
  return mesh;
}

// The capsules of a straight rod of `n` elements from a to b with constant radius r (m).
inline RodCapsules StraightRod(const Eigen::Vector3d& a, const Eigen::Vector3d& b, int n, double r) {
  RodCapsules rod;
  for (int i = 0; i <= n; ++i) {
    rod.node_position_m.push_back(a + (static_cast<double>(i) / n) * (b - a));
    rod.node_arc_length_m.push_back((static_cast<double>(i) / n) * (b - a).norm());
  }
  rod.radius_a_m.assign(n, r);
  rod.radius_b_m.assign(n, r);
  return rod;
}

}  // namespace pliant::core::test
