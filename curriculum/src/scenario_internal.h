#pragma once
// Private helpers of scenario.cpp, visible to its tests.

#include <vector>

#include "pliant/core/triangle_mesh.h"

namespace pliant::curriculum::internal {

/// Carries per-triangle labels from `labelled` (labels[t] for its triangle t, num_triangles
/// entries) onto the triangles of `target` (same frame and units): each target triangle takes the
/// label of the labelled triangle nearest to its centroid (exact point-triangle distance through a
/// TriangleBvh over `labelled`; ties go to the first in tree order). Writes target.num_triangles()
/// labels to `out` and returns -1; when a centroid is farther than `max_distance_m` from
/// `labelled`, returns that target triangle's index and leaves `out` unspecified. Allocates.
int CarryTriangleLabels(const core::TriangleMesh& labelled, const std::vector<int>& labels,
                        const core::TriangleMesh& target, double max_distance_m,
                        std::vector<int>* out);

}  // namespace pliant::curriculum::internal
