#pragma once
// The GLSL 330 core programs of sim::Renderer (internal to sim/src/render*.cpp), each returned as
// the complete source text that is compiled: the shared sources and the #defines that specialise
// them per material, season and shadow mode are in render_shaders.cpp.

#include <string>

#include "sim/appearance.hpp"

namespace sim::render {

// The scene vertex shader, shared by the surface, label, shadow and ground programs; with the
// sun's visibility per vertex for SHADOWS == 3 (the vegetation program) when `vertex_sun`.
std::string scene_vs(bool vertex_sun);

// The surface (colour) program of one Material: kSurfaceFs with its compile-time constants.
// shadows: 0 none, 1 the shadow map per pixel, 2 the baked ground visibility, 3 per vertex.
std::string surface_fs(int material, const Appearance& appearance, int shadows);

std::string label_fs();                   // ground truth only: class id and depth/height
std::string shadow_fs(bool see_through);  // the sun's depth pass
std::string ground_fs();                  // the ground's sun visibility, baked from above
std::string sky_vs();                     // the sky gradient behind perspective views
std::string sky_fs();

}  // namespace sim::render
