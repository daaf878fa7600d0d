// The 3D view (view3d.h): OpenGL 3.3 core into an offscreen framebuffer, an orbit camera, picking.
//
// Index:
//   [Colours]   anatomy, zone, instrument colours and the rule that picks them
//   [Camera]    orbit camera, view and projection matrices
//   [GL]        shader program, buffers, the offscreen target
//   [Scene]     object meshes uploaded once per scene, zones, highlight
//   [Render]    per-frame geometry (rod, handle, contacts, arrows, ghost) and the draw
//   [ImGui]     the image in a window and the camera's mouse input
//   [Queries]   Project, Pick, ReadPixels
#define GL_GLEXT_PROTOTYPES
#include "view3d.h"

#include <GL/gl.h>
#include <GL/glext.h>
#include <imgui.h>
#include <imgui_internal.h>

#include <algorithm>
#include <limits>
#include <cctype>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include <Eigen/Geometry>
#include <opencv2/imgproc.hpp>

#include "gl_geometry.h"
#include "pliant/core/rod_collision.h"
#include "pliant/core/rod_model.h"
#include "pliant/curriculum/scenario.h"

namespace pliant::app::gui {
namespace {

// ---- [Colours] ---------------------------------------------------------------------------------

constexpr Rgba kEnamel = {0.93f, 0.89f, 0.78f, 1.0f};      // ivory
constexpr Rgba kGingiva = {0.88f, 0.52f, 0.56f, 1.0f};     // pink
constexpr Rgba kVessel = {0.78f, 0.30f, 0.30f, 1.0f};      // vessel wall red
constexpr Rgba kTargetTint = {0.25f, 0.85f, 0.35f, 1.0f};  // target zone green
constexpr Rgba kForbiddenTint = {0.95f, 0.18f, 0.15f, 1.0f};  // forbidden zone red
constexpr Rgba kHighlight = {1.0f, 0.85f, 0.10f, 1.0f};    // editor pick yellow
constexpr Rgba kRod = {0.45f, 0.62f, 0.95f, 1.0f};         // steel blue
constexpr Rgba kHandle = {0.50f, 0.52f, 0.56f, 1.0f};      // grey
constexpr Rgba kContact = {1.0f, 0.90f, 0.15f, 1.0f};      // yellow
constexpr Rgba kContactArrow = {1.0f, 0.55f, 0.10f, 1.0f}; // orange
constexpr Rgba kHandleArrow = {0.95f, 0.25f, 0.85f, 1.0f}; // magenta
constexpr Rgba kGhost = {0.70f, 0.90f, 1.0f, 0.28f};       // pale cyan, translucent
constexpr Rgba kPath = {0.30f, 0.55f, 1.0f, 0.16f};        // path corridor, translucent blue
constexpr float kZoneAlpha = 0.28f;     // sphere / box / tube zones
constexpr float kTintMix = 0.7f;        // zone tint over the anatomy colour
constexpr float kInsideAlpha = 0.32f;   // objects of canal / navigation scenarios, vessels
constexpr float kClearColor[3] = {0.13f, 0.14f, 0.16f};
constexpr double kContactRadiusM = 0.35e-3;
constexpr double kArrowShaftRadiusM = 0.12e-3;
constexpr double kFallbackRodRadiusM = 0.5e-3;
constexpr double kCreaseCos = 0.5;  // cos 60 degrees: sharper corners keep the face normal

bool NameHas(const std::string& lower, std::initializer_list<const char*> words) {
  for (const char* w : words) {
    if (lower.find(w) != std::string::npos) return true;
  }
  return false;
}

// The anatomy colour of a scene object and whether it is translucent (see the header).
Rgba ObjectColour(const haptics::SceneObjectSpec& object, bool* translucent) {
  std::string lower = object.name;
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  *translucent = false;
  if (NameHas(lower, {"gingiva", "gum", "soft"})) return kGingiva;
  if (NameHas(lower, {"vessel", "lumen", "artery", "vein"})) {
    *translucent = true;
    return kVessel;
  }
  if (NameHas(lower, {"crown", "tooth", "enamel", "molar", "dentin"})) return kEnamel;
  return object.material.stiffness_n_per_m < 1000.0 ? kGingiva : kEnamel;
}

Rgba Mix(const Rgba& a, const Rgba& b, float t) {
  Rgba c;
  for (int i = 0; i < 3; ++i) c[i] = a[i] + (b[i] - a[i]) * t;
  c[3] = a[3];
  return c;
}

// ---- [Camera] helpers (double precision; the GL gets floats) -----------------------------------

struct CameraBasis {
  Eigen::Vector3d eye, right, up, forward;
};

CameraBasis Basis(const Camera& c) {
  Eigen::Vector3d u = c.world_up;
  if (!(u.norm() > 0.0) || !u.allFinite()) u = Eigen::Vector3d::UnitY();
  u.normalize();
  // The reference horizontal axis: the world axis after the one most aligned with up.
  int i_up = 0;
  u.cwiseAbs().maxCoeff(&i_up);
  Eigen::Vector3d h0 = Eigen::Vector3d::Unit((i_up + 1) % 3);
  h0 = (h0 - h0.dot(u) * u).normalized();
  const Eigen::Vector3d h1 = u.cross(h0);
  const double pitch = std::clamp(c.pitch_rad, -1.5697, 1.5697);
  const Eigen::Vector3d dir = std::cos(pitch) * (std::cos(c.yaw_rad) * h0 + std::sin(c.yaw_rad) * h1) +
                              std::sin(pitch) * u;
  CameraBasis b;
  b.eye = c.target_m + std::max(c.distance_m, 1e-9) * dir;
  b.forward = -dir;
  b.right = b.forward.cross(u).normalized();
  b.up = b.right.cross(b.forward);
  return b;
}

double NearPlane(const Camera& c) { return std::max(c.distance_m, 1e-9) * 0.01; }
double FarPlane(const Camera& c) { return std::max(c.distance_m, 1e-9) * 100.0; }

Eigen::Matrix4d ViewMatrixD(const Camera& c) {
  const CameraBasis b = Basis(c);
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.block<1, 3>(0, 0) = b.right.transpose();
  m.block<1, 3>(1, 0) = b.up.transpose();
  m.block<1, 3>(2, 0) = -b.forward.transpose();
  m(0, 3) = -b.right.dot(b.eye);
  m(1, 3) = -b.up.dot(b.eye);
  m(2, 3) = b.forward.dot(b.eye);
  return m;
}

Eigen::Matrix4d ProjectionMatrixD(const Camera& c, double aspect) {
  const double f = 1.0 / std::tan(0.5 * std::clamp(c.fov_y_rad, 1e-3, 3.1));
  const double n = NearPlane(c), fa = FarPlane(c);
  Eigen::Matrix4d p = Eigen::Matrix4d::Zero();
  p(0, 0) = f / (aspect > 0.0 ? aspect : 1.0);
  p(1, 1) = f;
  p(2, 2) = (fa + n) / (n - fa);
  p(2, 3) = 2.0 * fa * n / (n - fa);
  p(3, 2) = -1.0;
  return p;
}

// ---- [GL] --------------------------------------------------------------------------------------

const char* const kVertexShader = R"(#version 330 core
layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec4 a_color;
uniform mat4 u_view_proj;
out vec3 v_position;
out vec3 v_normal;
out vec4 v_color;
void main() {
  v_position = a_position;
  v_normal = a_normal;
  v_color = a_color;
  gl_Position = u_view_proj * vec4(a_position, 1.0);
}
)";

// Blinn-Phong with a headlight (at the eye) and a key light (a direction above left of the
// camera); two-sided (the normal faces the viewer), so open surfaces light from both sides.
const char* const kFragmentShader = R"(#version 330 core
in vec3 v_position;
in vec3 v_normal;
in vec4 v_color;
uniform vec3 u_eye;
uniform vec3 u_key_dir;
uniform float u_alpha;
uniform float u_specular;
uniform float u_shininess;
out vec4 o_color;
void main() {
  vec3 n = normalize(v_normal);
  vec3 v = normalize(u_eye - v_position);
  if (dot(n, v) < 0.0) n = -n;
  vec3 l = normalize(u_key_dir);
  float head = max(dot(n, v), 0.0);
  float key = max(dot(n, l), 0.0);
  vec3 h = normalize(l + v);
  float spec = u_specular * (pow(max(dot(n, h), 0.0), u_shininess) + 0.6 * pow(head, u_shininess));
  vec3 c = v_color.rgb * (0.20 + 0.50 * head + 0.42 * key) + vec3(spec);
  o_color = vec4(min(c, vec3(1.0)), v_color.a * u_alpha);
}
)";

