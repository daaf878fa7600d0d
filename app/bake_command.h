#pragma once
/// \file bake_command.h
/// `pliant bake INPUT --out FILE [options]`: import a mesh file (STL, OBJ, PLY, glTF), bake each
/// body (repairs, orientation, holes, simplification: mesh_bake.h), build its BVH and bounding
/// sphere and save the collision bodies as a baked mesh file (baked_mesh.h), reporting every
/// repair. `pliant bake --verify FILE`: load a baked file with every check and print its summary.
///
/// Units: glTF files are in metres by their specification; STL, OBJ and PLY carry no unit and are
/// read as millimetres (dental and CT exports are) unless --units says otherwise. The report says
/// which unit was used and whether it was the default, and warns when the result is implausibly
/// large or small for anatomy (an unnoticed wrong unit).
///
/// Exit codes (exit_codes.h): 0 baked (or verified); 2 bad command line, unreadable or invalid
/// input mesh, unwritable output, or an invalid baked file for --verify (one line on stderr naming
/// the file, the field and the rule); 3 a valid input the bake could not turn into a collision
/// model (e.g. every component was debris). On any failure the output file is not written (an
/// existing one is left as it was).

#include <string>
#include <vector>

namespace pliant::app {

/// Runs `pliant bake` with the arguments after "bake". Returns the exit code.
int RunBakeCommand(const std::vector<std::string>& args);

}  // namespace pliant::app
