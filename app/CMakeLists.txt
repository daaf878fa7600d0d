# pliant: the command line (and, with a later issue, the training app). Lands in build/bin.
find_package(OpenCV 4 REQUIRED CONFIG COMPONENTS core imgproc imgcodecs)

add_executable(pliant
  main.cpp
  app_paths.cpp
  bake_command.cpp
  bench_command.cpp
  db_command.cpp
  json_output.cpp
  plot.cpp
  replay_command.cpp
  report_command.cpp
  rod_command.cpp
  run_command.cpp
)
target_link_libraries(pliant PRIVATE pliant_curriculum pliant_haptics pliant_core nlohmann_json::nlohmann_json
                             opencv_core opencv_imgproc opencv_imgcodecs)
target_compile_definitions(pliant PRIVATE
  PLIANT_VERSION="${PROJECT_VERSION}"
  PLIANT_SOURCE_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets")
pliant_target_defaults(pliant)
