// OpenHaptics HD backend (phantom_device.h). Compiled only with the SDK (PLIANT_HAVE_OPENHAPTICS);
// compiled against the OpenHaptics 3.0 Linux SDK's headers, never run on a device here.

#include "pliant/haptics/phantom_device.h"

#include <HD/hd.h>

#include <cmath>
#include <string>

namespace pliant::haptics {
namespace {

constexpr double kMm = 1e-3;  // m per mm

// Maps an HD error code to DeviceSample::error bits.
std::uint32_t ErrorBits(HDerror code) {
  switch (code) {
    case HD_SUCCESS: return kDeviceErrorNone;
    case HD_COMM_ERROR:
    case HD_COMM_CONFIG_ERROR:
    case HD_TIMER_ERROR:
    case HD_DEVICE_FAULT: return kDeviceErrorCommunication;
    case HD_WARM_MOTORS: return kDeviceErrorOverheat;
    case HD_EXCEEDED_MAX_FORCE:
    case HD_EXCEEDED_MAX_FORCE_IMPULSE:
    case HD_EXCEEDED_MAX_VELOCITY:
    case HD_FORCE_ERROR: return kDeviceErrorForce;
    default: return kDeviceErrorOther;
  }
}

// Drains the HD error stack; returns the bits and the first error (for messages outside the tick).
std::uint32_t DrainErrors(HDErrorInfo* first) {
  std::uint32_t bits = kDeviceErrorNone;
  for (int i = 0; i < 16; ++i) {  // bounded: the stack is finite, the tick must not spin
    const HDErrorInfo e = hdGetError();
    if (!HD_DEVICE_ERROR(e)) break;
    if (bits == kDeviceErrorNone && first != nullptr) *first = e;
    bits |= ErrorBits(e.errorCode);
  }
  return bits;
}

std::string HdMessage(const char* what, const HDErrorInfo& e) {
  const char* text = hdGetErrorString(e.errorCode);
  return std::string("phantom device: ") + what + " failed: " + (text != nullptr ? text : "unknown error") +
         " (HD error " + std::to_string(static_cast<int>(e.errorCode)) + ", internal " +
         std::to_string(e.internalErrorCode) + ")";
}

class PhantomDevice final : public HapticDevice {
 public:
  explicit PhantomDevice(HHD handle) : handle_(handle) {}
  ~PhantomDevice() override {
    StopServo();
    hdDisableDevice(handle_);
  }

  // Limits from the device (HD_NOMINAL_*), converted to SI.
  core::Status ReadLimits() {
    hdMakeCurrentDevice(handle_);
    HDdouble max_force = 0, max_continuous = 0, max_stiffness = 0, max_damping = 0;
    HDdouble workspace[6] = {0, 0, 0, 0, 0, 0};  // minX, minY, minZ, maxX, maxY, maxZ (mm)
    hdGetDoublev(HD_NOMINAL_MAX_FORCE, &max_force);
    hdGetDoublev(HD_NOMINAL_MAX_CONTINUOUS_FORCE, &max_continuous);
    hdGetDoublev(HD_NOMINAL_MAX_STIFFNESS, &max_stiffness);  // N/mm
    hdGetDoublev(HD_NOMINAL_MAX_DAMPING, &max_damping);      // N s/mm
    hdGetDoublev(HD_USABLE_WORKSPACE_DIMENSIONS, workspace);
    HDErrorInfo e{};
    if (DrainErrors(&e) != kDeviceErrorNone) return core::Status::Error(HdMessage("reading the device limits", e));
    limits_ = PhantomDesktopLimits();  // resolution and torque output are not queried
    limits_.peak_force_n = max_force;
    limits_.continuous_force_n = max_continuous;
    limits_.max_stiffness_n_per_m = max_stiffness / kMm;
    limits_.max_damping_n_s_per_m = max_damping / kMm;
    limits_.workspace_min_m = Eigen::Vector3d(workspace[0], workspace[1], workspace[2]) * kMm;
    limits_.workspace_max_m = Eigen::Vector3d(workspace[3], workspace[4], workspace[5]) * kMm;
    HDint rate = 0;  // Hz
    hdGetIntegerv(HD_UPDATE_RATE, &rate);
    if (rate > 0) limits_.nominal_rate_hz = static_cast<double>(rate);
    if (DrainErrors(&e) != kDeviceErrorNone) limits_.nominal_rate_hz = 1000.0;  // HD_UPDATE_RATE unsupported
    return ValidateDeviceLimits(limits_);
  }

  const DeviceLimits& limits() const override { return limits_; }
  DeviceKind kind() const override { return DeviceKind::kPhantom; }

