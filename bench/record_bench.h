#pragma once
/// \file record_bench.h
/// `pliant_bench record`: the trainee database's recording path (docs/PERFORMANCE.md): sustained
/// insert rate of recording chunks (target >= 100 000 ticks/s, 100x real time), the recorder
/// thread's CPU share while a 1 kHz session records (target <= 2 % of a core), and the servo's
/// period jitter in real time with and without recording.

#include <iosfwd>

namespace pliant::bench {

/// Runs the record benchmark and prints the table (or one JSON object with `json`) to `out`.
/// `quick`: short runs for the smoke test. Returns the exit code.
int RunRecordBench(bool json, bool quick, std::ostream& out);

}  // namespace pliant::bench
