# pliant_assets_tests: the procedural anatomy (assets/procedural), one executable (STYLE.md).
add_executable(pliant_assets_tests
  anatomy_bake_test.cpp
  canal_tooth_test.cpp
  make_anatomy_test.cpp
  molar_crown_test.cpp
  ring_mesh_test.cpp
  sulcus_scene_test.cpp
  vessel_scene_test.cpp
)
target_link_libraries(pliant_assets_tests PRIVATE pliant_anatomy pliant_core nlohmann_json::nlohmann_json
                                                  GTest::gtest_main)
pliant_target_defaults(pliant_assets_tests)
# The round-trip test runs the generator itself.
add_dependencies(pliant_assets_tests pliant_make_anatomy)
target_compile_definitions(pliant_assets_tests PRIVATE PLIANT_MAKE_ANATOMY="$<TARGET_FILE:pliant_make_anatomy>")
gtest_discover_tests(pliant_assets_tests DISCOVERY_TIMEOUT 60)
