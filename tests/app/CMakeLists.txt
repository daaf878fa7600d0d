# pliant_app_tests: the rod config parser and the `pliant` command line, run as a real process.
add_executable(pliant_app_tests
  bake_command_test.cpp
  bake_hostile_test.cpp
  plot_test.cpp
  ${PROJECT_SOURCE_DIR}/app/plot.cpp
  report_command_test.cpp
  rod_config_test.cpp
  rod_command_test.cpp
  run_command_test.cpp
  session_commands_test.cpp
  tune_command_test.cpp
  ${PROJECT_SOURCE_DIR}/app/tune.cpp
)
find_package(SQLite3 REQUIRED)
find_package(OpenCV 4 REQUIRED CONFIG COMPONENTS core imgproc imgcodecs)
target_link_libraries(pliant_app_tests PRIVATE pliant_curriculum pliant_core nlohmann_json::nlohmann_json
                                               SQLite::SQLite3 opencv_core opencv_imgproc opencv_imgcodecs
                                               GTest::gtest_main)
target_compile_definitions(pliant_app_tests PRIVATE
  PLIANT_EXE="$<TARGET_FILE:pliant>"
  PLIANT_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets"
  PLIANT_VERSION="${PROJECT_VERSION}"
  PLIANT_SHARED_MESH_DIR="${PLIANT_SHARED_MESH_DIR}"
  PLIANT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_include_directories(pliant_app_tests PRIVATE ${PROJECT_SOURCE_DIR}/app)
add_dependencies(pliant_app_tests pliant)
if(PLIANT_HAVE_OPENHAPTICS)
  target_compile_definitions(pliant_app_tests PRIVATE PLIANT_HAVE_OPENHAPTICS=1)
endif()
pliant_target_defaults(pliant_app_tests)
gtest_discover_tests(pliant_app_tests DISCOVERY_TIMEOUT 60)
add_subdirectory(gui)

# The classroom commands against the real PostgreSQL of the fixture classroom_server.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq)
add_executable(pliant_classroom_cli_tests classroom_command_test.cpp)
target_link_libraries(pliant_classroom_cli_tests PRIVATE nlohmann_json::nlohmann_json PkgConfig::LIBPQ GTest::gtest_main)
target_compile_definitions(pliant_classroom_cli_tests PRIVATE PLIANT_EXE="$<TARGET_FILE:pliant>")
target_include_directories(pliant_classroom_cli_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
add_dependencies(pliant_classroom_cli_tests pliant)
pliant_target_defaults(pliant_classroom_cli_tests)
gtest_discover_tests(pliant_classroom_cli_tests DISCOVERY_TIMEOUT 60
  PROPERTIES FIXTURES_REQUIRED classroom_server ENVIRONMENT "PLIANT_TEST_PG_DIR=${PLIANT_TEST_PG_DIR}")
