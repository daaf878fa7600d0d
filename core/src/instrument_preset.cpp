// The instrument presets (instrument_preset.h): real dental and surgical instruments as rods.
//
// Design note. Each preset is built here from its published (or stated) dimensions, so the numbers
// a reader checks are the ones in the code: lengths, diameters, tapers, hook radii and the material.
// Every rod lies in the handle frame with the clamp at the origin and the working end toward -z.
// A rod section has one linear taper along the whole arc length (rod_model.h): where an instrument
// has a tapered working part and a cylindrical shank (the NiTi file), the taper is continued
// through the shank and the description says so. The rejected alternative, presets as JSON files
// in assets/rods, would put the instruments out of reach of core (no file I/O in the tick's
// library) and of `pliant replay --instrument` without a search path.
//
// Sources:
//   - Dental explorer #23 (shepherd's hook): Nield-Gehrig, "Fundamentals of Periodontal
//     Instrumentation", 7th ed., ch. 13 (explorer design: a thin, flexible wire working end ending
//     in a sharp point). The dimensions below are representative of catalogue drawings of a #23
//     (Hu-Friedy EXD5-type), not a manufacturer's drawing: 14 mm straight shank, a hook of two
//     3 mm-radius bends, a 2 mm point; wire diameter 1.2 mm at the clamp tapering to 0.2 mm.
//   - Periodontal probe (Williams / UNC-15 type, ball end): tip diameter 0.5 mm (the WHO/CPI
//     probe's 0.5 mm ball; Hefti 1997, "Periodontal probing", Crit. Rev. Oral Biol. Med. 8(3):
//     336-356, for tip diameters 0.4-0.6 mm and the 0.2-0.25 N probing force), 15 mm graduated
//     working end + 5 mm of shank, straight, 1.0 mm diameter at the clamp.
//   - NiTi file ISO 25/.02: ISO 3630-1 (tip diameter D0 = 0.25 mm, taper 0.02 mm per mm of
//     diameter, 16 mm of flutes: D16 = 0.57 mm); the 25 mm file length.
//   - Surgical probe / guidewire: a 0.035 in (0.889 mm) superelastic NiTi core wire, 60 mm free
//     length between the fingers (the clamp) and the vessel entry. A 0.014 in coronary wire would
//     buckle unsupported over that length at pi^2 EI / (4 L^2) = 4 mN (Euler, clamped-free), far
//     below a 0.2-0.5 N push; the 0.035 in wire's buckling load is about 1.6 N.
//   - Materials: StainlessSteelMaterial() (E = 200 GPa) and NiTiMaterial() (E = 75 GPa, austenite).

#include "pliant/core/instrument_preset.h"

#include <algorithm>
#include <cmath>

namespace pliant::core {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kMm = 1e-3;

// Appends to `points` a circular arc that continues the polyline from its last point with unit
// tangent `*tangent`, turning toward the unit vector `toward` (perpendicular to the tangent) with
// radius `radius_m` through `angle_rad`, as chords of at most `max_step_rad`. Updates `*tangent`.
void AppendArc(double radius_m, double angle_rad, const Eigen::Vector3d& toward,
               double max_step_rad, std::vector<Eigen::Vector3d>* points,
               Eigen::Vector3d* tangent) {
  const Eigen::Vector3d start = points->back();
  const Eigen::Vector3d t0 = *tangent;
  const Eigen::Vector3d n0 = toward;
  const int steps = std::max(1, static_cast<int>(std::ceil(angle_rad / max_step_rad - 1e-9)));
  for (int k = 1; k <= steps; ++k) {
    const double phi = angle_rad * k / steps;
    points->push_back(start + radius_m * (std::sin(phi) * t0 + (1.0 - std::cos(phi)) * n0));
  }
  *tangent = std::cos(angle_rad) * t0 + std::sin(angle_rad) * n0;
}

// A straight, linearly tapered rod along -z.
RodDef StraightRod(double length_m, double radius_base_m, double radius_tip_m,
                   const MaterialDef& material, int elements) {
  RodDef rod;
  rod.shape.kind = RestShapeDef::Kind::kStraight;
  rod.shape.length_m = length_m;
  rod.shape.direction = -Eigen::Vector3d::UnitZ();
  rod.section.kind = SectionDef::Kind::kCircle;
  rod.section.radius_base_m = radius_base_m;
  rod.section.radius_tip_m = radius_tip_m;
  rod.material = material;
  rod.elements = elements;
  return rod;
}

InstrumentPreset DentalExplorer() {
  // Shank down -z, a bend of 90 degrees toward +x, then a bend of 120 degrees back past -z so the
  // point leans 30 degrees back toward the shank's axis: the hook. Arcs as 15-degree chords.
  constexpr double kShank = 14.0 * kMm;
  constexpr double kBendRadius = 3.0 * kMm;
  constexpr double kPoint = 2.0 * kMm;
  constexpr double kChord = 15.0 * kPi / 180.0;
  std::vector<Eigen::Vector3d> p = {Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, -kShank)};
  Eigen::Vector3d t = -Eigen::Vector3d::UnitZ();
  AppendArc(kBendRadius, kPi / 2, Eigen::Vector3d::UnitX(), kChord, &p, &t);  // t: +x
  AppendArc(kBendRadius, 2.0 * kPi / 3, -Eigen::Vector3d::UnitZ(), kChord, &p, &t);
  p.push_back(p.back() + kPoint * t);
  InstrumentPreset preset;
  preset.name = "dental_explorer";
  preset.description =
      "Dental explorer, #23 shepherd's hook type: 14 mm shank, hook of two 3 mm bends (90 and "
      "120 deg), 2 mm point; stainless steel, 1.2 mm tapering to 0.2 mm (representative "
      "catalogue dimensions)";
  preset.rod.shape.kind = RestShapeDef::Kind::kPolyline;
  preset.rod.shape.points_m = std::move(p);
  preset.rod.section.kind = SectionDef::Kind::kCircle;
  preset.rod.section.radius_base_m = 0.6 * kMm;
  preset.rod.section.radius_tip_m = 0.1 * kMm;
  preset.rod.material = StainlessSteelMaterial();
  preset.rod.elements = 24;  // >= the 16 polyline segments (shank, 6 + 8 chords, point).
  return preset;
}