core::Status CompileShader(GLenum kind, const char* source, GLuint* out) {
  const GLuint s = glCreateShader(kind);
  glShaderSource(s, 1, &source, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[2048] = {0};
    glGetShaderInfoLog(s, sizeof(log) - 1, nullptr, log);
    glDeleteShader(s);
    return core::Status::Error(std::string("3D view: ") +
                               (kind == GL_VERTEX_SHADER ? "vertex" : "fragment") +
                               " shader does not compile: " + log);
  }
  *out = s;
  return core::Status::Ok();
}

// A vertex array with one interleaved GlVertex buffer.
struct GlBuffer {
  GLuint vao = 0, vbo = 0;
  GLsizei count = 0;
  void Create() {
    if (vao != 0) return;
    glGenVertexArrays(1, &vao);
    glGenBuffers(1, &vbo);
    glBindVertexArray(vao);
    glBindBuffer(GL_ARRAY_BUFFER, vbo);
    const GLsizei stride = sizeof(GlVertex);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, stride,
                          reinterpret_cast<void*>(offsetof(GlVertex, position)));
    glEnableVertexAttribArray(1);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, stride,
                          reinterpret_cast<void*>(offsetof(GlVertex, normal)));
    glEnableVertexAttribArray(2);
    glVertexAttribPointer(2, 4, GL_FLOAT, GL_FALSE, stride,
                          reinterpret_cast<void*>(offsetof(GlVertex, color)));
    glBindVertexArray(0);
  }
  void Upload(const std::vector<GlVertex>& v, GLenum usage) {
    Create();
    glBindBuffer(GL_ARRAY_BUFFER, vbo);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(v.size() * sizeof(GlVertex)),
                 v.empty() ? nullptr : v.data(), usage);
    count = static_cast<GLsizei>(v.size());
  }
  void Draw(GLint first, GLsizei n) const {
    if (vao == 0 || n <= 0) return;
    glBindVertexArray(vao);
    glDrawArrays(GL_TRIANGLES, first, n);
  }
  void Destroy() {
    if (vbo != 0) glDeleteBuffers(1, &vbo);
    if (vao != 0) glDeleteVertexArrays(1, &vao);
    vao = vbo = 0;
    count = 0;
  }
};

// The GL state ImGui (and any caller) relies on, saved before a Render and restored after it.
struct SavedGlState {
  GLint draw_fbo = 0, read_fbo = 0, program = 0, vao = 0, array_buffer = 0;
  GLint viewport[4] = {0, 0, 0, 0};
  GLboolean depth_test = GL_FALSE, blend = GL_FALSE, cull = GL_FALSE, scissor = GL_FALSE;
  GLboolean depth_mask = GL_TRUE;
  GLint blend_src_rgb = 0, blend_dst_rgb = 0, blend_src_a = 0, blend_dst_a = 0;
  GLfloat clear_color[4] = {0, 0, 0, 0};
  void Save() {
    glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &draw_fbo);
    glGetIntegerv(GL_READ_FRAMEBUFFER_BINDING, &read_fbo);
    glGetIntegerv(GL_CURRENT_PROGRAM, &program);
    glGetIntegerv(GL_VERTEX_ARRAY_BINDING, &vao);
    glGetIntegerv(GL_ARRAY_BUFFER_BINDING, &array_buffer);
    glGetIntegerv(GL_VIEWPORT, viewport);
    depth_test = glIsEnabled(GL_DEPTH_TEST);
    blend = glIsEnabled(GL_BLEND);
    cull = glIsEnabled(GL_CULL_FACE);
    scissor = glIsEnabled(GL_SCISSOR_TEST);
    glGetBooleanv(GL_DEPTH_WRITEMASK, &depth_mask);
    glGetIntegerv(GL_BLEND_SRC_RGB, &blend_src_rgb);
    glGetIntegerv(GL_BLEND_DST_RGB, &blend_dst_rgb);
    glGetIntegerv(GL_BLEND_SRC_ALPHA, &blend_src_a);
    glGetIntegerv(GL_BLEND_DST_ALPHA, &blend_dst_a);
    glGetFloatv(GL_COLOR_CLEAR_VALUE, clear_color);
  }
  static void Enable(GLenum cap, GLboolean on) { on ? glEnable(cap) : glDisable(cap); }
  void Restore() const {
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, static_cast<GLuint>(draw_fbo));
    glBindFramebuffer(GL_READ_FRAMEBUFFER, static_cast<GLuint>(read_fbo));
    glUseProgram(static_cast<GLuint>(program));
    glBindVertexArray(static_cast<GLuint>(vao));
    glBindBuffer(GL_ARRAY_BUFFER, static_cast<GLuint>(array_buffer));
    glViewport(viewport[0], viewport[1], viewport[2], viewport[3]);
    Enable(GL_DEPTH_TEST, depth_test);
    Enable(GL_BLEND, blend);
    Enable(GL_CULL_FACE, cull);
    Enable(GL_SCISSOR_TEST, scissor);
    glDepthMask(depth_mask);
    glBlendFuncSeparate(static_cast<GLenum>(blend_src_rgb), static_cast<GLenum>(blend_dst_rgb),
                        static_cast<GLenum>(blend_src_a), static_cast<GLenum>(blend_dst_a));
    glClearColor(clear_color[0], clear_color[1], clear_color[2], clear_color[3]);
  }
};

