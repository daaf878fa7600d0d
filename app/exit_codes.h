#pragma once
/// \file exit_codes.h
/// Exit codes of every `pliant` subcommand.

namespace pliant::app {

inline constexpr int kExitOk = 0;           ///< success.
inline constexpr int kExitInternal = 1;     ///< an unexpected internal error (a bug).
inline constexpr int kExitBadInput = 2;     ///< bad command line, unreadable or invalid input file.
inline constexpr int kExitSolveFailed = 3;  ///< valid input, but the solver did not converge.
inline constexpr int kExitDeviceUnavailable = 4;  ///< the haptic device is not built in or not answering.
/// A run ended by SIGINT or SIGTERM exits 128 + the signal's number (130, 143), as a shell reports
/// a process the signal killed; its session is closed as aborted with its ticks first.
inline constexpr int kExitSignalBase = 128;

}  // namespace pliant::app
