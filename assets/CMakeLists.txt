# Procedural anatomy (issue 3): the project's own code that generates anatomy meshes.
#   pliant_anatomy        static library (namespace pliant::assets): meshes + geometric data
#   pliant_make_anatomy   generator: binary STL (mm, through assimp's exporter) + JSON sidecars
#   pliant_anatomy_assets runs the generator at build time into ${PROJECT_BINARY_DIR}/assets/anatomy
add_library(pliant_anatomy STATIC
  procedural/canal_tooth.cpp
  procedural/molar_crown.cpp
  procedural/molar_gingiva.cpp
  procedural/ring_mesh.cpp
  procedural/sulcus_scene.cpp
  procedural/tooth_shape.cpp
  procedural/vessel_scene.cpp
)
target_include_directories(pliant_anatomy PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(pliant_anatomy PUBLIC pliant_core Eigen3::Eigen)
pliant_target_defaults(pliant_anatomy)

# The generator: assimp (STL export) and JSON stay out of the library.
add_executable(pliant_make_anatomy procedural/make_anatomy_main.cpp)
target_link_libraries(pliant_make_anatomy PRIVATE pliant_anatomy assimp::assimp nlohmann_json::nlohmann_json)
pliant_target_defaults(pliant_make_anatomy)

# Generated at build time (part of ALL), again whenever the generator changes.
set(PLIANT_ANATOMY_DIR "${PROJECT_BINARY_DIR}/assets/anatomy" CACHE INTERNAL "Generated procedural anatomy")
set(_pliant_anatomy_files molar_crown.stl molar_crown.json molar_gingiva.stl molar_gingiva.json canal_tooth.stl canal_tooth.json
    sulcus_tooth.stl sulcus_gingiva.stl sulcus.json vessel.stl vessel.json)
list(TRANSFORM _pliant_anatomy_files PREPEND "${PLIANT_ANATOMY_DIR}/" OUTPUT_VARIABLE _pliant_anatomy_outputs)
add_custom_command(
  OUTPUT ${_pliant_anatomy_outputs}
  COMMAND pliant_make_anatomy --out "${PLIANT_ANATOMY_DIR}"
  DEPENDS pliant_make_anatomy
  COMMENT "Generating procedural anatomy in ${PLIANT_ANATOMY_DIR}"
  VERBATIM)
add_custom_target(pliant_anatomy_assets ALL DEPENDS ${_pliant_anatomy_outputs})