// Möller-Trumbore ray-triangle intersection, two-sided: the ray parameter t > 0 or -1.
double RayTriangle(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& a,
                   const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d e1 = b - a, e2 = c - a;
  const Eigen::Vector3d p = d.cross(e2);
  const double det = e1.dot(p);
  if (std::abs(det) < 1e-30) return -1.0;
  const double inv = 1.0 / det;
  const Eigen::Vector3d s = o - a;
  const double u = s.dot(p) * inv;
  if (u < 0.0 || u > 1.0) return -1.0;
  const Eigen::Vector3d q = s.cross(e1);
  const double v = d.dot(q) * inv;
  if (v < 0.0 || u + v > 1.0) return -1.0;
  const double t = e2.dot(q) * inv;
  return t > 0.0 ? t : -1.0;
}

}  // namespace

// ---- [Camera] ----------------------------------------------------------------------------------

Eigen::Vector3d Camera::Eye() const { return Basis(*this).eye; }
Eigen::Matrix4f Camera::ViewMatrix() const { return ViewMatrixD(*this).cast<float>(); }
Eigen::Matrix4f Camera::ProjectionMatrix(double aspect) const {
  return ProjectionMatrixD(*this, aspect).cast<float>();
}
Eigen::Vector3d Camera::Right() const { return Basis(*this).right; }
Eigen::Vector3d Camera::Up() const { return Basis(*this).up; }
Eigen::Vector3d Camera::Forward() const { return Basis(*this).forward; }

// ---- Impl --------------------------------------------------------------------------------------

struct View3D::Impl {
  Camera camera;

  // GL objects.
  bool initialised = false;
  GLuint program = 0;
  GLint u_view_proj = -1, u_eye = -1, u_key_dir = -1, u_alpha = -1, u_specular = -1,
        u_shininess = -1;
  GLuint resolve_fbo = 0, color_tex = 0, resolve_depth = 0;
  GLuint ms_fbo = 0, ms_color = 0, ms_depth = 0;
  int target_w = 0, target_h = 0, target_samples = -1;
  int samples = 4;
  GlBuffer dynamic;       // per-frame geometry: opaque first, then translucent
  GlBuffer zones;         // translucent zone solids of the scenario
  std::vector<GlVertex> opaque_scratch, translucent_scratch;

  // Scene.
  const haptics::LoadedScene* scene = nullptr;
  const curriculum::LoadedScenario* scenario = nullptr;
  struct Object {
    GlBuffer buffer;
    std::vector<Rgba> triangle_colour;  // anatomy colour with zone tints (no highlight)
    bool translucent = false;
    float specular = 0.25f;
  };
  std::vector<Object> objects;
  int highlight_object = -1;
  View3D::ZoneStats zone_stats;
  std::vector<int> highlight_triangles;
  Eigen::Vector3d bbox_min = Eigen::Vector3d::Constant(-0.01);
  Eigen::Vector3d bbox_max = Eigen::Vector3d::Constant(0.01);
  bool has_bbox = false;

  // Instrument.
  bool has_rod_model = false;
  double rod_length_m = 0.0;
  std::vector<double> rod_node_arc_m, rod_node_radius_m;
  std::vector<Eigen::Vector3d> rod_rest_m;  // handle frame
  Eigen::Vector3d handle_back = Eigen::Vector3d::UnitZ();  // handle frame, unit
  core::Pose mount;

  // Last render.
  Camera render_camera;
  int render_w = 0, render_h = 0;
  Eigen::Matrix4d render_view_proj = Eigen::Matrix4d::Identity();
  std::array<float, 4> image_rect = {0, 0, 0, 0};

  ~Impl() { DestroyGl(); }

  void DestroyGl() {
    if (!initialised) return;
    for (Object& o : objects) o.buffer.Destroy();
    dynamic.Destroy();
    zones.Destroy();
    DestroyTarget();
    if (program != 0) glDeleteProgram(program);
    program = 0;
    initialised = false;
  }

  void DestroyTarget() {
    if (resolve_fbo != 0) glDeleteFramebuffers(1, &resolve_fbo);
    if (ms_fbo != 0) glDeleteFramebuffers(1, &ms_fbo);
    if (color_tex != 0) glDeleteTextures(1, &color_tex);
    GLuint rbs[3] = {resolve_depth, ms_color, ms_depth};
    for (GLuint rb : rbs) {
      if (rb != 0) glDeleteRenderbuffers(1, &rb);
    }
    resolve_fbo = ms_fbo = color_tex = resolve_depth = ms_color = ms_depth = 0;
    target_w = target_h = 0;
    target_samples = -1;
  }

