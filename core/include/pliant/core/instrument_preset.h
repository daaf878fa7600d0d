#pragma once
/// \file instrument_preset.h
/// The instruments a scene (or `pliant replay --instrument`) names by preset: real dental and
/// surgical instruments as rods, with the sources of their dimensions and materials. Every preset's
/// rod lies in the handle frame with the clamp at the origin and the working end toward -z (the
/// OpenHaptics stylus convention: +z points from the stylus tip back toward the gimbal).

#include <string>
#include <vector>

#include "pliant/core/rod_model.h"
#include "pliant/core/status.h"

namespace pliant::core {

/// One preset.
struct InstrumentPreset {
  std::string name;         ///< e.g. "dental_explorer".
  std::string description;  ///< one line: what it is, dimensions, material, source.
  RodDef rod;               ///< handle frame, SI.
};

/// Names of every preset, sorted.
std::vector<std::string> InstrumentPresetNames();

/// The preset called `name`. An unknown name is an error listing the known ones.
Status FindInstrumentPreset(const std::string& name, InstrumentPreset* out);

}  // namespace pliant::core
