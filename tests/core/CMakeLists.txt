# pliant_core_tests: one executable for the core module (STYLE.md), explicit file list.
add_executable(pliant_core_tests
  ../common/allocation_counter.cpp
  baked_mesh_test.cpp
  band_lu_test.cpp
  block_tridiagonal_test.cpp
  bounding_sphere_test.cpp
  capsule_mesh_query_test.cpp
  json_nesting_test.cpp
  corotational_contact_step_test.cpp
  corotational_element_test.cpp
  corotational_rod_test.cpp
  distance_field_test.cpp
  force_filter_test.cpp
  instrument_preset_test.cpp
  linear_rod_test.cpp
  mesh_bake_test.cpp
  mesh_import_test.cpp
  rod_collision_test.cpp
  rod_contact_step_test.cpp
  rod_contact_test.cpp
  rod_determinism_test.cpp
  rod_extremes_test.cpp
  rod_loads_test.cpp
  rod_model_test.cpp
  rotation_test.cpp
  solve_allocation_test.cpp
  tool_step_test.cpp
  user_file_test.cpp
  triangle_bvh_test.cpp
)
target_link_libraries(pliant_core_tests PRIVATE pliant_core GTest::gtest_main)
target_include_directories(pliant_core_tests PRIVATE ../common)
pliant_target_defaults(pliant_core_tests)
# The real meshes ship with the tests (tests/data/meshes, with their licences and attribution),
# so that a clone alone runs every real-mesh test (issue 14). The team's shared folder beside the
# checkout (../shared/meshes, or ../../shared/meshes from a CI clone one level deeper) holds the
# same files and is the fallback. The first that exists is the default.
set(_pliant_mesh_default "${PROJECT_SOURCE_DIR}/tests/data/meshes")
foreach(_candidate "${PROJECT_SOURCE_DIR}/tests/data/meshes" "${PROJECT_SOURCE_DIR}/../shared/meshes"
                   "${PROJECT_SOURCE_DIR}/../../shared/meshes")
  if(EXISTS "${_candidate}/README.md")
    set(_pliant_mesh_default "${_candidate}")
    break()
  endif()
endforeach()
set(PLIANT_SHARED_MESH_DIR "${_pliant_mesh_default}" CACHE PATH
    "Directory of the shared real anatomy meshes (tests skip when it is missing)")
if(NOT EXISTS "${PLIANT_SHARED_MESH_DIR}/README.md")
  message(WARNING "PLIANT_SHARED_MESH_DIR=${PLIANT_SHARED_MESH_DIR} has no meshes: the real-mesh tests will skip")
endif()
target_compile_definitions(pliant_core_tests PRIVATE PLIANT_SHARED_MESH_DIR="${PLIANT_SHARED_MESH_DIR}")
gtest_discover_tests(pliant_core_tests DISCOVERY_TIMEOUT 60)