  // The offscreen target of w x h: a colour texture (what ImGui shows) with a depth buffer, and
  // when multisampling a multisampled colour + depth framebuffer resolved into it.
  void EnsureTarget(int w, int h) {
    const int want = samples > 1 ? samples : 0;
    if (w == target_w && h == target_h && want == target_samples && resolve_fbo != 0) return;
    DestroyTarget();
    glGenTextures(1, &color_tex);
    glBindTexture(GL_TEXTURE_2D, color_tex);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, w, h, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    glBindTexture(GL_TEXTURE_2D, 0);
    glGenFramebuffers(1, &resolve_fbo);
    glBindFramebuffer(GL_FRAMEBUFFER, resolve_fbo);
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, color_tex, 0);
    glGenRenderbuffers(1, &resolve_depth);
    glBindRenderbuffer(GL_RENDERBUFFER, resolve_depth);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, w, h);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, resolve_depth);
    target_w = w;
    target_h = h;
    target_samples = want;
    if (want > 0) {
      GLint max_samples = 0;
      glGetIntegerv(GL_MAX_SAMPLES, &max_samples);
      const int n = std::min(want, static_cast<int>(max_samples));
      if (n > 1) {
        glGenFramebuffers(1, &ms_fbo);
        glBindFramebuffer(GL_FRAMEBUFFER, ms_fbo);
        glGenRenderbuffers(1, &ms_color);
        glBindRenderbuffer(GL_RENDERBUFFER, ms_color);
        glRenderbufferStorageMultisample(GL_RENDERBUFFER, n, GL_RGBA8, w, h);
        glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, ms_color);
        glGenRenderbuffers(1, &ms_depth);
        glBindRenderbuffer(GL_RENDERBUFFER, ms_depth);
        glRenderbufferStorageMultisample(GL_RENDERBUFFER, n, GL_DEPTH_COMPONENT24, w, h);
        glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, ms_depth);
      }
      // No multisampling when the driver refuses it.
      if (ms_fbo == 0 || glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
        if (ms_fbo != 0) glDeleteFramebuffers(1, &ms_fbo);
        if (ms_color != 0) glDeleteRenderbuffers(1, &ms_color);
        if (ms_depth != 0) glDeleteRenderbuffers(1, &ms_depth);
        ms_fbo = ms_color = ms_depth = 0;
      }
    }
    glBindRenderbuffer(GL_RENDERBUFFER, 0);
  }

  // ---- [Scene] ---------------------------------------------------------------------------------

  void SetRod(const haptics::SceneSpec& spec) {
    has_rod_model = false;
    rod_node_arc_m.clear();
    rod_node_radius_m.clear();
    rod_rest_m.clear();
    rod_length_m = 0.0;
    handle_back = Eigen::Vector3d::UnitZ();
    mount = spec.instrument.mount;
    core::RodModel model;
    if (!core::CompileRod(spec.instrument.rod, &model).ok() || model.num_nodes < 2) return;
    const core::RodCapsules caps = core::MakeRodCapsules(model);
    rod_node_arc_m = caps.node_arc_length_m;
    rod_node_radius_m.resize(static_cast<std::size_t>(model.num_nodes));
    for (int e = 0; e < model.num_elements; ++e) rod_node_radius_m[e] = caps.radius_a_m[e];
    rod_node_radius_m.back() = caps.radius_b_m.back();
    rod_rest_m = model.rest_position_m;
    rod_length_m = model.length_m;
    const Eigen::Vector3d d = rod_rest_m[1] - rod_rest_m[0];
    if (d.norm() > 0.0) handle_back = -d.normalized();
    has_rod_model = true;
  }

  double RodRadius(double s) const {
    if (!has_rod_model || rod_node_arc_m.empty()) return kFallbackRodRadiusM;
    if (s <= rod_node_arc_m.front()) return rod_node_radius_m.front();
    if (s >= rod_node_arc_m.back()) return rod_node_radius_m.back();
    const auto it = std::upper_bound(rod_node_arc_m.begin(), rod_node_arc_m.end(), s);
    const std::size_t i = static_cast<std::size_t>(it - rod_node_arc_m.begin());
    const double s0 = rod_node_arc_m[i - 1], s1 = rod_node_arc_m[i];
    const double t = s1 > s0 ? (s - s0) / (s1 - s0) : 0.0;
    return rod_node_radius_m[i - 1] + t * (rod_node_radius_m[i] - rod_node_radius_m[i - 1]);
  }

  // Builds an object's vertices from its triangle colours (and the highlight) and uploads them.
  void UploadObject(int index) {
    const core::CollisionObject& co = scene->objects[static_cast<std::size_t>(index)];
    Object& o = objects[static_cast<std::size_t>(index)];
    const core::TriangleMesh& mesh = co.body->mesh;
    std::vector<char> lit;
    if (index == highlight_object) {
      lit.assign(static_cast<std::size_t>(mesh.num_triangles()), 0);
      for (int t : highlight_triangles) {
        if (t >= 0 && t < mesh.num_triangles()) lit[static_cast<std::size_t>(t)] = 1;
      }
    }
    std::vector<GlVertex> v;
    v.reserve(static_cast<std::size_t>(mesh.num_triangles()) * 3);
    const Eigen::Matrix3d& r = co.pose.rotation;
    const Eigen::Vector3d& p = co.pose.position_m;
    for (int t = 0; t < mesh.num_triangles(); ++t) {
      const Eigen::Vector3i& tri = mesh.triangles[static_cast<std::size_t>(t)];
      Eigen::Vector3d fn = mesh.face_normals.size() == mesh.triangles.size()
                               ? mesh.face_normals[static_cast<std::size_t>(t)]
                               : Eigen::Vector3d::UnitZ();
      const Rgba& c = (!lit.empty() && lit[static_cast<std::size_t>(t)])
                          ? kHighlight
                          : o.triangle_colour[static_cast<std::size_t>(t)];
      for (int k = 0; k < 3; ++k) {
        const std::size_t vi = static_cast<std::size_t>(tri[k]);
        Eigen::Vector3d n = vi < mesh.vertex_normals.size() ? mesh.vertex_normals[vi] : fn;
        // Smooth unless the corner is sharper than the crease angle.
        if (!(n.norm() > 0.5) || n.dot(fn) < kCreaseCos) n = fn;
        AppendVertex(r * mesh.vertices_m[vi] + p, r * n, c, &v);
      }
    }
    o.buffer.Upload(v, GL_STATIC_DRAW);
  }

  void LoadScene(const haptics::LoadedScene& s, bool all_translucent) {
    for (Object& o : objects) o.buffer.Destroy();
    objects.clear();
    zones.Upload({}, GL_STATIC_DRAW);
    scene = &s;
    highlight_object = -1;
    highlight_triangles.clear();
    SetRod(s.spec);
    has_bbox = false;
    bbox_min = Eigen::Vector3d::Constant(1e300);
    bbox_max = Eigen::Vector3d::Constant(-1e300);
    objects.resize(s.objects.size());
    for (std::size_t i = 0; i < s.objects.size(); ++i) {
      const core::CollisionObject& co = s.objects[i];
      Object& o = objects[i];
      if (co.body == nullptr) continue;
      bool translucent = false;
      const Rgba base = i < s.spec.objects.size() ? ObjectColour(s.spec.objects[i], &translucent)
                                                  : kEnamel;
      o.translucent = translucent || all_translucent;
      o.specular = (base == kEnamel) ? 0.22f : 0.15f;
      o.triangle_colour.assign(static_cast<std::size_t>(co.body->mesh.num_triangles()), base);
      for (const Eigen::Vector3d& v : co.body->mesh.vertices_m) {
        const Eigen::Vector3d w = co.pose.rotation * v + co.pose.position_m;
        bbox_min = bbox_min.cwiseMin(w);
        bbox_max = bbox_max.cwiseMax(w);
        has_bbox = true;
      }
    }
    if (!has_bbox) {
      bbox_min = Eigen::Vector3d::Constant(-0.01);
      bbox_max = Eigen::Vector3d::Constant(0.01);
    }
  }

  void UploadAll() {
    if (scene == nullptr || !initialised) return;
    for (std::size_t i = 0; i < objects.size(); ++i) {
      if (scene->objects[i].body != nullptr) UploadObject(static_cast<int>(i));
    }
  }

  int ObjectIndex(const std::string& name) const {
    if (scene == nullptr) return -1;
    for (std::size_t i = 0; i < scene->spec.objects.size(); ++i) {
      if (scene->spec.objects[i].name == name) return static_cast<int>(i);
    }
    return -1;
  }

  // Zones of the scenario: surface tints into triangle_colour, solids into `out`.
  // The zone solids and every object's (re-tinted) triangles to the GPU, GL state kept.
  void UploadZonesAndObjects(const std::vector<GlVertex>& solids) {
    if (!initialised) return;
    SavedGlState saved;
    saved.Save();
    zones.Upload(solids, GL_STATIC_DRAW);
    UploadAll();
    saved.Restore();
  }

  void ApplyZones(const curriculum::LoadedScenario& sc, std::vector<GlVertex>* out) { ApplyZones(sc.spec, sc, out); }
  // The zones of `spec` on the scene and regions of `sc`.
  void ApplyZones(const curriculum::ScenarioSpec& spec, const curriculum::LoadedScenario& sc,
                  std::vector<GlVertex>* out) {
    zone_stats = View3D::ZoneStats();
    auto frame = [&](const std::string& name, Eigen::Matrix3d* r, Eigen::Vector3d* p) {
      const int oi = ObjectIndex(name);
      *r = Eigen::Matrix3d::Identity();
      *p = Eigen::Vector3d::Zero();
      if (oi >= 0 && static_cast<std::size_t>(oi) < scene->objects.size()) {
        *r = scene->objects[static_cast<std::size_t>(oi)].pose.rotation;
        *p = scene->objects[static_cast<std::size_t>(oi)].pose.position_m;
      }
      return oi;
    };
    auto apply = [&](const curriculum::ZoneSpec& z, const Rgba& tint) {
      Eigen::Matrix3d r;
      Eigen::Vector3d p;
      const int oi = frame(z.object, &r, &p);
      Rgba solid = tint;
      solid[3] = kZoneAlpha;
      switch (z.shape) {
        case curriculum::ZoneShape::kSurface: {
          if (oi < 0 || static_cast<std::size_t>(oi) >= objects.size()) return;
          const core::CollisionBody* body = scene->objects[static_cast<std::size_t>(oi)].body;
          if (body == nullptr) return;
          int region = -1;
          if (!z.region.empty()) {
            if (static_cast<std::size_t>(oi) >= sc.region_names.size()) return;
            const auto& names = sc.region_names[static_cast<std::size_t>(oi)];
            const auto it = std::find(names.begin(), names.end(), z.region);
            if (it == names.end()) return;
            region = static_cast<int>(it - names.begin());
          }
          const std::vector<int>* labels =
              static_cast<std::size_t>(oi) < sc.triangle_region.size()
                  ? &sc.triangle_region[static_cast<std::size_t>(oi)]
                  : nullptr;
          Object& o = objects[static_cast<std::size_t>(oi)];
          const core::TriangleMesh& mesh = body->mesh;
          for (int t = 0; t < mesh.num_triangles(); ++t) {
            const std::size_t ts = static_cast<std::size_t>(t);
            if (region >= 0 && (labels == nullptr || ts >= labels->size() ||
                                (*labels)[ts] != region)) {
              continue;
            }
            if (z.has_clip) {
              const Eigen::Vector3i& tri = mesh.triangles[ts];
              const Eigen::Vector3d c = (mesh.vertices_m[static_cast<std::size_t>(tri[0])] +
                                         mesh.vertices_m[static_cast<std::size_t>(tri[1])] +
                                         mesh.vertices_m[static_cast<std::size_t>(tri[2])]) /
                                        3.0;
              if (!((c.array() >= z.clip_min_m.array()).all() &&
                    (c.array() <= z.clip_max_m.array()).all())) {
                continue;
              }
            }
            o.triangle_colour[ts] = Mix(o.triangle_colour[ts], tint, kTintMix);
            ++zone_stats.tinted_triangles;
          }
          return;
        }
        case curriculum::ZoneShape::kSphere:
          AppendSphere(r * z.center_m + p, z.radius_m, solid, 16, 24, out);
          return;
        case curriculum::ZoneShape::kBox:
          AppendBox(z.min_m, z.max_m, r, p, solid, out);
          return;
        case curriculum::ZoneShape::kTube: {
          std::vector<Eigen::Vector3d> pts;
          for (const Eigen::Vector3d& q : z.path_m) pts.push_back(r * q + p);
          AppendTube(pts, std::vector<double>(pts.size(), z.radius_m), solid, 20, true, true, out);
          return;
        }
      }
    };
    for (const curriculum::ZoneSpec& z : spec.targets) apply(z, kTargetTint);
    for (const curriculum::ZoneSpec& z : spec.forbidden) apply(z, kForbiddenTint);
    // The exercise path as its deviation corridor; probing sites as their capture balls.
    if (spec.has_path && spec.path.points_m.size() >= 2) {
      Eigen::Matrix3d r;
      Eigen::Vector3d p;
      frame(spec.path.object, &r, &p);
      std::vector<Eigen::Vector3d> pts;
      for (const Eigen::Vector3d& q : spec.path.points_m) pts.push_back(r * q + p);
      AppendTube(pts, std::vector<double>(pts.size(), std::max(spec.path.deviation_limit_m, 1e-5)),
                 kPath, 16, true, true, out);
    }
    zone_stats.solid_vertices = static_cast<int>(out->size());
    for (const curriculum::ProbingSiteSpec& site : spec.sites) {
      Eigen::Matrix3d r;
      Eigen::Vector3d p;
      frame(site.object, &r, &p);
      AppendSphere(r * site.entry_m + p, std::max(site.capture_radius_m, 1e-5), kPath, 12, 16, out);
    }
  }

  // ---- [Render] --------------------------------------------------------------------------------

  // The rod through `nodes` (world), radius by rest arc length (polyline length scaled to the rod's).
  void AppendRod(const Eigen::Vector3d* nodes, int n, const Rgba& colour,
                 std::vector<GlVertex>* out) const {
    if (n < 2) return;
    std::vector<Eigen::Vector3d> pts(nodes, nodes + n);
    std::vector<double> cum(static_cast<std::size_t>(n), 0.0);
    for (int i = 1; i < n; ++i) cum[i] = cum[i - 1] + (pts[i] - pts[i - 1]).norm();
    const double total = cum.back();
    const double length = has_rod_model ? rod_length_m : total;
    std::vector<double> radius(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) {
      const double s = total > 0.0 ? cum[i] / total * length : 0.0;
      radius[i] = RodRadius(s);
    }
    AppendTube(pts, radius, colour, 16, false, true, out);
  }

  void AppendHandle(const core::Pose& clamp, const Rgba& colour, std::vector<GlVertex>* out) const {
    const Eigen::Vector3d back = clamp.rotation * handle_back;
    AppendCylinder(clamp.position_m, clamp.position_m + kHandleLengthM * back, kHandleRadiusM,
                   colour, 24, out);
  }

  core::Pose ClampOf(const core::Pose& stylus) const {
    core::Pose c;
    c.rotation = stylus.rotation * mount.rotation;
    c.position_m = stylus.rotation * mount.position_m + stylus.position_m;
    return c;
  }

  void AppendRestRod(const core::Pose& clamp, const Rgba& colour, std::vector<GlVertex>* out) const {
    if (!has_rod_model) return;
    std::vector<Eigen::Vector3d> w;
    for (const Eigen::Vector3d& q : rod_rest_m) w.push_back(clamp.rotation * q + clamp.position_m);
    AppendRod(w.data(), static_cast<int>(w.size()), colour, out);
  }

  void BuildFrame(const ViewFrame& f) {
    opaque_scratch.clear();
    translucent_scratch.clear();
    // Rod and handle: the deformed rod when there is one, else the rest rod on the stylus pose.
    if (f.has_rod && f.rod.num_nodes >= 2) {
      const int n = std::min(f.rod.num_nodes, haptics::kMaxShapeNodes);
      AppendRod(f.rod.node_position_m.data(), n, kRod, &opaque_scratch);
      AppendHandle(f.rod.handle, kHandle, &opaque_scratch);
    } else if (f.has_stylus) {
      const core::Pose clamp = ClampOf(f.stylus);
      AppendRestRod(clamp, kRod, &opaque_scratch);
      AppendHandle(clamp, kHandle, &opaque_scratch);
    }
    // Contacts and their force arrows (along the contact triangle's outward face normal).
    const int nc = std::clamp(f.contacts, 0, haptics::kMaxSampleContacts);
    for (int i = 0; i < nc; ++i) {
      const haptics::SampleContact& c = f.contact[static_cast<std::size_t>(i)];
      const Eigen::Vector3d p = c.point_m.cast<double>();
      if (!p.allFinite()) continue;
      AppendSphere(p, kContactRadiusM, kContact, 8, 12, &opaque_scratch);
      if (scene != nullptr && c.object >= 0 &&
          static_cast<std::size_t>(c.object) < scene->objects.size() && c.normal_force_n > 0.0f) {
        const core::CollisionObject& co = scene->objects[static_cast<std::size_t>(c.object)];
        if (co.body != nullptr && c.triangle >= 0 &&
            static_cast<std::size_t>(c.triangle) < co.body->mesh.face_normals.size()) {
          const Eigen::Vector3d n =
              co.pose.rotation * co.body->mesh.face_normals[static_cast<std::size_t>(c.triangle)];
          AppendArrow(p, n * (c.normal_force_n * f.force_arrow_m_per_n), kArrowShaftRadiusM,
                      kContactArrow, &opaque_scratch);
        }
      }
    }
    // The handle force at the clamp.
    if (f.handle_force_n.allFinite() && f.handle_force_n.norm() > 0.0 && (f.has_rod || f.has_stylus)) {
      const Eigen::Vector3d at = f.has_rod ? f.rod.handle.position_m : ClampOf(f.stylus).position_m;
      AppendArrow(at, f.handle_force_n * f.force_arrow_m_per_n, 1.5 * kArrowShaftRadiusM,
                  kHandleArrow, &opaque_scratch);
    }
    // The virtual stylus's target: rest rod and handle, translucent.
    if (f.has_target) {
      const core::Pose clamp = ClampOf(f.target);
      AppendRestRod(clamp, kGhost, &translucent_scratch);
      AppendHandle(clamp, kGhost, &translucent_scratch);
    }
  }

  void Draw(const ViewFrame& f, int w, int h) {
    EnsureTarget(w, h);
    BuildFrame(f);
    // Per-frame geometry: one buffer, opaque range first.
    std::vector<GlVertex>& all = opaque_scratch;
    const GLsizei n_opaque = static_cast<GLsizei>(all.size());
    all.insert(all.end(), translucent_scratch.begin(), translucent_scratch.end());
    dynamic.Upload(all, GL_STREAM_DRAW);
    const GLsizei n_translucent = static_cast<GLsizei>(all.size()) - n_opaque;

    // Camera of this frame.
    render_camera = camera;
    render_w = w;
    render_h = h;
    const double aspect = static_cast<double>(w) / static_cast<double>(h);
    render_view_proj = ProjectionMatrixD(camera, aspect) * ViewMatrixD(camera);
    const CameraBasis b = Basis(camera);
    const Eigen::Vector3d key = (-0.45 * b.right + 0.75 * b.up - 0.5 * b.forward).normalized();

    glBindFramebuffer(GL_FRAMEBUFFER, ms_fbo != 0 ? ms_fbo : resolve_fbo);
    glViewport(0, 0, w, h);
    glDisable(GL_SCISSOR_TEST);
    glDisable(GL_CULL_FACE);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDepthMask(GL_TRUE);
    glDisable(GL_BLEND);
    glClearColor(kClearColor[0], kClearColor[1], kClearColor[2], 1.0f);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
    glUseProgram(program);
    const Eigen::Matrix4f vp = render_view_proj.cast<float>();
    glUniformMatrix4fv(u_view_proj, 1, GL_FALSE, vp.data());  // Eigen is column-major, as GL
    glUniform3f(u_eye, static_cast<float>(b.eye.x()), static_cast<float>(b.eye.y()),
                static_cast<float>(b.eye.z()));
    glUniform3f(u_key_dir, static_cast<float>(key.x()), static_cast<float>(key.y()),
                static_cast<float>(key.z()));
    glUniform1f(u_alpha, 1.0f);
    glUniform1f(u_shininess, 40.0f);
    // Opaque anatomy.
    for (const Object& o : objects) {
      if (o.translucent) continue;
      glUniform1f(u_specular, o.specular);
      o.buffer.Draw(0, o.buffer.count);
    }
    // Translucent anatomy (canal, vessel), blended without depth writes: the instrument drawn
    // next is never hidden by it (an x-ray view of what the rod does inside).
    glEnable(GL_BLEND);
    glBlendFuncSeparate(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA, GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
    glDepthMask(GL_FALSE);
    for (const Object& o : objects) {
      if (!o.translucent) continue;
      glUniform1f(u_specular, o.specular);
      glUniform1f(u_alpha, kInsideAlpha);
      o.buffer.Draw(0, o.buffer.count);
    }
    glUniform1f(u_alpha, 1.0f);
    glDepthMask(GL_TRUE);
    glDisable(GL_BLEND);
    // Rod, handle, contacts, arrows.
    glUniform1f(u_specular, 0.45f);
    dynamic.Draw(0, n_opaque);
    // Zone solids, the path corridor and the ghost: blended, no depth writes.
    glEnable(GL_BLEND);
    glDepthMask(GL_FALSE);
    glUniform1f(u_specular, 0.1f);
    zones.Draw(0, zones.count);
    dynamic.Draw(n_opaque, n_translucent);
    glDepthMask(GL_TRUE);
    glDisable(GL_BLEND);
    // Resolve the multisampled frame into the texture.
    if (ms_fbo != 0) {
      glBindFramebuffer(GL_READ_FRAMEBUFFER, ms_fbo);
      glBindFramebuffer(GL_DRAW_FRAMEBUFFER, resolve_fbo);
      glBlitFramebuffer(0, 0, w, h, 0, 0, w, h, GL_COLOR_BUFFER_BIT, GL_NEAREST);
    }
  }
};

