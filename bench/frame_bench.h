#pragma once
/// \file frame_bench.h
/// `pliant_bench frame`: the training app's frame time on the default scene at 1280x800 (the 3D
/// view of the scene with the live rod, inside an ImGui frame like the trainee screen's) and the
/// real-time servo loop's period jitter without and with that rendering. Needs a display (under
/// Xvfb: Mesa llvmpipe); without one it says so and exits 0.

#include <iosfwd>

namespace pliant::bench {

/// Runs the frame benchmark and prints the table (or one JSON object with `json`) to `out`.
/// `quick`: one repeat of 1 s per phase (default: 3 repeats of 5 s). Returns the exit code.
int RunFrameBench(bool json, bool quick, std::ostream& out, bool long_phases = false);

}  // namespace pliant::bench
