find_package(GTest REQUIRED CONFIG)
include(GoogleTest)

# A real PostgreSQL server for the classroom tests (issue 16): a throw-away cluster in the build
# tree, started before the first test that needs it and stopped after the last (ctest fixtures;
# scripts/pg-cluster runs it as the postgres user when ctest runs as root).
set(PLIANT_TEST_PG_DIR "${PROJECT_BINARY_DIR}/test-pg")
add_test(NAME classroom_server_start COMMAND "${PROJECT_SOURCE_DIR}/scripts/pg-cluster" start "${PLIANT_TEST_PG_DIR}")
add_test(NAME classroom_server_stop COMMAND "${PROJECT_SOURCE_DIR}/scripts/pg-cluster" stop "${PLIANT_TEST_PG_DIR}")
set_tests_properties(classroom_server_start PROPERTIES FIXTURES_SETUP classroom_server TIMEOUT 120)
set_tests_properties(classroom_server_stop PROPERTIES FIXTURES_CLEANUP classroom_server TIMEOUT 120)
add_subdirectory(core)
add_subdirectory(haptics)
add_subdirectory(curriculum)
add_subdirectory(app)
add_subdirectory(assets)
add_subdirectory(fuzz)