// ---- View3D ------------------------------------------------------------------------------------

View3D::View3D() : impl_(std::make_unique<Impl>()) {}
View3D::~View3D() = default;

core::Status View3D::Init() {
  Impl& m = *impl_;
  if (m.initialised) return core::Status::Ok();
  // A software rasteriser pays for every sample: 4x MSAA at 1280x800 costs llvmpipe 11.5 ms a
  // frame on 2 cores (26.6 against 15.1 ms, pliant_bench frame), which is the 60 fps target.
  if (const GLubyte* r = glGetString(GL_RENDERER); r != nullptr) {
    const std::string renderer(reinterpret_cast<const char*>(r));
    if (renderer.find("llvmpipe") != std::string::npos || renderer.find("softpipe") != std::string::npos)
      m.samples = 0;
  }
  GLuint vs = 0, fs = 0;
  core::Status s = CompileShader(GL_VERTEX_SHADER, kVertexShader, &vs);
  if (!s.ok()) return s;
  s = CompileShader(GL_FRAGMENT_SHADER, kFragmentShader, &fs);
  if (!s.ok()) {
    glDeleteShader(vs);
    return s;
  }
  const GLuint p = glCreateProgram();
  glAttachShader(p, vs);
  glAttachShader(p, fs);
  glLinkProgram(p);
  glDeleteShader(vs);
  glDeleteShader(fs);
  GLint ok = 0;
  glGetProgramiv(p, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[2048] = {0};
    glGetProgramInfoLog(p, sizeof(log) - 1, nullptr, log);
    glDeleteProgram(p);
    return core::Status::Error(std::string("3D view: shader program does not link: ") + log);
  }
  m.program = p;
  m.u_view_proj = glGetUniformLocation(p, "u_view_proj");
  m.u_eye = glGetUniformLocation(p, "u_eye");
  m.u_key_dir = glGetUniformLocation(p, "u_key_dir");
  m.u_alpha = glGetUniformLocation(p, "u_alpha");
  m.u_specular = glGetUniformLocation(p, "u_specular");
  m.u_shininess = glGetUniformLocation(p, "u_shininess");
  m.initialised = true;
  // Keep the caller's bindings: Create() binds a vertex array.
  GLint vao = 0, buf = 0;
  glGetIntegerv(GL_VERTEX_ARRAY_BINDING, &vao);
  glGetIntegerv(GL_ARRAY_BUFFER_BINDING, &buf);
  m.dynamic.Create();
  m.zones.Create();
  m.UploadAll();
  glBindVertexArray(static_cast<GLuint>(vao));
  glBindBuffer(GL_ARRAY_BUFFER, static_cast<GLuint>(buf));
  return core::Status::Ok();
}

