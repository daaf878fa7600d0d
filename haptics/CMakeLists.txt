# pliant_haptics: device interface and backends, scene files, the servo loop and safety. Uses core
# only (and threads); no GL, no SQLite.
find_package(Threads REQUIRED)

add_library(pliant_haptics STATIC
  src/budget_governor.cpp
  src/device.cpp
  src/json_source_map.cpp
  src/live_run.cpp
  src/replay_device.cpp
  src/run_trace.cpp
  src/parallel_for.cpp
  src/safety.cpp
  src/scene.cpp
  src/scene_client.cpp
  src/scene_run.cpp
  src/scripted_device.cpp
  src/servo_loop.cpp
  src/simulated_device.cpp
  src/stylus_script.cpp
)
target_include_directories(pliant_haptics PUBLIC include PRIVATE src)
target_link_libraries(pliant_haptics PUBLIC pliant_core Threads::Threads
                                     PRIVATE nlohmann_json::nlohmann_json)
pliant_target_defaults(pliant_haptics)

# ---- OpenHaptics (PHANToM / Geomagic Touch) ---------------------------------------------------------
# Built only when the SDK is found (HD/hd.h and libHD) and the device driver's libPHANToMIO, which
# libHD.so needs at link time (it is not part of the SDK); the build stays clean without them. The
# SDK is not a Debian package: point PLIANT_OPENHAPTICS_ROOT at the directory holding its include/
# and lib/ or lib64/ (e.g. /opt/OpenHaptics/Developer, or /usr for the 3.0 Linux packages), or set
# OH_SDK_BASE. Written against OpenHaptics 3.0 (HD 3.00.66) as shipped for Linux.
#
# The SDK's headers as shipped: HD/hdExport.h defines HDAPI, HDAPIENTRY and HDCALLBACK only under
# `#if defined(linux)` (its own makefiles pass -Dlinux), and GCC in strict -std=c++NN mode defines
# __linux__ but not linux, so the backend's one translation unit (an object library, nothing else
# sees the macro) is compiled with linux=1, as GCC's GNU modes define it. The SDK's directory is a
# SYSTEM include: its headers put a stdcall attribute (ignored on x86-64, 36 warnings) and
# `#pragma deprecated` on every declaration, which -Werror builds must not fail on.
set(PLIANT_OPENHAPTICS_ROOT "$ENV{OH_SDK_BASE}" CACHE PATH "OpenHaptics SDK root (optional)")
option(PLIANT_WITH_OPENHAPTICS "Build the PHANToM backend when the OpenHaptics SDK is found" ON)
set(PLIANT_HAVE_OPENHAPTICS OFF)
if(PLIANT_WITH_OPENHAPTICS)
  find_path(OPENHAPTICS_INCLUDE_DIR HD/hd.h HINTS "${PLIANT_OPENHAPTICS_ROOT}/include")
  find_library(OPENHAPTICS_HD_LIBRARY HD HINTS "${PLIANT_OPENHAPTICS_ROOT}/lib" "${PLIANT_OPENHAPTICS_ROOT}/lib64")
  # The driver installs libPHANToMIO.so.4 (the soname libHD.so 3.0 asks for), usually in /usr/lib64
  # or /usr/lib, often without the unversioned libPHANToMIO.so link.
  find_library(OPENHAPTICS_PHANTOMIO_LIBRARY NAMES PHANToMIO libPHANToMIO.so.4
               HINTS "${PLIANT_OPENHAPTICS_ROOT}/lib" "${PLIANT_OPENHAPTICS_ROOT}/lib64" /usr/lib64)
  if(OPENHAPTICS_INCLUDE_DIR AND OPENHAPTICS_HD_LIBRARY)
    # The backend compiles with the SDK's headers alone (scripts/check-phantom-build builds this
    # target when the driver is missing); it is linked into pliant_haptics only with the driver.
    add_library(pliant_phantom OBJECT src/phantom_device.cpp)
    target_include_directories(pliant_phantom PRIVATE include src)
    target_include_directories(pliant_phantom SYSTEM PRIVATE "${OPENHAPTICS_INCLUDE_DIR}")
    target_compile_definitions(pliant_phantom PRIVATE PLIANT_HAVE_OPENHAPTICS=1 linux=1)
    target_link_libraries(pliant_phantom PRIVATE pliant_core)
    pliant_target_defaults(pliant_phantom)
    if(OPENHAPTICS_PHANTOMIO_LIBRARY)
      set(PLIANT_HAVE_OPENHAPTICS ON)
      target_sources(pliant_haptics PRIVATE $<TARGET_OBJECTS:pliant_phantom>)
      target_link_libraries(pliant_haptics PRIVATE "${OPENHAPTICS_HD_LIBRARY}"
                                                   "${OPENHAPTICS_PHANTOMIO_LIBRARY}")
      target_compile_definitions(pliant_haptics PUBLIC PLIANT_HAVE_OPENHAPTICS=1)
      message(STATUS "OpenHaptics found: the PHANToM backend is built (${OPENHAPTICS_HD_LIBRARY}, "
                     "${OPENHAPTICS_PHANTOMIO_LIBRARY})")
    else()
      set_target_properties(pliant_phantom PROPERTIES EXCLUDE_FROM_ALL ON)
      message(WARNING "OpenHaptics SDK found (${OPENHAPTICS_HD_LIBRARY}) but not libPHANToMIO, the "
                      "PHANToM device driver library libHD.so links to (libPHANToMIO.so.4): the "
                      "backend is not built (--device phantom reports it). Install the device "
                      "driver (Geomagic Touch Device Driver / PHANToM Device Drivers for Linux), or "
                      "set OPENHAPTICS_PHANTOMIO_LIBRARY to the library's path.")
    endif()
  else()
    message(STATUS "OpenHaptics SDK not found: the PHANToM backend is not built (--device phantom reports it)")
  endif()
endif()
set(PLIANT_HAVE_OPENHAPTICS ${PLIANT_HAVE_OPENHAPTICS} PARENT_SCOPE)
