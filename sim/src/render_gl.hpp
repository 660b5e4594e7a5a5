#pragma once
// The OpenGL side of sim::Renderer (internal to sim/src/render*.cpp): the OSMesa/GL headers,
// the context, shader programs, uniforms, the Vertex layout and off-screen framebuffers. Needs a
// current context (Renderer::Impl::make_current) for everything but create_context.

// osmesa.h brings gl.h, which glext.h needs first: keep this order.
// clang-format off
#define GL_GLEXT_PROTOTYPES 1
#include <GL/osmesa.h>
#include <GL/glext.h>
// clang-format on

#include <Eigen/Core>
#include <array>

namespace sim::render {

// A new OpenGL 3.3 core profile context (OSMesa, RGBA, no depth or stencil buffer of its own:
// all rendering goes to framebuffer objects). Throws std::runtime_error where none can be made.
OSMesaContext create_context();

// Compiles and links a vertex and a fragment shader; throws std::runtime_error with the GLSL log.
GLuint link_program(const char* vs, const char* fs);

GLint uniform(GLuint program, const char* name);  // the location of a uniform
void set_vec3(GLuint program, const char* name, const Eigen::Vector3f& v);
void set_mat4(GLuint program, const char* name, const Eigen::Matrix4f& m);

// The bound GL_TEXTURE_2D's min and mag filter and its s and t wrap modes.
void set_sampling(GLint filter, GLint wrap);

// Points attributes 0-3 (position, normal, albedo, class: render_geometry.hpp's Vertex) of the
// bound vertex array at the bound GL_ARRAY_BUFFER.
void set_vertex_layout();

// An off-screen framebuffer: colour (RGBA8), label (R8UI), value (R32F), depth.
struct Target {
  GLuint fbo = 0;
  std::array<GLuint, 4> buffers{};
  int width = 0, height = 0;
};

Target make_target(int w, int h);

// Which outputs of the bound target the next draws write: colour (attachment 0) and/or the truth
// (label and value, attachments 1 and 2).
void select_outputs(bool colour, bool truth);

// Clears colour to `background`, labels and values to 0 (sky, nothing) and depth to far.
void clear_target(const Eigen::Vector3f& background);

}  // namespace sim::render
