cmake_minimum_required(VERSION 3.25)
project(Pliant VERSION 0.1.0 LANGUAGES CXX)

# ---- Options -------------------------------------------------------------------------------------
option(PLIANT_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" OFF)
option(PLIANT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(PLIANT_FUZZ "Build the libFuzzer targets (clang; everything with ASan, UBSan and fuzzer coverage)" OFF)
option(PLIANT_BUILD_TESTS "Build the test suite" ${PROJECT_IS_TOP_LEVEL})
option(PLIANT_BUILD_BENCHMARKS "Build the benchmarks (needs Google Benchmark and LAPACK)" ${PROJECT_IS_TOP_LEVEL})

if(PLIANT_FUZZ AND NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "PLIANT_FUZZ=ON needs clang (libFuzzer): configure with "
                      "CXX=clang++, or run scripts/fuzz, which does")
endif()

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Executables land in build/bin.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# ---- Dependencies (Debian 12 packages; see scripts/install-deps) ---------------------------------
find_package(Eigen3 3.4 REQUIRED CONFIG)
find_package(nlohmann_json 3.10 REQUIRED CONFIG)
find_package(assimp 5.2 REQUIRED CONFIG)
find_package(ZLIB REQUIRED)

# ---- Per-target settings --------------------------------------------------------------------------
# C++17, no extensions, warnings on; -ffp-contract=off keeps results bit-identical across builds.
function(pliant_target_defaults target)
  target_compile_features(${target} PUBLIC cxx_std_17)
  set_target_properties(${target} PROPERTIES CXX_EXTENSIONS OFF)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -ffp-contract=off)
  if(PLIANT_WARNINGS_AS_ERRORS)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  if(PLIANT_FUZZ)
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer-no-link,address,undefined
                                             -fno-sanitize-recover=all -fno-omit-frame-pointer)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  elseif(PLIANT_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-sanitize-recover=all
                                             -fno-omit-frame-pointer)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
endfunction()

add_subdirectory(core)
add_subdirectory(assets)
add_subdirectory(haptics)
add_subdirectory(curriculum)
add_subdirectory(i18n)
add_subdirectory(app)

if(PLIANT_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()

if(PLIANT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
