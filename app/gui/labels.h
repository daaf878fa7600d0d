#pragma once
/// \file labels.h
/// Words for the codes the engine stores (safety event names, zone names, quality counts), so that
/// no screen shows `deadline_miss` or `floor` to a person (issue 15, item 5). The codes stay the
/// files' and the database's; only what is drawn goes through here.
#include <string>

#include "pliant/curriculum/scoring.h"

namespace pliant::app::gui {

/// The translated words for a safety event's snake_case name (haptics::SafetyEventName), e.g.
/// "deadline_miss" -> "Simulation late (deadline missed)"; an unknown name is returned as given.
std::string SafetyEventLabel(const std::string& name);

/// False for the safety events that are the program's own doing and not worth a trainee's
/// attention in an event list: the force ramp at the start and after a fault, the fault's hold
/// (the fault itself is listed), and a scene's stiffness or damping lowered to the device's
/// passive limit when the scene loads, and the simulation's own recovery from a hard step
/// (client_warning: the force was kept; the tool tick's business, not the trainee's).
bool SafetyEventIsShown(const std::string& name);

/// A scoring zone's or the scorer's name in words: the names of the shipped scenarios ("floor",
/// "mesial", "working length", ...) translated; an instructor's own names as written.
std::string ZoneLabel(const std::string& name);

/// Why a score is not trustworthy, in words (empty when it is): deadline misses, samples lost,
/// safety faults by kind.
std::string QualityReasonsText(const curriculum::QualityStamp& q);

/// An event's detail as shown: a safety event's words, a zone's label, else as stored.
std::string EventDetailText(const std::string& kind, const std::string& detail);

/// An instrument's description in the UI language: the shipped presets' descriptions
/// (core/src/instrument_preset.cpp) are msgids of the catalogs; any other text (a scene's own
/// description) is shown as written.
std::string InstrumentDescriptionText(const std::string& description);

/// "1.5" or "1,5": a number with `decimals` digits after the locale's decimal separator (the UI
/// language's: a comma in de, es and fr, a point in en and zh_CN), rounded half away from zero.
/// Files and the command line never use this (number_text.h).
std::string LocalNumber(double value, int decimals);

}  // namespace pliant::app::gui
