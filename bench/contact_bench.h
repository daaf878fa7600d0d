#pragma once
/// \file contact_bench.h
/// `pliant_bench contact`: rod-mesh collision and contact per tick against meshes of 10k, 100k and
/// 1M triangles, side by side with CGAL's AABB tree and FCL in the same run (docs/PERFORMANCE.md).
///
/// Design note. The meshes are one closed, bumpy torus of tooth scale (R = 10 mm, r = 4 mm,
/// 0.2 mm bumps) tessellated to exactly 2 n m triangles, so only the triangle count changes
/// between sizes. Every case cycles through the same 64 query segments spread over the torus, so a
/// query never hits a warm single spot: element-sized (1 mm) segments whose end is 0.2 mm off the
/// surface, rising at 30 degrees (an explorer touching with its tip); the `_parallel` cases use
/// segments lying along the surface at 0.2 mm, the worst case of an exact closest-point search. Pliant's capsule query uses radius 0.25 mm (0.05 mm deep:
/// a contact); FCL, whose distance query stops at "overlap" for intersecting shapes, gets the same
/// axis with radius 0.15 mm (0.05 mm gap); CGAL gets the bare segment (and its midpoint for the
/// native point query). A setup check compares every peer's distance with Pliant's before timing.

#include <Eigen/Core>
#include <vector>

#include "pliant/core/rod_collision.h"
#include "rod_bench.h"

namespace pliant::bench {

/// Triangle counts of the full run and of `--quick`.
inline const std::vector<int> kContactTriangles = {10000, 100000, 1000000};
inline const std::vector<int> kQuickContactTriangles = {10000, 100000};

/// One benchmark mesh with its BVH and the query segments.
struct ContactScene {
  int triangles = 0;
  core::CollisionBody body;  ///< the mesh, its BVH and bounding sphere (object frame = world).
  std::vector<Eigen::Vector3d> segment_a_m, segment_b_m;  ///< (128) tilted, then parallel (m).
  std::vector<Eigen::Vector3d> surface_normal;            ///< (64) outward normal at each.
};

/// The bumpy torus with `triangles` (one of kContactTriangles) triangles and its queries, its BVH
/// built with leaves of at most `leaf_triangles` triangles.
bool MakeContactScene(int triangles, ContactScene* scene, std::string* error,
                      int leaf_triangles = core::TriangleBvh::kDefaultLeafTriangles);

/// Leaf sizes measured at 100k triangles besides the default (cases named *_leaf<N>).
inline const std::vector<int> kLeafSizes = {1, 2, 4, 8};

/// A ratio check of the contact benchmark: setup distance agreement of a peer with Pliant.
struct DistanceCheck {
  std::string name;
  int triangles = 0;
  double max_abs_difference_m = 0.0;  ///< over the 64 segments.
};

/// Registers every contact case (the whole rod's tick as rod_contact_tick) for `triangles` and appends the cases and setup checks.
void RegisterContactCases(const std::vector<int>& triangles, std::vector<CaseInfo>* cases,
                          std::vector<DistanceCheck>* checks);

}  // namespace pliant::bench
