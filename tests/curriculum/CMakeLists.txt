# pliant_curriculum_tests: scenarios, scoring, the database, the recorder, sessions and replay.
find_package(SQLite3 REQUIRED)
add_executable(pliant_curriculum_tests
  ../common/allocation_counter.cpp
  database_test.cpp
  recorder_test.cpp
  recording_test.cpp
  scenario_test.cpp
  scoring_test.cpp
  session_end_test.cpp
  shipped_scenarios_test.cpp
)
target_link_libraries(pliant_curriculum_tests PRIVATE pliant_curriculum SQLite::SQLite3
                                                      nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(pliant_curriculum_tests PRIVATE
  PLIANT_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets"
  PLIANT_ANATOMY_DIR="${PROJECT_BINARY_DIR}/assets/anatomy"
  PLIANT_RECORD_CHILD="$<TARGET_FILE:pliant_record_child>")
add_dependencies(pliant_curriculum_tests pliant_anatomy_assets pliant_record_child)
target_include_directories(pliant_curriculum_tests PRIVATE ../common)
pliant_target_defaults(pliant_curriculum_tests)
gtest_discover_tests(pliant_curriculum_tests DISCOVERY_TIMEOUT 60)

# A process that records a session and is killed with SIGKILL by the recorder test.
add_executable(pliant_record_child record_child_main.cpp)
target_link_libraries(pliant_record_child PRIVATE pliant_curriculum)
pliant_target_defaults(pliant_record_child)

# The classroom server against a real PostgreSQL: the cluster of the fixture classroom_server
# (tests/CMakeLists.txt), and private ones for the tests that crash a server (scripts/pg-cluster).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq)
add_executable(pliant_classroom_tests classroom_test.cpp)
target_link_libraries(pliant_classroom_tests PRIVATE pliant_curriculum PkgConfig::LIBPQ SQLite::SQLite3 GTest::gtest_main)
target_compile_definitions(pliant_classroom_tests PRIVATE PLIANT_PG_CLUSTER="${PROJECT_SOURCE_DIR}/scripts/pg-cluster")
target_include_directories(pliant_classroom_tests PRIVATE ../common)
pliant_target_defaults(pliant_classroom_tests)
gtest_discover_tests(pliant_classroom_tests DISCOVERY_TIMEOUT 60
  PROPERTIES FIXTURES_REQUIRED classroom_server ENVIRONMENT "PLIANT_TEST_PG_DIR=${PLIANT_TEST_PG_DIR}")
