// Placeholder: the virtual stylus (replaced by its implementation).
#include "virtual_stylus.h"

namespace pliant::app::gui {
VirtualStylus::VirtualStylus(const VirtualStylusDef& def) : def_(def) {}
void VirtualStylus::Reset(const core::Pose& pose, const haptics::DeviceLimits& limits) {
  limits_ = limits;
  wanted_ = target_ = pose;
}
void VirtualStylus::Update(const Camera&, bool, double) { target_ = wanted_; }
void VirtualStylus::SetWanted(const core::Pose& pose) { wanted_ = pose; }
}  // namespace pliant::app::gui
