// SPDX-License-Identifier: MIT
// An interactive viewer on the GL backend: a GLFW window (OpenGL 4.5 core, the caller's own
// context, adopted with gl::Context::adopt_current), a glass or mirror object's geometry field
// rendered in two passes by gl::TwoPassRenderer and shown by gl::Presenter, with the frame time
// drawn on screen.
//
//   viewer [FIELD.exr [--reflect R.exr]] [--env A.exr,B.exr,...] [--eye x,y,z] [--target x,y,z]
//          [--fov deg] [--size WxH] [--material refract|mirror|fresnel] [--pass1 quadrilinear|fan]
//          [--screenshot OUT.png [--frames N] [--no-overlay]]
//
// Without FIELD it bakes a glass sphere (IOR 1.5, 16 x 16 x 64 x 64, and its reflection field)
// first. Environments: the shipped HDRIs (studio, city, sunset) unless --env lists others.
//   drag (left button) or arrow keys  orbit, within the range the field covers (the eye stays
//                                     where the ray to the target is inside a slab)
//   scroll / + -                       move closer / away
//   E                                  next environment map (exchanged without re-baking)
//   M                                  next material (mirror and fresnel need a reflection field)
//   P                                  pass 1: exact quadrilinear <-> the paper's triangle fans
//   [ ]                                exposure down / up
//   Esc, Q                             quit
// --screenshot renders --frames frames (default 3), reads what the window shows (its back buffer
// as the last swap puts it on the screen) into OUT.png and exits: the test under Xvfb compares it with the
// headless `lightslab render --backend gl` of the same view (tests/tool/viewer_test.sh).
#include <CLI/CLI.hpp>

#include <lightslab/bake/bake.hpp>
#include <lightslab/field/slab_set.hpp>
#include <lightslab/gl/context.hpp>
#include <lightslab/gl/present.hpp>
#include <lightslab/gl/renderer.hpp>
#include <lightslab/io/environment.hpp>
#include <lightslab/io/field_file.hpp>
#include <lightslab/io/image.hpp>
#include <lightslab/param/slab_fit.hpp>

// After epoxy (lightslab/gl), which loads every GL function; GLFW only makes the window.
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace ls = lightslab;

namespace {

using Refr = ls::SlabSet<ls::Covered<ls::Direction3<ls::Half>>>;
using Refl = ls::SlabSet<ls::Covered<ls::Reflection<ls::Half>>>;
using Env = ls::EnvironmentMap<ls::LatLong>;
using Exact = ls::gl::TwoPassRenderer<Refr, Refl, Env>;
using Fan = ls::gl::TwoPassRenderer<Refr, Refl, Env, ls::blend::Detect, ls::silhouette::Blend, ls::gl::pass1::TriangleFan>;

glm::vec3 parse3(const std::string& s, const char* what) {
  std::istringstream in(s);
  glm::vec3 v;
  char c1 = 0, c2 = 0;
  if (!(in >> v.x >> c1 >> v.y >> c2 >> v.z) || c1 != ',' || c2 != ',')
    throw std::runtime_error(std::string(what) + ": '" + s + "' is not x,y,z");
  return v;
}

/// The frame time, drawn with a 3 x 5 pixel font (digits, '.', 'M', 'S') scaled 4x in a corner.
class Overlay {
 public:
  explicit Overlay(const ls::gl::Context& ctx) : ctx_(&ctx) {
    prog_ = ls::gl::link_program(ctx, "overlay", ls::gl::fullscreen_vertex_glsl(),
                                 R"(#version 450 core
uniform int text[16];
uniform int count;
uniform ivec2 origin;   // bottom left of the text, window pixels
const int scale = 4;
// 3 x 5 glyphs, row 0 at the top, 3 bits a row (bit 2 = left): 0-9 . M S
const int glyphs[13] = int[13](0x7B6F, 0x2C97, 0x73E7, 0x73CF, 0x5BC9, 0x79CF, 0x79EF, 0x7249, 0x7BEF, 0x7BCF,
                               0x0002, 0x5FED, 0x388E);
layout(location = 0) out vec4 o_color;
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy) - origin;
  int cell = p.x / (4 * scale);
  if (p.x < 0 || p.y < 0 || cell >= count || p.y >= 5 * scale) discard;
  int gx = (p.x - cell * 4 * scale) / scale, gy = 4 - p.y / scale;
  if (gx > 2 || text[cell] < 0) discard;
  int bits = glyphs[text[cell]];
  if (((bits >> (14 - (gy * 3 + gx))) & 1) == 0) discard;
  o_color = vec4(1.0, 1.0, 0.2, 1.0);
}
)");
    GLuint vao = 0;
    glCreateVertexArrays(1, &vao);
    vao_ = ls::gl::VertexArray(vao);
  }
  void draw(const std::string& s, int x, int y) {
    std::array<int, 16> codes{};
    int n = 0;
    for (char c : s) {
      if (n == 16) break;
      codes[static_cast<std::size_t>(n++)] = c >= '0' && c <= '9' ? c - '0' : c == '.' ? 10 : c == 'M' ? 11 : c == 'S' ? 12 : -1;
    }
    glUseProgram(prog_.get());
    glProgramUniform1iv(prog_.get(), glGetUniformLocation(prog_.get(), "text"), 16, codes.data());
    ls::gl::uniform(prog_.get(), "count", n);
    ls::gl::uniform(prog_.get(), "origin", glm::ivec2(x, y));
    glBindVertexArray(vao_.get());
    glDrawArrays(GL_TRIANGLES, 0, 3);
    glBindVertexArray(0);
    glUseProgram(0);
    ctx_->check_errors("drawing the overlay");
  }

 private:
  const ls::gl::Context* ctx_;
  ls::gl::Program prog_;
  ls::gl::VertexArray vao_;
};