InstrumentPreset PeriodontalProbe() {
  InstrumentPreset preset;
  preset.name = "periodontal_probe";
  preset.description =
      "Periodontal probe, Williams/UNC-15 type with a 0.5 mm ball end: straight, 20 mm "
      "(15 mm graduated + 5 mm shank), stainless steel, 1.0 mm tapering to 0.5 mm";
  preset.rod = StraightRod(20.0 * kMm, 0.5 * kMm, 0.25 * kMm, StainlessSteelMaterial(), 20);
  return preset;
}

InstrumentPreset NiTiFile() {
  // ISO 3630-1: D0 = 0.25 mm, diameter taper 0.02 mm/mm; 25 mm file, taper continued through
  // the 9 mm shank (0.75 mm at the handle).
  constexpr double kLength = 25.0 * kMm;
  constexpr double kTipRadius = 0.125 * kMm;
  constexpr double kRadiusTaper = 0.01;  // m of radius per m of length (0.02 diameter)
  InstrumentPreset preset;
  preset.name = "niti_file_25_02";
  preset.description =
      "NiTi root-canal file ISO 25/.02: 0.25 mm tip, taper 0.02 mm/mm (0.57 mm at the 16 mm of "
      "flutes), 25 mm long; the rod's single taper continues through the shank (0.75 mm at the "
      "handle); superelastic NiTi in its linear range";
  preset.rod = StraightRod(kLength, kTipRadius + kRadiusTaper * kLength, kTipRadius,
                           NiTiMaterial(), 25);
  return preset;
}

InstrumentPreset SurgicalProbe() {
  constexpr double kRadius = 0.5 * 0.035 * 25.4 * kMm;  // 0.035 in diameter
  InstrumentPreset preset;
  preset.name = "surgical_probe";
  preset.description =
      "Surgical probe / guidewire: 0.035 in (0.889 mm) NiTi core wire, 60 mm free length from "
      "the fingers to the vessel entry";
  preset.rod = StraightRod(60.0 * kMm, kRadius, kRadius, NiTiMaterial(), 30);
  return preset;
}

}  // namespace

std::vector<std::string> InstrumentPresetNames() {
  return {"dental_explorer", "niti_file_25_02", "periodontal_probe", "surgical_probe"};
}

Status FindInstrumentPreset(const std::string& name, InstrumentPreset* out) {
  if (name == "dental_explorer") {
    *out = DentalExplorer();
  } else if (name == "periodontal_probe") {
    *out = PeriodontalProbe();
  } else if (name == "niti_file_25_02") {
    *out = NiTiFile();
  } else if (name == "surgical_probe") {
    *out = SurgicalProbe();
  } else {
    std::string list;
    for (const std::string& n : InstrumentPresetNames()) {
      list += (list.empty() ? "\"" : ", \"") + n + "\"";
    }
    return Status::Error("instrument preset \"" + name + "\" is not known (known presets: " +
                         list + ")");
  }
  return Status::Ok();
}

}  // namespace pliant::core
