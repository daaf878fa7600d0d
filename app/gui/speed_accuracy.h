#pragma once
/// \file speed_accuracy.h
/// The measurement behind the instructor's speed/accuracy panel: for one scene (its instrument and
/// anatomy) every model option the scenario editor can apply (elements, linear or co-rotational,
/// the co-rotational tangent's refactor interval; collision interval and Newton iterations as the
/// scene has them) is run over the same stylus poses in virtual time, and its measured tick cost
/// (wall time on this machine) is set against its force error versus the scene's converged
/// reference.
///
/// Method: `pliant tune`'s (app/tune.h), with the same reference and the same numbers: the
/// reference is co-rotational, full collision and re-factoring every tick, its elements doubled
/// from the scene's until the force changes by less than 1 %; it runs the script on the scripted
/// device recording every tick's pose and force (before safety); every option replays those
/// poses (hold interpolation) and its force is compared tick by tick; errors are relative to the
/// reference's rms force; an option whose force leaves the physical bound (PhysicalForceBound)
/// is flagged, not plotted. The reference's own replay reproduces its force exactly (zero error,
/// asserted by the tests): a non-zero value there is non-determinism, shown, not hidden.
///
/// Without a script (a scene just imported) a standard probe is used: the stylus, upright, lowers
/// the instrument's lowest rest node onto the highest vertex of the anatomy from 3 mm above at
/// 10 mm/s, presses to 0.3 N, holds 0.5 s and lifts (StandardProbeScript). The measurement is
/// short (a few thousand ticks per option) so the panel and its test take seconds. Not in the tick;
/// allocates; runs on a worker thread in the app.

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "pliant/core/status.h"
#include "pliant/core/tool_step.h"
#include "pliant/haptics/scene.h"
#include "pliant/haptics/stylus_script.h"
#include "tune.h"

namespace pliant::app::gui {

/// One model option of the panel: `pliant tune`'s option (elements, model, refactor_every,
/// collide_every, newton_iterations).
using ModelOption = app::TuneOption;
/// One row of the panel: `pliant tune`'s row (tick cost, relative and absolute force errors, the
/// physical bound, reference/current/Pareto/chosen flags).
using SpeedAccuracyRow = app::TuneRow;
/// The panel's table: `pliant tune`'s result (the reference with its convergence, the rows, the
/// front, the choice for the scene's target); `script` says what drove it ("script: SOURCE" or
/// "standard probe").
using SpeedAccuracyResult = app::TuneResult;
using app::MinimumElements;

/// The options the panel offers: four element counts, each linear and co-rotational with
/// refactor_every 1, 5, 20 (16 options), all with `collide_every` and `newton_iterations` (the
/// scene's: the editor applies elements, model and refactor_every only). The counts are 5, 10,
/// 20, 40 for a rod that compiles with 5 elements; for a rod that needs more (a bent polyline
/// needs one element per segment: the explorer's 16) the first four of `min_elements`, 5, 10, 20,
/// 40, 80 that are >= min_elements.
std::vector<ModelOption> StandardModelOptions(int min_elements = 1, int collide_every = 1,
                                              int newton_iterations = 2);

/// What to measure.
struct SpeedAccuracyOptions {
  /// Empty: StandardModelOptions(MinimumElements(the scene's rod), the scene's collide_every and
  /// newton_iterations). The converged reference is added as the last row.
  std::vector<ModelOption> options;
  /// The stylus script (e.g. the scenario's good script); null: StandardProbeScript of the scene.
  const haptics::StylusScript* script = nullptr;
  std::int64_t max_ticks = 2000;         ///< ticks of the reference run (and so of every replay), >= 1.
  int runs = 1;                          ///< replays per option; the cost is the median of their p50s, >= 1.
};

/// The standard probe of `scene` (see the file comment). Fails when the scene has no triangles or
/// the instrument does not compile.
core::Status StandardProbeScript(const haptics::LoadedScene& scene, haptics::StylusScript* out);

/// Measures every option (see the file comment; app::MeasureTune). `progress` (may be empty) gets
/// the fraction done; `cancel` (may be null) stops between runs (the result then holds the rows
/// done, and the status says cancelled). Fails when the reference fails (no contact, diverged at
/// its first level); a failing option fills its row's error. Never throws.
core::Status MeasureSpeedAccuracy(const haptics::LoadedScene& scene,
                                  const SpeedAccuracyOptions& options, SpeedAccuracyResult* out,
                                  const std::function<void(double)>& progress = {},
                                  const std::atomic<bool>* cancel = nullptr);

}  // namespace pliant::app::gui
