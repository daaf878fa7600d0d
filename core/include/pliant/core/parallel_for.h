#pragma once
/// \file parallel_for.h
/// How core code that is worth splitting (a distance-field bake) lets its caller run the pieces
/// on threads: core itself starts none (DESIGN: no threads in core). The caller passes a function
/// that runs work items 0..count-1, each exactly once, in any order and possibly at the same time,
/// and returns once all have finished (as Box2D's b2EnqueueTaskCallback lets the application
/// bring its own task system). The items write only their own outputs, so the result does not
/// depend on the order or the number of threads.

#include <functional>

namespace pliant::core {

/// Runs item(0) .. item(count - 1) and returns when all are done. An empty function means: in
/// order, on the calling thread.
using ParallelFor = std::function<void(int count, const std::function<void(int item)>& item)>;

/// Runs the items with `parallel_for`, or in order when it is empty.
inline void RunItems(const ParallelFor& parallel_for, int count, const std::function<void(int)>& item) {
  if (parallel_for) {
    parallel_for(count, item);
  } else {
    for (int i = 0; i < count; ++i) item(i);
  }
}

}  // namespace pliant::core
