#include "pliant/haptics/live_run.h"

#include <algorithm>

namespace pliant::haptics {

void FillShapeFrame(std::int64_t tick, const core::Pose& handle, const core::RodSolution& rod,
                    RodShapeFrame* frame) noexcept {
  frame->tick = tick;
  frame->handle = handle;
  const int nodes = static_cast<int>(rod.node_position_m.size());
  if (nodes <= kMaxShapeNodes) {
    for (int i = 0; i < nodes; ++i) frame->node_position_m[i] = rod.node_position_m[i];
    frame->num_nodes = nodes;
    return;
  }
  // Every k-th node, then the tip.
  const int k = (nodes - 1 + kMaxShapeNodes - 2) / (kMaxShapeNodes - 1);
  int n = 0;
  for (int i = 0; i < nodes - 1 && n < kMaxShapeNodes - 1; i += k) frame->node_position_m[n++] = rod.node_position_m[i];
  frame->node_position_m[n++] = rod.node_position_m[nodes - 1];
  frame->num_nodes = n;
}

}  // namespace pliant::haptics
