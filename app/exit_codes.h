#pragma once
/// \file exit_codes.h
/// Exit codes of every `pliant` subcommand.

namespace pliant::app {

inline constexpr int kExitOk = 0;           ///< success.
inline constexpr int kExitInternal = 1;     ///< an unexpected internal error (a bug).
inline constexpr int kExitBadInput = 2;     ///< bad command line, unreadable or invalid input file.
inline constexpr int kExitSolveFailed = 3;  ///< valid input, but the solver did not converge.
inline constexpr int kExitDeviceUnavailable = 4;  ///< the haptic device is not built in or not answering.

}  // namespace pliant::app
