# pliant_gui_tests: the training app's parts (3D view, virtual stylus, live session, editor, replay,
# video, i18n, UI script) and the app itself run under a UI script in a real window. Tests that
# need a display run through with_display.sh: the DISPLAY there is, or a private Xvfb.
add_executable(pliant_gui_tests
  i18n_test.cpp
  live_session_test.cpp
  replay_model_test.cpp
  review_screen_test.cpp
  scenario_editor_test.cpp
  screenshot_test.cpp
  speed_accuracy_test.cpp
  trainee_screen_test.cpp
  ui_script_test.cpp
  video_export_test.cpp
  view3d_test.cpp
  virtual_stylus_test.cpp
)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq)
target_link_libraries(pliant_gui_tests PRIVATE pliant_gui PkgConfig::LIBPQ GTest::gtest_main)
target_compile_definitions(pliant_gui_tests PRIVATE
  PLIANT_EXE="$<TARGET_FILE:pliant>"
  PLIANT_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets"
  PLIANT_LOCALE_DIR="${PROJECT_BINARY_DIR}/locale"
  PLIANT_I18N_DIR="${PROJECT_SOURCE_DIR}/i18n"
  PLIANT_GUI_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
  PLIANT_ARTIFACT_DIR="${PROJECT_BINARY_DIR}/test-artifacts"
  PLIANT_SHARED_MESH_DIR="${PLIANT_SHARED_MESH_DIR}")
target_include_directories(pliant_gui_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
add_dependencies(pliant_gui_tests pliant pliant_anatomy_assets)
pliant_target_defaults(pliant_gui_tests)
# Every test process gets a display (discovery needs none, but the emulator is used for both).
set_target_properties(pliant_gui_tests PROPERTIES
  CROSSCOMPILING_EMULATOR "${CMAKE_CURRENT_SOURCE_DIR}/with_display.sh")
# The classroom review test needs the real PostgreSQL of the fixture classroom_server (the others
# do not use it; the cluster is shared and started once).
gtest_discover_tests(pliant_gui_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600
  FIXTURES_REQUIRED classroom_server ENVIRONMENT "PLIANT_TEST_PG_DIR=${PLIANT_TEST_PG_DIR}")