struct Orbit {
  glm::vec3 target{0.0f};
  float distance = 4.0f, azimuth = 0.0f, elevation = 0.0f;  // radians; azimuth 0: on +Z
  glm::vec3 eye() const {
    return target + distance * glm::vec3(std::cos(elevation) * std::sin(azimuth), std::sin(elevation),
                                         std::cos(elevation) * std::cos(azimuth));
  }
  static Orbit from(const glm::vec3& eye, const glm::vec3& target) {
    Orbit o;
    o.target = target;
    const glm::vec3 d = eye - target;
    o.distance = glm::length(d);
    o.elevation = std::asin(std::clamp(d.y / o.distance, -1.0f, 1.0f));
    o.azimuth = std::atan2(d.x, d.z);
    return o;
  }
};

/// Whether the field covers a camera at eye looking at target: the central ray is inside a slab.
bool covered(const Refr& field, const glm::vec3& eye, const glm::vec3& target) {
  const ls::Ray r{eye, glm::normalize(target - eye)};
  return field.lookup(r).status == ls::QueryStatus::ok;
}

struct Input {
  bool dragging = false;
  double x = 0, y = 0;
  double dx = 0, dy = 0, scroll = 0;
  int key = 0;
};
Input g_input;

}  // namespace

int main(int argc, char** argv) try {
  CLI::App app{"lightslab viewer: a glass object's geometry light field on the GL backend, in a window"};
  std::string field_path, reflect_path, envs, eye_s = "0,0.3,4", target_s = "0,0,0", size_s = "512x512",
                                               material = "refract", pass1 = "quadrilinear", screenshot;
  float fov = 35.0f;
  unsigned frames = 3;
  bool no_overlay = false;
  app.add_option("field", field_path, "geometry field (covered_direction3, half); default: bake a glass sphere");
  app.add_option("--reflect", reflect_path, "reflection field (bake --code reflection) for mirror and fresnel");
  app.add_option("--env", envs, "lat-long environment maps, comma-separated (default: the shipped three)");
  app.add_option("--eye", eye_s, "camera position x,y,z");
  app.add_option("--target", target_s, "point looked at");
  app.add_option("--fov", fov, "vertical field of view, degrees");
  app.add_option("--size", size_s, "window size WxH");
  app.add_option("--material", material, "refract, mirror or fresnel");
  app.add_option("--pass1", pass1, "quadrilinear or fan");
  app.add_option("--screenshot", screenshot, "render --frames frames, save what the window shows (PNG), exit");
  app.add_option("--frames", frames, "frames before the screenshot");
  app.add_flag("--no-overlay", no_overlay, "no frame time on screen");
  CLI11_PARSE(app, argc, argv);
  unsigned w = 0, h = 0;
  if (std::sscanf(size_s.c_str(), "%ux%u", &w, &h) != 2 || w == 0 || h == 0)
    throw std::runtime_error("--size: '" + size_s + "' is not WxH");
  const std::vector<std::string> materials = {"refract", "mirror", "fresnel"};
  std::size_t mi = std::find(materials.begin(), materials.end(), material) - materials.begin();
  if (mi == materials.size()) throw std::runtime_error("--material: '" + material + "' is not refract, mirror or fresnel");
  if (pass1 != "quadrilinear" && pass1 != "fan") throw std::runtime_error("--pass1: '" + pass1 + "' is not quadrilinear or fan");
  bool use_fan = pass1 == "fan";

  // Fields and maps (before the window: a bake takes a moment).
  std::optional<Refr> refr;
  std::optional<Refl> refl;
  if (field_path.empty()) {
    std::fprintf(stderr, "viewer: baking a glass sphere (16 x 16 x 64 x 64) ...\n");
    ls::Scene scene;
    scene.add(ls::Sphere{{0, 0, 0}, 1.0f}, ls::Material::glass(1.5f));
    ls::Tracer tracer(scene), first(scene, {.max_interactions = 1});
    const auto slab = ls::fit_slab({{0, 0, 0}, 1.0f}, {0, 0, 1}, 35.0f, {16, 16}, {64, 64});
    refr.emplace(std::move(ls::bake<ls::Covered<ls::Direction3<ls::Half>>>(tracer, slab).slabs));
    refl.emplace(std::move(ls::bake<ls::Covered<ls::Reflection<ls::Half>>>(first, slab).slabs));
  } else {
    refr.emplace(std::move(ls::load_field<ls::Covered<ls::Direction3<ls::Half>>>(field_path).slabs));
    if (!reflect_path.empty()) refl.emplace(std::move(ls::load_field<ls::Covered<ls::Reflection<ls::Half>>>(reflect_path).slabs));
  }
  std::vector<std::string> env_paths;
  if (envs.empty()) {
    for (const char* n : {"studio.exr", "city.exr", "sunset.exr"}) env_paths.push_back(std::string(LIGHTSLAB_EXAMPLE_DATA) + "/" + n);
  } else {
    std::stringstream s(envs);
    for (std::string p; std::getline(s, p, ',');) env_paths.push_back(p);
  }
  std::vector<Env> maps;
  for (const auto& p : env_paths) maps.push_back(ls::load_environment(p));
  if (!refl && mi != 0) throw std::runtime_error("--material " + materials[mi] + " needs --reflect R.exr");

  // The window and its context.
  if (!glfwInit()) throw std::runtime_error("GLFW: cannot initialize (no display? run under xvfb-run)");
  struct Terminate {
    ~Terminate() { glfwTerminate(); }
  } terminate;
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 4);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 5);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_RESIZABLE, GLFW_FALSE);
  // An EGL context (as the headless one): libepoxy, which loads lightslab's GL functions, then
  // finds it whatever else the process has loaded (with a GLX context and glvnd it may not).
  glfwWindowHint(GLFW_CONTEXT_CREATION_API, GLFW_EGL_CONTEXT_API);
  GLFWwindow* win = glfwCreateWindow(static_cast<int>(w), static_cast<int>(h), "lightslab viewer", nullptr, nullptr);
  if (!win) throw std::runtime_error("GLFW: cannot open a window with an OpenGL 4.5 core context");
  glfwMakeContextCurrent(win);
  glfwSwapInterval(screenshot.empty() ? 1 : 0);
  {  // every GL object lives in this scope: destroyed while the window's context still exists
  const ls::gl::Context ctx = ls::gl::Context::adopt_current();
  std::fprintf(stderr, "viewer: %s (%s)\n", ctx.renderer().c_str(), ctx.version().c_str());

  glfwSetMouseButtonCallback(win, [](GLFWwindow* wn, int button, int action, int) {
    if (button != GLFW_MOUSE_BUTTON_LEFT) return;
    g_input.dragging = action == GLFW_PRESS;
    glfwGetCursorPos(wn, &g_input.x, &g_input.y);
  });
  glfwSetCursorPosCallback(win, [](GLFWwindow*, double x, double y) {
    if (g_input.dragging) {
      g_input.dx += x - g_input.x;
      g_input.dy += y - g_input.y;
    }
    g_input.x = x;
    g_input.y = y;
  });
  glfwSetScrollCallback(win, [](GLFWwindow*, double, double dy) { g_input.scroll += dy; });
  glfwSetKeyCallback(win, [](GLFWwindow*, int key, int, int action, int) {
    if (action == GLFW_PRESS || action == GLFW_REPEAT) g_input.key = key;
  });

  std::size_t ei = 0;
  const Refl* rp = refl ? &*refl : nullptr;
  Exact exact(ctx, *refr, rp, maps[0]);
  std::unique_ptr<Fan> fan;
  auto make_fan = [&] {
    if (!fan) fan = std::make_unique<Fan>(ctx, *refr, rp, maps[ei]);
  };
  if (use_fan) make_fan();
  ls::gl::Presenter presenter(ctx);
  Overlay overlay(ctx);
  Orbit orbit = Orbit::from(parse3(eye_s, "--eye"), parse3(target_s, "--target"));
  float exposure = 1.0f;
  double frame_ms = 0.0;
  for (unsigned frame = 0; !glfwWindowShouldClose(win); ++frame) {
    glfwPollEvents();
    // input -> orbit, within the field's cover
    Orbit next = orbit;
    next.azimuth -= 0.005f * static_cast<float>(g_input.dx);
    next.elevation += 0.005f * static_cast<float>(g_input.dy);
    next.distance *= std::pow(0.9f, static_cast<float>(g_input.scroll));
    g_input.dx = g_input.dy = g_input.scroll = 0;
    switch (std::exchange(g_input.key, 0)) {
      case GLFW_KEY_ESCAPE: case GLFW_KEY_Q: glfwSetWindowShouldClose(win, 1); break;
      case GLFW_KEY_LEFT: next.azimuth -= 0.05f; break;
      case GLFW_KEY_RIGHT: next.azimuth += 0.05f; break;
      case GLFW_KEY_UP: next.elevation += 0.05f; break;
      case GLFW_KEY_DOWN: next.elevation -= 0.05f; break;
      case GLFW_KEY_EQUAL: case GLFW_KEY_KP_ADD: next.distance *= 0.9f; break;
      case GLFW_KEY_MINUS: case GLFW_KEY_KP_SUBTRACT: next.distance /= 0.9f; break;
      case GLFW_KEY_LEFT_BRACKET: exposure *= 0.8f; break;
      case GLFW_KEY_RIGHT_BRACKET: exposure /= 0.8f; break;
      case GLFW_KEY_E:
        ei = (ei + 1) % maps.size();
        exact.set_environment(maps[ei]);
        if (fan) fan->set_environment(maps[ei]);
        std::fprintf(stderr, "viewer: environment %s\n", env_paths[ei].c_str());
        break;
      case GLFW_KEY_M:
        do mi = (mi + 1) % materials.size(); while (!refl && mi != 0);
        std::fprintf(stderr, "viewer: material %s\n", materials[mi].c_str());
        break;
      case GLFW_KEY_P:
        use_fan = !use_fan;
        if (use_fan) make_fan();
        std::fprintf(stderr, "viewer: pass 1 %s\n", use_fan ? "triangle fans" : "quadrilinear");
        break;
      default: break;
    }
    next.elevation = std::clamp(next.elevation, -1.5f, 1.5f);
    if (covered(*refr, next.eye(), next.target)) orbit = next;  // stay where the field covers the view
    const ls::PinholeCamera cam(orbit.eye(), orbit.target, {0, 1, 0}, fov, w, h);
    const auto t0 = std::chrono::steady_clock::now();
    auto draw = [&](auto& r) {
      if (mi == 0) r.draw(cam, ls::shading::Refract{});
      else if (mi == 1) r.draw(cam, ls::shading::Mirror{});
      else r.draw(cam, ls::shading::Fresnel{});
      return r.image();
    };
    GLuint image = 0;
    try {
      image = use_fan ? draw(*fan) : draw(exact);
    } catch (const ls::Error& e) {  // e.g. fans with the eye past the (s,t) plane
      std::fprintf(stderr, "viewer: %s; back to quadrilinear\n", e.what());
      use_fan = false;
      image = draw(exact);
    }
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
    int fw = 0, fh = 0;
    glfwGetFramebufferSize(win, &fw, &fh);
    presenter.draw(image, w, h, 0, 0, fw, fh, exposure);
    if (!no_overlay) {
      char text[32];
      std::snprintf(text, sizeof text, "%.2f MS", frame_ms);
      overlay.draw(text, 8, 8);
    }
    glFinish();
    frame_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    const bool shoot = !screenshot.empty() && frame + 1 >= frames;
    std::vector<unsigned char> px;
    if (shoot) {  // the window's back buffer, as the swap below puts it on the screen
      px.resize(std::size_t{4} * fw * fh);
      glReadBuffer(GL_BACK);
      glPixelStorei(GL_PACK_ALIGNMENT, 1);
      glReadPixels(0, 0, fw, fh, GL_RGBA, GL_UNSIGNED_BYTE, px.data());
      ctx.check_errors("reading the window back");
    }
    glfwSwapBuffers(win);
    if (shoot) {
      ls::Image img(static_cast<std::uint32_t>(fw), static_cast<std::uint32_t>(fh), 3);
      for (int y = 0; y < fh; ++y)
        for (int x = 0; x < fw; ++x)
          for (int c = 0; c < 3; ++c)
            img.pixel(static_cast<std::uint32_t>(x), static_cast<std::uint32_t>(fh - 1 - y))[c] =
                px[(static_cast<std::size_t>(y) * fw + x) * 4 + c] / 255.0f;
      ls::write_image(screenshot, img);
      std::printf("screenshot %s %dx%d frame_ms %.3f\n", screenshot.c_str(), fw, fh, frame_ms);
      break;
    }
  }
  }  // the GL objects are gone; now the window
  glfwDestroyWindow(win);
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "viewer: %s\n", e.what());
  return 1;
}
