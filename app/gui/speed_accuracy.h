#pragma once
/// \file speed_accuracy.h
/// The measurement behind the instructor's speed/accuracy panel: for one scene (its instrument and
/// anatomy) every model option (elements, linear or co-rotational, the co-rotational tangent's
/// refactor interval) is run over the same stylus poses in virtual time, and its measured tick cost
/// (wall time on this machine) is set against its force error versus a reference option (the
/// finest co-rotational one: the most elements, re-factored every iteration).
///
/// Method (as `pliant_bench tick`'s budget study, bench/tick_bench.cpp): the reference option runs
/// the script on the scripted device and records every tick's stylus pose and force (the force
/// before safety, ServoSample::client_force_n); then every option, the reference included, replays
/// those poses (ReplayDevice, hold interpolation: the recorded pose bit for bit at each tick) and
/// its force is compared tick by tick. Replaying, not re-running the script, keeps the input the
/// same: a press closes a loop on the force, so a re-run of a stiffer model would move the stylus
/// elsewhere and the error would mix the two. The reference's own replay must reproduce its force
/// exactly (zero error): a non-zero value there is non-determinism, shown, not hidden.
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

namespace pliant::app::gui {

/// One model option of the panel.
struct ModelOption {
  int elements = 10;                                  ///< rod elements, >= 1.
  core::ToolModelKind model = core::ToolModelKind::kLinear;
  int refactor_every = 1;                             ///< co-rotational only (1 for linear), >= 1.
  bool operator==(const ModelOption& o) const {
    return elements == o.elements && model == o.model && refactor_every == o.refactor_every;
  }
};

/// The options the panel offers: four element counts, each linear and co-rotational with
/// refactor_every 1, 5, 20 (16 options); the reference (the most elements, co-rotational, 1) is
/// among them. The counts are 5, 10, 20, 40 for a rod that compiles with 5 elements; for a rod that
/// needs more (a bent polyline needs one element per segment: the explorer's 16) the first four of
/// `min_elements`, 5, 10, 20, 40, 80 that are >= min_elements.
std::vector<ModelOption> StandardModelOptions(int min_elements = 1);

/// The fewest elements `rod` compiles with (core::CompileRod), 1..kMaxRodElements; 0 when none.
int MinimumElements(const core::RodDef& rod);

/// The reference of `options`: the co-rotational option with the most elements and the smallest
/// refactor interval (added by MeasureSpeedAccuracy when absent).
ModelOption ReferenceOption(const std::vector<ModelOption>& options);

/// What to measure.
struct SpeedAccuracyOptions {
  std::vector<ModelOption> options;      ///< empty: StandardModelOptions(MinimumElements(the scene's rod)).
  /// The stylus script (e.g. the scenario's good script); null: StandardProbeScript of the scene.
  const haptics::StylusScript* script = nullptr;
  std::int64_t max_ticks = 2000;         ///< ticks of the reference run (and so of every replay), >= 1.
  int runs = 1;                          ///< replays per option; the cost is the median of their p50s, >= 1.
};

/// One row of the panel.
struct SpeedAccuracyRow {
  ModelOption option;
  bool reference = false;             ///< this is the reference option.
  std::int64_t tick_cost_p50_ns = 0;  ///< median tick cost (wall time, this machine) (ns).
  std::int64_t tick_cost_p99_ns = 0;  ///< (ns).
  double fraction_of_tick = 0.0;      ///< p50 / servo period.
  double force_error_n = 0.0;         ///< rms over ticks of |F - F_reference| (N).
  double max_force_error_n = 0.0;     ///< largest |F - F_reference| (N).
  std::string error;                  ///< the run failed (this message), other fields unset.
};

/// The panel's table.
struct SpeedAccuracyResult {
  std::vector<SpeedAccuracyRow> rows;  ///< in the order of the options (the reference added last if absent).
  int reference_row = -1;
  std::int64_t ticks = 0;              ///< ticks compared per option.
  double rate_hz = 1000.0;             ///< the scene's servo rate.
  double reference_peak_force_n = 0.0; ///< largest reference |F| (N): the scale of the errors.
  std::int64_t reference_contact_ticks = 0;  ///< ticks with contact in the reference run.
  std::string probe;                   ///< "script: SOURCE" or "standard probe".
};

/// The standard probe of `scene` (see the file comment). Fails when the scene has no triangles or
/// the instrument does not compile.
core::Status StandardProbeScript(const haptics::LoadedScene& scene, haptics::StylusScript* out);

/// Measures every option (see the file comment). `progress` (may be empty) gets the fraction done;
/// `cancel` (may be null) stops between options (the result then holds the rows done, and the
/// status says cancelled). Fails when the reference run fails; a failing option fills its row's
/// error. Never throws.
core::Status MeasureSpeedAccuracy(const haptics::LoadedScene& scene,
                                  const SpeedAccuracyOptions& options, SpeedAccuracyResult* out,
                                  const std::function<void(double)>& progress = {},
                                  const std::atomic<bool>* cancel = nullptr);

}  // namespace pliant::app::gui
