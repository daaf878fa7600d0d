#pragma once
/// \file phantom_device.h
/// PHANToM / Geomagic Touch through the OpenHaptics HD API. Built only when the SDK is found
/// (haptics/CMakeLists.txt defines PLIANT_HAVE_OPENHAPTICS, PUBLIC, and compiles phantom_device.cpp);
/// without it MakePhantomDevice() is defined inline below and returns an error, so callers need no
/// #ifdef. The backend cannot be compiled or run on the build machines (no SDK, no device): it is
/// kept small and was reviewed against the HD API reference (OpenHaptics Toolkit 3.x Programmer's
/// Guide and API Reference), not tested.
///
/// Servo. OpenHaptics runs its own servo scheduler (1 kHz), so the device drives the servo loop
/// (drives_servo() is true): StartServo() schedules one asynchronous callback at
/// HD_MAX_SCHEDULER_PRIORITY that, every period, opens a frame (hdBeginFrame), reads the transform,
/// velocity, angular velocity and buttons, checks hdGetError(), calls the servo loop's tick (which
/// calls Read() then Write(), i.e. hdSetDoublev(HD_CURRENT_FORCE)), and closes the frame
/// (hdEndFrame). Units: the HD API reports millimetres (and N/mm for stiffness, N s/mm for
/// damping); this backend converts to SI.

#include <memory>
#include <string>

#include "pliant/core/status.h"
#include "pliant/haptics/device.h"

namespace pliant::haptics {

/// Opens the default OpenHaptics device (HD_DEFAULT_DEVICE), enables force output and reads its
/// limits (HD_NOMINAL_MAX_FORCE, HD_NOMINAL_MAX_CONTINUOUS_FORCE, HD_NOMINAL_MAX_STIFFNESS,
/// HD_NOMINAL_MAX_DAMPING, HD_USABLE_WORKSPACE_DIMENSIONS). Returns nullptr and sets `status`
/// (may be null) on failure, with the HD error string; without the SDK always fails with
/// "phantom device: built without the OpenHaptics SDK (...)".
std::unique_ptr<HapticDevice> MakePhantomDevice(core::Status* status);

#ifndef PLIANT_HAVE_OPENHAPTICS
inline std::unique_ptr<HapticDevice> MakePhantomDevice(core::Status* status) {
  if (status != nullptr)
    *status = core::Status::Error(
        "phantom device: built without the OpenHaptics SDK (install it and reconfigure with "
        "PLIANT_OPENHAPTICS_ROOT)");
  return nullptr;
}
#endif

}  // namespace pliant::haptics
