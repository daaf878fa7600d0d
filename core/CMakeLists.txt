# pliant_core: rod model and solvers, meshes and collision. Plain data and functions; no GL, GLFW,
# SQLite or threads. assimp is private (mesh_import.cpp only); CGAL is confined to one translation
# unit (mesh_bake_cgal.cpp, an object library) so its flags (-frounding-math) and its ~70 s compile
# touch nothing else.
find_package(CGAL 5.5 REQUIRED CONFIG)
set(CGAL_DO_NOT_WARN_ABOUT_CMAKE_BUILD_TYPE TRUE)
add_library(pliant_core_cgal OBJECT src/mesh_bake_cgal.cpp)
target_include_directories(pliant_core_cgal PRIVATE include src)
target_link_libraries(pliant_core_cgal PRIVATE CGAL::CGAL Eigen3::Eigen)
pliant_target_defaults(pliant_core_cgal)
set_target_properties(pliant_core_cgal PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(pliant_core STATIC
  $<TARGET_OBJECTS:pliant_core_cgal>
  src/baked_mesh.cpp
  src/baked_mesh_summary.cpp
  src/band_lu.cpp
  src/beam_element.cpp
  src/bounding_sphere.cpp
  src/child_process.cpp
  src/capsule_mesh_query.cpp
  src/corotational_contact_step.cpp
  src/corotational_rod.cpp
  src/distance_field.cpp
  src/force_filter.cpp
  src/instrument_preset.cpp
  src/linear_rod.cpp
  src/mesh_import.cpp
  src/rod_collision.cpp
  src/json_nesting.cpp
  src/rod_config.cpp
  src/user_file.cpp
  src/rod_contact.cpp
  src/rod_contact_step.cpp
  src/rod_loads.cpp
  src/rod_model.cpp
  src/rod_problem.cpp
  src/rotation.cpp
  src/seed_procedure.cpp
  src/tool_step.cpp
  src/triangle_bvh.cpp
  src/triangle_mesh.cpp
)
target_include_directories(pliant_core PUBLIC include PRIVATE src)
target_link_libraries(pliant_core PUBLIC Eigen3::Eigen PRIVATE nlohmann_json::nlohmann_json assimp::assimp
                                         $<LINK_ONLY:CGAL::CGAL> ZLIB::ZLIB)
pliant_target_defaults(pliant_core)
