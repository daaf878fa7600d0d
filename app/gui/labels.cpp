// Words for the engine's codes (labels.h).
#include "labels.h"

#include <cmath>
#include <cstdio>

#include "i18n.h"

namespace pliant::app::gui {

std::string SafetyEventLabel(const std::string& name) {
  if (name == "ramp_in") return _("Force ramping in");
  if (name == "fault_hold") return _("Force held at zero after a fault");
  if (name == "peak_clamped") return _("Force limited to the device's peak");
  if (name == "continuous_clamped") return _("Force limited (device warming up)");
  if (name == "torque_clamped") return _("Torque limited to the device's peak");
  if (name == "stiffness_limited") return _("Stiffness lowered to what the device renders stably");
  if (name == "damping_limited") return _("Damping lowered to what the device renders stably");
  if (name == "deadline_miss") return _("Simulation late (deadline missed)");
  if (name == "device_error") return _("Device error");
  if (name == "non_finite_input") return _("Device sent an invalid position");
  if (name == "non_finite_output") return _("Simulation gave an invalid force");
  if (name == "client_failed") return _("Simulation failed");
  if (name == "client_warning") return _("Simulation recovered from a difficult step");
  if (name == "workspace_exit") return _("Stylus left the device's workspace");
  if (name == "implausible_force") return _("Implausible force: not rendered");
  return name;
}

bool SafetyEventIsShown(const std::string& name) {
  return name != "ramp_in" && name != "fault_hold" && name != "stiffness_limited" && name != "damping_limited" &&
         name != "client_warning";
}

std::string ZoneLabel(const std::string& name) {
  if (name == "floor") return _("cavity floor");
  if (name == "mesial") return _("mesial wall");
  if (name == "distal") return _("distal wall");
  if (name == "buccal") return _("buccal wall");
  if (name == "lingual") return _("lingual wall");
  if (name == "gingiva") return _("gingiva");
  if (name == "target") return _("target");
  if (name == "wall") return _("cavity wall");
  if (name == "outer") return _("outer surface");
  if (name == "working length") return _("working length");
  return name;
}

std::string QualityReasonsText(const curriculum::QualityStamp& q) {
  std::string out;
  auto add = [&](const std::string& s) { out += (out.empty() ? "" : "; ") + s; };
  if (q.overruns > 0) add(std::string(_("deadline misses")) + ": " + std::to_string(q.overruns));
  if (q.samples_dropped > 0) add(std::string(_("samples lost by the recorder")) + ": " + std::to_string(q.samples_dropped));
  for (const auto& [kind, n] : q.safety_faults) add(SafetyEventLabel(kind) + ": " + std::to_string(n));
  // A stamp read from an older file may carry only the English reasons.
  if (out.empty() && !q.trustworthy) {
    for (const std::string& r : q.reasons) add(r);
  }
  return out;
}

std::string EventDetailText(const std::string& kind, const std::string& detail) {
  if (kind == "safety_event") return SafetyEventLabel(detail);
  return ZoneLabel(detail);
}

namespace {

// The presets' descriptions, word for word as core/src/instrument_preset.cpp writes them (the
// test I18n.InstrumentPresetDescriptionsAreTranslated fails when one of them changes there).
const char* const kPresetDescriptions[] = {
    N_("Dental explorer, #23 shepherd's hook type: 14 mm shank, hook of two 3 mm bends (90 and "
       "120 deg), 2 mm point; stainless steel, 1.2 mm tapering to 0.2 mm (representative "
       "catalogue dimensions)"),
    N_("Periodontal probe, Williams/UNC-15 type with a 0.5 mm ball end: straight, 20 mm "
       "(15 mm graduated + 5 mm shank), stainless steel, 1.0 mm tapering to 0.5 mm"),
    N_("NiTi root-canal file ISO 25/.02: 0.25 mm tip, taper 0.02 mm/mm (0.57 mm at the 16 mm of "
       "flutes), 25 mm long; the rod's single taper continues through the shank (0.75 mm at the "
       "handle); superelastic NiTi in its linear range"),
    N_("Surgical probe / guidewire: 0.035 in (0.889 mm) NiTi core wire, 60 mm free length from "
       "the fingers to the vessel entry"),
    N_("0.035 in (0.889 mm) NiTi guidewire, 60 mm free length, angled tip"),
};

}  // namespace

std::string InstrumentDescriptionText(const std::string& description) {
  for (const char* d : kPresetDescriptions) {
    if (description == d) return _(d);
  }
  return description;
}

std::string LocalNumber(double value, int decimals) {
  char text[64];
  std::snprintf(text, sizeof text, "%.*f", decimals, value);  // LC_NUMERIC is "C" (i18n.h)
  const std::string& lang = CurrentLanguage();
  if (lang == "de" || lang == "es" || lang == "fr") {
    for (char* c = text; *c != 0; ++c) {
      if (*c == '.') *c = ',';
    }
  }
  return text;
}

}  // namespace pliant::app::gui
