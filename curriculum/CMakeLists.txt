# pliant_curriculum: scenario files, exercises and scoring, the trainee database (SQLite), the
# recorder thread, sessions and replay. Uses haptics and core; no GL, no UI.
find_package(SQLite3 REQUIRED)
find_package(Threads REQUIRED)
find_package(zstd REQUIRED CONFIG)  # compact recording chunks (recording.h)

add_library(pliant_curriculum STATIC
  src/database.cpp
  src/recorder.cpp
  src/recording.cpp
  src/scenario.cpp
  src/scenario_writer.cpp
  src/scoring.cpp
  src/session_run.cpp
)
target_include_directories(pliant_curriculum PUBLIC include PRIVATE src)
target_link_libraries(pliant_curriculum PUBLIC pliant_haptics pliant_core Threads::Threads
                                        PRIVATE SQLite::SQLite3 nlohmann_json::nlohmann_json zstd::libzstd_shared)
target_compile_definitions(pliant_curriculum PRIVATE
  PLIANT_SOURCE_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets")
pliant_target_defaults(pliant_curriculum)