void View3D::SetScene(const haptics::LoadedScene& scene) {
  Impl& m = *impl_;
  m.scenario = nullptr;
  m.LoadScene(scene, false);
  if (m.initialised) {
    SavedGlState saved;
    saved.Save();
    m.UploadAll();
    saved.Restore();
  }
  ResetCamera();
}

void View3D::SetScenario(const curriculum::LoadedScenario& scenario) {
  Impl& m = *impl_;
  const bool inside = scenario.spec.type == curriculum::ExerciseType::kCanal ||
                      scenario.spec.type == curriculum::ExerciseType::kNavigation;
  m.LoadScene(scenario.scene, inside);
  m.scenario = &scenario;
  std::vector<GlVertex> solids;
  m.ApplyZones(scenario, &solids);
  m.UploadZonesAndObjects(solids);
  ResetCamera();
}

void View3D::ShowZonesOf(const curriculum::ScenarioSpec& spec) {
  Impl& m = *impl_;
  if (m.scenario == nullptr || m.scene == nullptr) return;
  const Camera camera = m.camera;
  const int highlight_object = m.highlight_object;
  const std::vector<int> highlight = m.highlight_triangles;
  const bool inside = spec.type == curriculum::ExerciseType::kCanal || spec.type == curriculum::ExerciseType::kNavigation;
  const curriculum::LoadedScenario* scenario = m.scenario;
  m.LoadScene(scenario->scene, inside);  // the base colours again, before the new tints
  m.scenario = scenario;
  std::vector<GlVertex> solids;
  m.ApplyZones(spec, *scenario, &solids);
  m.highlight_object = highlight_object;
  m.highlight_triangles = highlight;
  m.UploadZonesAndObjects(solids);
  m.camera = camera;
}

