# pliant_haptics_tests: devices, stylus scripts, scene files, safety and the servo loop.
add_executable(pliant_haptics_tests
  ../common/allocation_counter.cpp
  budget_governor_test.cpp
  json_source_map_test.cpp
  live_run_test.cpp
  parallel_for_test.cpp
  replay_device_test.cpp
  safety_test.cpp
  scene_run_test.cpp
  scene_client_test.cpp
  scene_test.cpp
  scripted_device_test.cpp
  servo_loop_test.cpp
  simulated_device_test.cpp
  spsc_queue_test.cpp
  stylus_script_test.cpp
  tick_sweep_test.cpp
)
target_link_libraries(pliant_haptics_tests PRIVATE pliant_haptics nlohmann_json::nlohmann_json
                                                   GTest::gtest_main Threads::Threads)
target_compile_definitions(pliant_haptics_tests PRIVATE
  PLIANT_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets"
  PLIANT_ANATOMY_DIR="${PROJECT_BINARY_DIR}/assets/anatomy"
  PLIANT_SHARED_MESH_DIR="${PLIANT_SHARED_MESH_DIR}")
add_dependencies(pliant_haptics_tests pliant_anatomy_assets)
target_include_directories(pliant_haptics_tests PRIVATE ../common)
pliant_target_defaults(pliant_haptics_tests)
gtest_discover_tests(pliant_haptics_tests DISCOVERY_TIMEOUT 60)