  // Inside the frame opened by the scheduler callback: the state read at hdBeginFrame.
  void Read(double time_s, DeviceSample* out) noexcept override {
    *out = sample_;
    out->time_s = time_s;
  }
  void Write(const Eigen::Vector3d& force_n, const Eigen::Vector3d& /*torque_nm*/) noexcept override {
    if (!in_frame_) return;  // forces are only set inside a frame
    const HDdouble f[3] = {force_n.x(), force_n.y(), force_n.z()};  // N
    hdSetDoublev(HD_CURRENT_FORCE, f);
  }

  bool drives_servo() const noexcept override { return true; }

  core::Status StartServo(ServoCallback callback, void* user) override {
    if (scheduled_) return core::Status::Error("phantom device: the servo is already running");
    callback_ = callback;
    user_ = user;
    hdMakeCurrentDevice(handle_);
    hdEnable(HD_FORCE_OUTPUT);
    handle_callback_ = hdScheduleAsynchronous(&PhantomDevice::Tick, this, HD_MAX_SCHEDULER_PRIORITY);
    HDErrorInfo e{};
    if (DrainErrors(&e) != kDeviceErrorNone) return core::Status::Error(HdMessage("hdScheduleAsynchronous", e));
    hdStartScheduler();
    if (DrainErrors(&e) != kDeviceErrorNone) {
      hdUnschedule(handle_callback_);
      return core::Status::Error(HdMessage("hdStartScheduler", e));
    }
    scheduled_ = true;
    return core::Status::Ok();
  }

  void StopServo() override {
    if (!scheduled_) return;
    hdStopScheduler();  // no callback runs once it returns
    hdUnschedule(handle_callback_);
    hdDisable(HD_FORCE_OUTPUT);
    DrainErrors(nullptr);
    scheduled_ = false;
  }

 private:
  // The scheduler callback, once per servo period on the HD servo thread.
  static HDCallbackCode HDCALLBACK Tick(void* data) {
    auto* self = static_cast<PhantomDevice*>(data);
    hdBeginFrame(self->handle_);
    self->in_frame_ = true;
    HDdouble transform[16];  // column-major 4x4, translation in mm
    HDdouble velocity[3];    // mm/s
    HDdouble angular[3];     // rad/s
    HDint buttons = 0;
    hdGetDoublev(HD_CURRENT_TRANSFORM, transform);
    hdGetDoublev(HD_CURRENT_VELOCITY, velocity);
    hdGetDoublev(HD_CURRENT_ANGULAR_VELOCITY, angular);
    hdGetIntegerv(HD_CURRENT_BUTTONS, &buttons);
    DeviceSample& s = self->sample_;
    for (int c = 0; c < 3; ++c)
      for (int r = 0; r < 3; ++r) s.pose.rotation(r, c) = transform[4 * c + r];
    s.pose.position_m = Eigen::Vector3d(transform[12], transform[13], transform[14]) * kMm;
    s.velocity_m_per_s = Eigen::Vector3d(velocity[0], velocity[1], velocity[2]) * kMm;
    s.angular_velocity_rad_per_s = Eigen::Vector3d(angular[0], angular[1], angular[2]);
    s.buttons = static_cast<std::uint32_t>(buttons);
    s.error = DrainErrors(nullptr);
    // The servo loop's tick: Read() returns sample_, Write() sets HD_CURRENT_FORCE in this frame.
    if (self->callback_ != nullptr) self->callback_(self->user_);
    self->in_frame_ = false;
    hdEndFrame(self->handle_);
    // Errors raised by the frame itself show on the next sample.
    self->sample_.error = DrainErrors(nullptr);
    return HD_CALLBACK_CONTINUE;
  }

  HHD handle_;
  DeviceLimits limits_;
  DeviceSample sample_;
  ServoCallback callback_ = nullptr;
  void* user_ = nullptr;
  HDSchedulerHandle handle_callback_ = 0;
  bool scheduled_ = false;
  bool in_frame_ = false;
};

}  // namespace

std::unique_ptr<HapticDevice> MakePhantomDevice(core::Status* status) {
  auto fail = [&](const std::string& message) -> std::unique_ptr<HapticDevice> {
    if (status != nullptr) *status = core::Status::Error(message);
    return nullptr;
  };
  const HHD handle = hdInitDevice(HD_DEFAULT_DEVICE);
  HDErrorInfo e{};
  if (DrainErrors(&e) != kDeviceErrorNone) return fail(HdMessage("hdInitDevice(HD_DEFAULT_DEVICE)", e));
  auto device = std::make_unique<PhantomDevice>(handle);
  if (core::Status s = device->ReadLimits(); !s.ok()) return fail(s.message());
  if (status != nullptr) *status = core::Status::Ok();
  return device;
}

}  // namespace pliant::haptics