View3D::ZoneStats View3D::zone_stats() const { return impl_->zone_stats; }

void View3D::Clear() {
  Impl& m = *impl_;
  for (Impl::Object& o : m.objects) o.buffer.Destroy();
  m.objects.clear();
  if (m.initialised) {
    SavedGlState saved;
    saved.Save();
    m.zones.Upload({}, GL_STATIC_DRAW);
    saved.Restore();
  }
  m.scene = nullptr;
  m.scenario = nullptr;
  m.has_rod_model = false;
  m.mount = core::Pose();
  m.highlight_object = -1;
  m.highlight_triangles.clear();
  m.has_bbox = false;
}

void View3D::SetHighlight(int object, const std::vector<int>& triangles) {
  Impl& m = *impl_;
  const int before = m.highlight_object;
  const bool valid = m.scene != nullptr && object >= 0 &&
                     static_cast<std::size_t>(object) < m.objects.size() && !triangles.empty();
  m.highlight_object = valid ? object : -1;
  m.highlight_triangles = valid ? triangles : std::vector<int>();
  if (!m.initialised || m.scene == nullptr) return;
  SavedGlState saved;
  saved.Save();
  if (before >= 0 && static_cast<std::size_t>(before) < m.objects.size()) m.UploadObject(before);
  if (m.highlight_object >= 0 && m.highlight_object != before) m.UploadObject(m.highlight_object);
  saved.Restore();
}

void View3D::Render(const ViewFrame& frame, int width, int height) {
  Impl& m = *impl_;
  if (width <= 0 || height <= 0) return;
  width = std::min(width, 8192);
  height = std::min(height, 8192);
  if (!m.initialised && !Init().ok()) return;
  SavedGlState saved;
  saved.Save();
  m.Draw(frame, width, height);
  saved.Restore();
}

unsigned View3D::texture() const { return impl_->color_tex; }
int View3D::width() const { return impl_->render_w; }
int View3D::height() const { return impl_->render_h; }

double View3D::RodRadiusM(double arc_length_m) const { return impl_->RodRadius(arc_length_m); }
void View3D::SetSamples(int samples) { impl_->samples = std::clamp(samples, 0, 16); }

// ---- [ImGui] -----------------------------------------------------------------------------------

bool View3D::DrawImGui(float width_px, float height_px) {
  Impl& m = *impl_;
  const ImVec2 size(std::max(width_px, 1.0f), std::max(height_px, 1.0f));
  const ImVec2 pos = ImGui::GetCursorScreenPos();
  // An invisible button takes the mouse (so a drag does not move the window), the image under it.
  ImGui::InvisibleButton("##view3d", size,
                         ImGuiButtonFlags_MouseButtonLeft | ImGuiButtonFlags_MouseButtonRight |
                             ImGuiButtonFlags_MouseButtonMiddle);
  const bool hovered = ImGui::IsItemHovered();
  const bool active = ImGui::IsItemActive();
  if (hovered) ImGui::SetItemUsingMouseWheel();
  if (m.color_tex != 0) {
    ImGui::GetWindowDrawList()->AddImage(
        reinterpret_cast<ImTextureID>(static_cast<std::intptr_t>(m.color_tex)), pos,
        ImVec2(pos.x + size.x, pos.y + size.y), ImVec2(0, 1), ImVec2(1, 0));
  }
  m.image_rect = {pos.x, pos.y, size.x, size.y};
  // Camera input: right drag orbits, middle (or Ctrl + right) drag pans, Ctrl + wheel zooms.
  const ImGuiIO& io = ImGui::GetIO();
  Camera& c = m.camera;
  if (active) {
    const double dx = io.MouseDelta.x, dy = io.MouseDelta.y;
    const bool pan = io.MouseDown[2] || (io.MouseDown[1] && io.KeyCtrl);
    if (pan && (dx != 0.0 || dy != 0.0)) {
      const double m_per_px = 2.0 * c.distance_m * std::tan(0.5 * c.fov_y_rad) / size.y;
      c.target_m += (-dx * c.Right() + dy * c.Up()) * m_per_px;
    } else if (io.MouseDown[1] && !io.KeyCtrl) {
      constexpr double kRadPerPx = 0.008;
      c.yaw_rad -= dx * kRadPerPx;
      c.pitch_rad = std::clamp(c.pitch_rad + dy * kRadPerPx, -1.55, 1.55);
    }
  }
  if (hovered && io.KeyCtrl && io.MouseWheel != 0.0f) {
    c.distance_m = std::clamp(c.distance_m * std::pow(0.88, io.MouseWheel), 1e-4, 10.0);
  }
  return hovered;
}

