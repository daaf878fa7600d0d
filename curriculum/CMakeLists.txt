# pliant_curriculum: scenario files, exercises and scoring, the trainee database (SQLite), the
# recorder thread, sessions and replay, and the client of the classroom server (PostgreSQL).
# Uses haptics and core; no GL, no UI.
find_package(SQLite3 REQUIRED)
find_package(Threads REQUIRED)
find_package(zstd REQUIRED CONFIG)  # compact recording chunks (recording.h)
# The classroom server (classroom.h): libpq from Debian's libpq-dev, and OpenSSL's SHA-256 for the
# recordings' checksums (libpq-dev depends on libssl-dev).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq)
find_package(OpenSSL REQUIRED)

add_library(pliant_curriculum STATIC
  src/classroom.cpp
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
                                        PRIVATE SQLite::SQLite3 nlohmann_json::nlohmann_json zstd::libzstd_shared
                                                PkgConfig::LIBPQ OpenSSL::Crypto)
target_compile_definitions(pliant_curriculum PRIVATE
  PLIANT_SOURCE_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets")
pliant_target_defaults(pliant_curriculum)
