# pliant_bench: the rod solver and contact benchmarks (docs/PERFORMANCE.md). LAPACK, CGAL's AABB
# tree, FCL and (when installed) MuJoCo are benchmark peers only; CGAL sits in one translation unit
# (cgal_peer.cpp), MuJoCo in mujoco_peer.cpp.
find_package(benchmark CONFIG REQUIRED)
find_package(LAPACK REQUIRED)
find_package(fcl 0.7 REQUIRED CONFIG)

add_library(pliant_bench_cgal OBJECT cgal_peer.cpp)
target_link_libraries(pliant_bench_cgal PRIVATE pliant_core CGAL::CGAL)
pliant_target_defaults(pliant_bench_cgal)

add_executable(pliant_bench
  $<TARGET_OBJECTS:pliant_bench_cgal>
  allocation_counter.cpp
  contact_cases.cpp
  contact_report.cpp
  fcl_peer.cpp
  frame_bench.cpp
  lapack_info.cpp
  pliant_bench_main.cpp
  record_bench.cpp
  rod_cases.cpp
  rod_reporter.cpp
  rod_scene.cpp
  sync_bench.cpp
  tick_bench.cpp
)
target_link_libraries(pliant_bench PRIVATE pliant_curriculum pliant_haptics pliant_core benchmark::benchmark LAPACK::LAPACK fcl
                                           nlohmann_json::nlohmann_json $<LINK_ONLY:CGAL::CGAL>
                                           ${CMAKE_DL_LIBS})
# The classroom sync benchmark talks to its PostgreSQL directly (libpq) and starts it with scripts/pg-cluster.
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq)
target_link_libraries(pliant_bench PRIVATE PkgConfig::LIBPQ)
target_compile_definitions(pliant_bench PRIVATE PLIANT_PG_CLUSTER="${PROJECT_SOURCE_DIR}/scripts/pg-cluster")
target_compile_definitions(pliant_bench PRIVATE PLIANT_SOURCE_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets"
                                                PLIANT_BENCH_LOCALE_DIR="${PROJECT_BINARY_DIR}/locale")
# MuJoCo (Debian libmujoco-dev 2.2) as a peer of the tick, only where it is installed
# (mujoco_peer.cpp). Found by header and library: Debian's mujocoConfig.cmake names
# /usr/include/libqhull_r/, which only libqhull-dev installs, and CMake rejects the target without it.
find_path(PLIANT_MUJOCO_INCLUDE_DIR mujoco/mujoco.h)
find_library(PLIANT_MUJOCO_LIBRARY mujoco)
if(PLIANT_MUJOCO_INCLUDE_DIR AND PLIANT_MUJOCO_LIBRARY)
  target_sources(pliant_bench PRIVATE mujoco_peer.cpp)
  target_include_directories(pliant_bench SYSTEM PRIVATE ${PLIANT_MUJOCO_INCLUDE_DIR})
  target_link_libraries(pliant_bench PRIVATE ${PLIANT_MUJOCO_LIBRARY})
  target_compile_definitions(pliant_bench PRIVATE PLIANT_HAVE_MUJOCO)
  message(STATUS "pliant_bench: MuJoCo peer enabled (${PLIANT_MUJOCO_LIBRARY})")
else()
  message(STATUS "pliant_bench: MuJoCo not found (libmujoco-dev): no MuJoCo peer")
endif()
# The frame benchmark renders the training app's 3D view and an ImGui frame (pliant_gui).
target_link_libraries(pliant_bench PRIVATE pliant_gui)
add_dependencies(pliant_bench pliant_anatomy_assets pliant_locale)
pliant_target_defaults(pliant_bench)
# The allocation counter wraps malloc, which the sanitizers interpose too.
if(NOT PLIANT_SANITIZE)
  target_compile_definitions(pliant_bench PRIVATE PLIANT_BENCH_COUNT_ALLOCATIONS)
endif()

# Smoke test: the benchmark runs and prints valid JSON with every case; no time is asserted.
if(PLIANT_BUILD_TESTS)
  enable_testing()
  add_test(NAME BenchRodSmoke
           COMMAND pliant_bench rod --quick --json --benchmark_min_time=0.001)
  add_test(NAME BenchRodSmokeJson
           COMMAND ${CMAKE_COMMAND} -DBENCH=$<TARGET_FILE:pliant_bench>
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/check_bench_json.cmake)
  add_test(NAME BenchContactSmoke
           COMMAND pliant_bench contact --quick --json --benchmark_min_time=0.001)
  set_tests_properties(BenchRodSmoke BenchRodSmokeJson PROPERTIES TIMEOUT 60)
  add_test(NAME BenchTickSmoke COMMAND pliant_bench tick --quick --json)
  add_test(NAME BenchTickTargetsJson
           COMMAND ${CMAKE_COMMAND} -DBENCH=$<TARGET_FILE:pliant_bench>
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/check_tick_json.cmake)
  add_test(NAME BenchRecordSmoke COMMAND pliant_bench record --quick --json)
  # A private PostgreSQL cluster of its own: 4 stations pushing at once; every session arrives once.
  add_test(NAME BenchSyncSmoke COMMAND pliant_bench sync --quick --json)
  set_tests_properties(BenchSyncSmoke PROPERTIES TIMEOUT 180)
  # Needs a display: the one there is, or a private Xvfb (the GUI tests' wrapper).
  add_test(NAME BenchFrameSmoke COMMAND ${PROJECT_SOURCE_DIR}/tests/app/gui/with_display.sh
                                        $<TARGET_FILE:pliant_bench> frame --quick --json)
  set_tests_properties(BenchFrameSmoke PROPERTIES TIMEOUT 120)
  set_tests_properties(BenchRecordSmoke PROPERTIES TIMEOUT 120)
  set_tests_properties(BenchContactSmoke BenchTickSmoke BenchTickTargetsJson PROPERTIES TIMEOUT 120)
  if(PLIANT_SANITIZE)
    # Under ASan + UBSan the quick tick benchmark (every scene, both models) runs about 5x slower.
    set_tests_properties(BenchTickSmoke BenchTickTargetsJson PROPERTIES TIMEOUT 900)
  endif()
endif()
