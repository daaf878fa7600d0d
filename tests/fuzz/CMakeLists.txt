# Fuzz targets (issue 14; tests/fuzz/fuzz_target.h has the design note).
# - Always: pliant_fuzz_replay, which ctest runs over every target's corpora (corpora.txt).
# - With PLIANT_FUZZ=ON (clang; scripts/fuzz configures it): one libFuzzer binary per target,
#   pliant_fuzz_<name>, and pliant_fuzz_all to build them.
set(_fuzz_sources registry.cpp targets/text_formats.cpp targets/binary_formats.cpp)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBPQ REQUIRED IMPORTED_TARGET libpq)
set(_fuzz_libs pliant_curriculum pliant_haptics pliant_core ZLIB::ZLIB PkgConfig::LIBPQ)

add_executable(pliant_fuzz_replay replay_main.cpp ${_fuzz_sources})
target_link_libraries(pliant_fuzz_replay PRIVATE ${_fuzz_libs})
target_compile_definitions(pliant_fuzz_replay PRIVATE PLIANT_FUZZ_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets"
                           PLIANT_FUZZ_ANATOMY_DIR="${PROJECT_BINARY_DIR}/assets/anatomy")
# The scene and scenario targets resolve "@anatomy/" meshes: without them every seed would be
# refused at its first object, and the fuzzing would stop there.
add_dependencies(pliant_fuzz_replay pliant_anatomy_assets)
pliant_target_defaults(pliant_fuzz_replay)

# corpora.txt is read here, at configure time: an edit to it must re-run CMake.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS corpora.txt)
file(STRINGS corpora.txt _fuzz_lines REGEX "^[a-z_]+ ")
set(_fuzz_names "")
foreach(_line IN LISTS _fuzz_lines)
  string(REGEX REPLACE " +" ";" _fields "${_line}")
  list(POP_FRONT _fields _name _accepts)
  list(APPEND _fuzz_names ${_name})
  set(_dirs "")
  foreach(_dir IN LISTS _fields)
    string(REPLACE "{src}" "${PROJECT_SOURCE_DIR}" _dir "${_dir}")
    string(REPLACE "{build}" "${PROJECT_BINARY_DIR}" _dir "${_dir}")
    list(APPEND _dirs "${_dir}")
  endforeach()
  add_test(NAME FuzzReplay.${_name} COMMAND pliant_fuzz_replay --accepts ${_accepts} ${_name} ${_dirs})
  set_tests_properties(FuzzReplay.${_name} PROPERTIES TIMEOUT 600 LABELS fuzz)
endforeach()

if(PLIANT_FUZZ)
  add_custom_target(pliant_fuzz_all)
  foreach(_name IN LISTS _fuzz_names)
    add_executable(pliant_fuzz_${_name} libfuzzer_main.cpp ${_fuzz_sources})
    target_link_libraries(pliant_fuzz_${_name} PRIVATE ${_fuzz_libs})
    target_compile_definitions(pliant_fuzz_${_name} PRIVATE PLIANT_FUZZ_NAME="${_name}"
                               PLIANT_FUZZ_ASSET_DIR="${PROJECT_SOURCE_DIR}/assets"
                               PLIANT_FUZZ_ANATOMY_DIR="${PROJECT_BINARY_DIR}/assets/anatomy")
    add_dependencies(pliant_fuzz_${_name} pliant_anatomy_assets)
    pliant_target_defaults(pliant_fuzz_${_name})
    target_link_options(pliant_fuzz_${_name} PRIVATE -fsanitize=fuzzer)
    add_dependencies(pliant_fuzz_all pliant_fuzz_${_name})
  endforeach()
endif()
