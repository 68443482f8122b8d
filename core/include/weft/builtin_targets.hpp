// Built-in target surfaces made by code, so that `weft demo` and the tests need no input files.
#pragma once
#include <string>
#include <vector>

#include "weft/mesh_io.hpp"

namespace weft {

// Unit icosphere: the icosahedron subdivided `subdivisions` times, vertices on the unit sphere.
TriangleMesh makeIcosphere(int subdivisions);
// Ellipsoid with semi-axes (a, b, c): a scaled icosphere.
TriangleMesh makeEllipsoid(double a, double b, double c, int subdivisions);
// Names accepted by makeBuiltinTarget: "ellipsoid" (the demo's egg-like target), "sphere".
std::vector<std::string> builtinTargetNames();
// Throws InputError for an unknown name.
TriangleMesh makeBuiltinTarget(const std::string& name);

}  // namespace weft
