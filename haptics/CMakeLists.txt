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
# Built only when the SDK is found (HD/hd.h and libHD); the build stays clean without it. The SDK is
# not a Debian package: point PLIANT_OPENHAPTICS_ROOT at its install (e.g. /opt/OpenHaptics/Developer).
set(PLIANT_OPENHAPTICS_ROOT "$ENV{OH_SDK_BASE}" CACHE PATH "OpenHaptics SDK root (optional)")
option(PLIANT_WITH_OPENHAPTICS "Build the PHANToM backend when the OpenHaptics SDK is found" ON)
set(PLIANT_HAVE_OPENHAPTICS OFF)
if(PLIANT_WITH_OPENHAPTICS)
  find_path(OPENHAPTICS_INCLUDE_DIR HD/hd.h HINTS "${PLIANT_OPENHAPTICS_ROOT}/include")
  find_library(OPENHAPTICS_HD_LIBRARY HD HINTS "${PLIANT_OPENHAPTICS_ROOT}/lib" "${PLIANT_OPENHAPTICS_ROOT}/lib64")
  if(OPENHAPTICS_INCLUDE_DIR AND OPENHAPTICS_HD_LIBRARY)
    set(PLIANT_HAVE_OPENHAPTICS ON)
    target_sources(pliant_haptics PRIVATE src/phantom_device.cpp)
    target_include_directories(pliant_haptics PRIVATE "${OPENHAPTICS_INCLUDE_DIR}")
    target_link_libraries(pliant_haptics PRIVATE "${OPENHAPTICS_HD_LIBRARY}")
    target_compile_definitions(pliant_haptics PUBLIC PLIANT_HAVE_OPENHAPTICS=1)
    message(STATUS "OpenHaptics found: the PHANToM backend is built (${OPENHAPTICS_HD_LIBRARY})")
  else()
    message(STATUS "OpenHaptics SDK not found: the PHANToM backend is not built (--device phantom reports it)")
  endif()
endif()
set(PLIANT_HAVE_OPENHAPTICS ${PLIANT_HAVE_OPENHAPTICS} PARENT_SCOPE)
