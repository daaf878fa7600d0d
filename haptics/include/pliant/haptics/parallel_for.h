#pragma once
/// \file parallel_for.h
/// The threads behind core::ParallelFor (core starts none): the work items of a core call that
/// splits (a distance-field bake) run on the machine's cores. Not for the 1 kHz tick.

#include "pliant/core/parallel_for.h"

namespace pliant::haptics {

/// Runs the items on min(hardware threads, 8) threads, the calling one included, each taking the
/// next item in turn, and returns when all are done; an exception thrown by an item is rethrown
/// here after every thread has stopped. One thread (or a failure to start another): in order on
/// the calling thread. Threads are started per call: for calls that take milliseconds or more.
core::ParallelFor MachineThreads();

}  // namespace pliant::haptics
