#pragma once
/// \file scenario_writer.h
/// ScenarioSpec -> scenario JSON text (docs/SCENARIOS.md), the inverse of ParseScenarioText: the
/// text written for a spec parses back to a spec with the same fields (directions, normalised on
/// parse, to round-off). The scenario editor of the app writes what the instructor authored with
/// it and validates the text through the real parser, so there is no second validator.
///
/// Design note. Every field is written explicitly, defaults included (a file the editor saved says
/// what it scores on without the reader knowing the defaults), except the keys a type or shape does
/// not allow (the parser rejects them): `sites` only for probing, `path` only with has_path,
/// `apical_limit` and the working length only for canal, each zone's keys for its shape only, a
/// zone's `probe` only for volume zones, `clip` only when has_clip. Numbers go through
/// nlohmann::json (shortest round-trip text, locale-independent); text is UTF-8. The writer checks
/// nothing: a spec with a bad value (band min > max) is written as it is, and the parser's message
/// names the field. Rejected: a writer that re-applies the parser's rules (two validators that
/// can disagree).

#include <string>

#include "pliant/curriculum/scenario.h"

namespace pliant::curriculum {

/// The scenario JSON text of `spec` (2-space indentation, a trailing newline). `scene_ref` is the
/// value written as "scene" (a path relative to where the file will be, an absolute path, or
/// "@scenes/NAME.json"); empty: spec.scene_path. Never throws for any spec (non-finite numbers are
/// written as null, which the parser rejects naming the field).
std::string WriteScenarioText(const ScenarioSpec& spec, const std::string& scene_ref = "");

/// The "scene" value of a parsed scenario's own text (spec.content), or empty when it has none.
std::string ScenarioSceneReference(const ScenarioSpec& spec);

}  // namespace pliant::curriculum
