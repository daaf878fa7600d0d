# pliant: the command line and the training app. Lands in build/bin.
find_package(OpenCV 4 REQUIRED CONFIG COMPONENTS core imgproc imgcodecs videoio)
find_package(PkgConfig REQUIRED)
pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)
find_package(glfw3 3.3 REQUIRED CONFIG)
set(OpenGL_GL_PREFERENCE GLVND)
find_package(OpenGL REQUIRED)

# The training app (Dear ImGui + GLFW + OpenGL 3.3 core), a library so its tests link it.
add_library(pliant_gui STATIC
  app_paths.cpp
  classroom_config.cpp
  plot.cpp
  tune.cpp
  gui/app_context.cpp
  gui/clip_check.cpp
  gui/fonts.cpp
  gui/force_plot.cpp
  gui/gl_geometry.cpp
  gui/gui_app.cpp
  gui/i18n.cpp
  gui/labels.cpp
  gui/instructor_screen.cpp
  gui/live_session.cpp
  gui/replay_model.cpp
  gui/review_screen.cpp
  gui/scenario_editor.cpp
  gui/speed_accuracy.cpp
  gui/trainee_screen.cpp
  gui/ui_script.cpp
  gui/video_export.cpp
  gui/view3d.cpp
  gui/virtual_stylus.cpp
)
target_include_directories(pliant_gui PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pliant_gui PUBLIC pliant_curriculum pliant_haptics pliant_core nlohmann_json::nlohmann_json
                                        PkgConfig::IMGUI glfw OpenGL::GL
                                        opencv_core opencv_imgproc opencv_imgcodecs opencv_videoio)
target_compile_definitions(pliant_gui PRIVATE
  PLIANT_VERSION="${PROJECT_VERSION}"
  PLIANT_SOURCE_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets")
pliant_target_defaults(pliant_gui)

add_executable(pliant
  main.cpp
  bake_command.cpp
  bench_command.cpp
  db_command.cpp
  json_output.cpp
  replay_command.cpp
  report_command.cpp
  rod_command.cpp
  run_command.cpp
  server_command.cpp
  tune_command.cpp
)
target_link_libraries(pliant PRIVATE pliant_gui pliant_curriculum pliant_haptics pliant_core nlohmann_json::nlohmann_json
                             opencv_core opencv_imgproc opencv_imgcodecs)
target_compile_definitions(pliant PRIVATE
  PLIANT_VERSION="${PROJECT_VERSION}"
  PLIANT_SOURCE_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets")
pliant_target_defaults(pliant)
add_dependencies(pliant pliant_locale)
