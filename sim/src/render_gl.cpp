// OpenGL helpers of sim::Renderer: the OSMesa context, GLSL programs, uniforms, the Vertex
// layout, framebuffers.
#include "render_gl.hpp"

#include <cstddef>
#include <stdexcept>
#include <string>

#include "render_geometry.hpp"

namespace sim::render {
namespace {

// Unless the `status` of a shader or program is set, deletes it and throws
// std::runtime_error("Renderer: GLSL <what> error: <the info log>").
void check_status(GLuint object, GLenum status, decltype(&glGetShaderiv) get_iv,
                  decltype(&glGetShaderInfoLog) get_log, decltype(&glDeleteShader) destroy,
                  const char* what) {
  GLint ok = 0;
  get_iv(object, status, &ok);
  if (ok) return;
  std::array<char, 4096> log{};
  get_log(object, static_cast<GLsizei>(log.size()), nullptr, log.data());
  destroy(object);
  throw std::runtime_error(std::string("Renderer: GLSL ") + what + " error: " + log.data());
}

GLuint compile_shader(GLenum type, const char* source) {
  const GLuint shader = glCreateShader(type);
  glShaderSource(shader, 1, &source, nullptr);
  glCompileShader(shader);
  check_status(shader, GL_COMPILE_STATUS, glGetShaderiv, glGetShaderInfoLog, glDeleteShader,
               "compile");
  return shader;
}

}  // namespace

OSMesaContext create_context() {
  const std::array<int, 15> attribs{OSMESA_FORMAT,
                                    OSMESA_RGBA,
                                    OSMESA_DEPTH_BITS,
                                    0,
                                    OSMESA_STENCIL_BITS,
                                    0,
                                    OSMESA_PROFILE,
                                    OSMESA_CORE_PROFILE,
                                    OSMESA_CONTEXT_MAJOR_VERSION,
                                    3,
                                    OSMESA_CONTEXT_MINOR_VERSION,
                                    3,
                                    0,
                                    0,
                                    0};
  const OSMesaContext context = OSMesaCreateContextAttribs(attribs.data(), nullptr);
  if (!context)
    throw std::runtime_error("Renderer: OSMesaCreateContextAttribs failed (OpenGL 3.3 core)");
  return context;
}

GLuint link_program(const char* vs, const char* fs) {
  const GLuint v = compile_shader(GL_VERTEX_SHADER, vs);
  const GLuint f = compile_shader(GL_FRAGMENT_SHADER, fs);
  const GLuint program = glCreateProgram();
  glAttachShader(program, v);
  glAttachShader(program, f);
  glLinkProgram(program);
  glDeleteShader(v);
  glDeleteShader(f);
  check_status(program, GL_LINK_STATUS, glGetProgramiv, glGetProgramInfoLog, glDeleteProgram,
               "link");
  return program;
}

GLint uniform(GLuint program, const char* name) { return glGetUniformLocation(program, name); }

void set_vec3(GLuint program, const char* name, const Eigen::Vector3f& v) {
  glUniform3f(uniform(program, name), v.x(), v.y(), v.z());
}

void set_mat4(GLuint program, const char* name, const Eigen::Matrix4f& m) {
  glUniformMatrix4fv(uniform(program, name), 1, GL_FALSE, m.data());  // Eigen is column-major
}

void set_sampling(GLint filter, GLint wrap) {
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, filter);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, filter);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, wrap);
  glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, wrap);
}

void set_vertex_layout() {
  const auto stride = static_cast<GLsizei>(sizeof(Vertex));
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, stride,
                        reinterpret_cast<const void*>(offsetof(Vertex, position)));
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, stride,
                        reinterpret_cast<const void*>(offsetof(Vertex, normal)));
  glEnableVertexAttribArray(2);
  glVertexAttribPointer(2, 3, GL_FLOAT, GL_FALSE, stride,
                        reinterpret_cast<const void*>(offsetof(Vertex, albedo)));
  glEnableVertexAttribArray(3);
  glVertexAttribIPointer(3, 1, GL_UNSIGNED_INT, stride,
                         reinterpret_cast<const void*>(offsetof(Vertex, semantic_class)));
}

Target make_target(int w, int h) {
  Target t;
  t.width = w;
  t.height = h;
  glGenFramebuffers(1, &t.fbo);
  glBindFramebuffer(GL_FRAMEBUFFER, t.fbo);
  glGenRenderbuffers(4, t.buffers.data());
  const std::array<GLenum, 4> formats{GL_RGBA8, GL_R8UI, GL_R32F, GL_DEPTH_COMPONENT32F};
  const std::array<GLenum, 4> slots{GL_COLOR_ATTACHMENT0, GL_COLOR_ATTACHMENT1,
                                    GL_COLOR_ATTACHMENT2, GL_DEPTH_ATTACHMENT};
  for (int i = 0; i < 4; ++i) {
    glBindRenderbuffer(GL_RENDERBUFFER, t.buffers[i]);
    glRenderbufferStorage(GL_RENDERBUFFER, formats[i], w, h);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, slots[i], GL_RENDERBUFFER, t.buffers[i]);
  }
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
    throw std::runtime_error("Renderer: incomplete framebuffer " + std::to_string(w) + "x" +
                             std::to_string(h));
  }
  return t;
}

void select_outputs(bool colour, bool truth) {
  const GLenum none = GL_NONE;
  const std::array<GLenum, 3> bufs{colour ? GLenum{GL_COLOR_ATTACHMENT0} : none,
                                   truth ? GLenum{GL_COLOR_ATTACHMENT1} : none,
                                   truth ? GLenum{GL_COLOR_ATTACHMENT2} : none};
  glDrawBuffers(3, bufs.data());
}

void clear_target(const Eigen::Vector3f& background) {
  select_outputs(true, true);
  const std::array<GLfloat, 4> colour{background.x(), background.y(), background.z(), 1.0f};
  const std::array<GLuint, 4> no_label{};
  const std::array<GLfloat, 4> no_value{};
  const GLfloat far_depth = 1.0f;
  glClearBufferfv(GL_COLOR, 0, colour.data());
  glClearBufferuiv(GL_COLOR, 1, no_label.data());
  glClearBufferfv(GL_COLOR, 2, no_value.data());
  glClearBufferfv(GL_DEPTH, 0, &far_depth);
}

}  // namespace sim::render