std::array<float, 4> View3D::image_rect() const { return impl_->image_rect; }

// ---- [Queries] ---------------------------------------------------------------------------------

cv::Mat View3D::ReadPixels() const {
  const Impl& m = *impl_;
  if (m.resolve_fbo == 0 || m.render_w <= 0 || m.render_h <= 0) return cv::Mat();
  GLint read_fbo = 0, pack = 4;
  glGetIntegerv(GL_READ_FRAMEBUFFER_BINDING, &read_fbo);
  glGetIntegerv(GL_PACK_ALIGNMENT, &pack);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, m.resolve_fbo);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  cv::Mat rgba(m.render_h, m.render_w, CV_8UC4);
  glReadPixels(0, 0, m.render_w, m.render_h, GL_RGBA, GL_UNSIGNED_BYTE, rgba.data);
  glPixelStorei(GL_PACK_ALIGNMENT, pack);
  glBindFramebuffer(GL_READ_FRAMEBUFFER, static_cast<GLuint>(read_fbo));
  cv::Mat flipped, bgr;
  cv::flip(rgba, flipped, 0);  // GL's first row is the bottom one
  cv::cvtColor(flipped, bgr, cv::COLOR_RGBA2BGR);
  return bgr;
}

std::optional<Eigen::Vector2d> View3D::Project(const Eigen::Vector3d& world_m) const {
  const Impl& m = *impl_;
  if (m.render_w <= 0 || m.render_h <= 0) return std::nullopt;
  const Eigen::Vector4d clip = m.render_view_proj * world_m.homogeneous();
  if (!(clip.w() > 0.0)) return std::nullopt;
  const double nx = clip.x() / clip.w(), ny = clip.y() / clip.w();
  return Eigen::Vector2d(0.5 * (nx + 1.0) * m.render_w, 0.5 * (1.0 - ny) * m.render_h);
}

std::optional<SurfaceHit> View3D::Pick(double x_px, double y_px) const {
  const Impl& m = *impl_;
  if (m.scene == nullptr || m.render_w <= 0 || m.render_h <= 0) return std::nullopt;
  if (!std::isfinite(x_px) || !std::isfinite(y_px)) return std::nullopt;
  // The ray through the pixel (pinhole of the last render).
  const Camera& c = m.render_camera;
  const CameraBasis b = Basis(c);
  const double f = 0.5 * m.render_h / std::tan(0.5 * c.fov_y_rad);
  const Eigen::Vector3d dir = (b.forward + ((x_px - 0.5 * m.render_w) / f) * b.right -
                               ((y_px - 0.5 * m.render_h) / f) * b.up)
                                  .normalized();
  const double reach = FarPlane(c);
  std::optional<SurfaceHit> best;
  std::vector<int> candidates;
  for (std::size_t oi = 0; oi < m.scene->objects.size(); ++oi) {
    const core::CollisionObject& co = m.scene->objects[oi];
    if (co.body == nullptr) continue;
    const core::TriangleMesh& mesh = co.body->mesh;
    // The ray in the object frame; the BVH's segment query (radius 0) gives the candidates.
    const Eigen::Matrix3d rt = co.pose.rotation.transpose();
    const Eigen::Vector3d o = rt * (b.eye - co.pose.position_m), d = rt * dir;
    candidates.resize(static_cast<std::size_t>(mesh.num_triangles()));
    int found = mesh.num_triangles();
    if (!co.body->bvh.nodes().empty()) {
      found = co.body->bvh.FindTrianglesNearSegment(o, o + reach * d, 0.0,
                                                   static_cast<int>(candidates.size()),
                                                   candidates.data());
      found = std::min(found, static_cast<int>(candidates.size()));
    } else {
      for (int t = 0; t < found; ++t) candidates[static_cast<std::size_t>(t)] = t;
    }
    for (int k = 0; k < found; ++k) {
      const int t = candidates[static_cast<std::size_t>(k)];
      const Eigen::Vector3i& tri = mesh.triangles[static_cast<std::size_t>(t)];
      const double hit = RayTriangle(o, d, mesh.vertices_m[static_cast<std::size_t>(tri[0])],
                                     mesh.vertices_m[static_cast<std::size_t>(tri[1])],
                                     mesh.vertices_m[static_cast<std::size_t>(tri[2])]);
      if (hit <= 0.0 || hit > reach || (best && hit >= best->distance_m)) continue;
      SurfaceHit h;
      h.object = static_cast<int>(oi);
      h.triangle = t;
      h.distance_m = hit;
      h.point_m = b.eye + hit * dir;
      const Eigen::Vector3d fn =
          static_cast<std::size_t>(t) < mesh.face_normals.size()
              ? mesh.face_normals[static_cast<std::size_t>(t)]
              : (mesh.vertices_m[static_cast<std::size_t>(tri[1])] -
                 mesh.vertices_m[static_cast<std::size_t>(tri[0])])
                    .cross(mesh.vertices_m[static_cast<std::size_t>(tri[2])] -
                           mesh.vertices_m[static_cast<std::size_t>(tri[0])])
                    .normalized();
      h.normal = co.pose.rotation * fn;
      best = h;
    }
  }
  return best;
}

Camera& View3D::camera() { return impl_->camera; }
const Camera& View3D::camera() const { return impl_->camera; }

void View3D::ResetCamera() {
  Impl& m = *impl_;
  const Camera defaults;
  Camera& c = m.camera;
  c.yaw_rad = defaults.yaw_rad;
  c.pitch_rad = defaults.pitch_rad;
  if (!m.has_bbox) {
    c.target_m = defaults.target_m;
    c.distance_m = defaults.distance_m;
    return;
  }
  // The bounding sphere of the box fills the vertical field of view (with a margin).
  c.target_m = 0.5 * (m.bbox_min + m.bbox_max);
  const double radius = std::max(0.5 * (m.bbox_max - m.bbox_min).norm(), 1e-4);
  c.distance_m = 1.15 * radius / std::sin(0.5 * c.fov_y_rad);
}

void View3D::FrameSceneAnd(const std::vector<Eigen::Vector3d>& points_m) {
  Impl& m = *impl_;
  ResetCamera();
  Eigen::Vector3d lo = m.has_bbox ? m.bbox_min : Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = m.has_bbox ? m.bbox_max : Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  for (const Eigen::Vector3d& p : points_m) {
    if (!p.allFinite()) continue;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  if (!(lo.array() <= hi.array()).all()) return;  // nothing to frame
  Camera& c = m.camera;
  c.target_m = 0.5 * (lo + hi);
  const double radius = std::max(0.5 * (hi - lo).norm(), 1e-4);
  // The sphere must fit the narrower of the two fields of view (the view is usually wider than
  // tall, so the vertical one), with a margin.
  c.distance_m = 1.15 * radius / std::sin(0.5 * c.fov_y_rad);
}

}  // namespace pliant::app::gui
