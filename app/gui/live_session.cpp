// Placeholder: the live session (replaced by its implementation).
#include "live_session.h"

namespace pliant::app::gui {
struct LiveSession::Impl {
  curriculum::SessionRunResult result;
  core::Status status;
  core::Pose start;
};
LiveSession::LiveSession() : impl_(std::make_unique<Impl>()) {}
LiveSession::~LiveSession() = default;
core::Status LiveSession::Start(const curriculum::LoadedScenario&, const LiveSessionOptions&,
                                std::unique_ptr<LiveSession>*) {
  return core::Status::Error("live sessions are not implemented yet");
}
void LiveSession::SetTarget(const core::Pose&, std::uint32_t) {}
const core::Pose& LiveSession::start_pose() const { return impl_->start; }
void LiveSession::RequestStop() {}
bool LiveSession::finished() const { return true; }
const curriculum::SessionRunResult& LiveSession::result() const { return impl_->result; }
const core::Status& LiveSession::status() const { return impl_->status; }
haptics::RodShapeFrame LiveSession::shape() const { return haptics::RodShapeFrame(); }
haptics::ServoSample LiveSession::latest() const { return haptics::ServoSample(); }
LiveProgress LiveSession::progress() const { return LiveProgress(); }
void LiveSession::DrainForces(std::vector<ForcePoint>*) {}
haptics::DeviceKind LiveSession::device() const { return haptics::DeviceKind::kSimulated; }
bool LiveSession::interactive() const { return true; }
}  // namespace pliant::app::gui
