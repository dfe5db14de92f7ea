// SPDX-License-Identifier: MIT
/// @file
/// lightslab::gl::Context: the OpenGL 4.5 core context the Gl backend renders with.
///
/// Two ways to get one:
///  - `Context::headless(options)`: an EGL context with no window. The platform is chosen as a
///    GPU machine wants it: the EGL device platform (EGL_EXT_platform_device, with
///    EGL_EXT_device_enumeration or EGL_EXT_device_base) on the first device that is not a
///    software renderer and initializes (an NVIDIA or Mesa GPU), else Mesa's surfaceless
///    platform (EGL_MESA_platform_surfaceless: llvmpipe on a machine without a GPU), else the
///    device platform on a software device. `HeadlessOptions::platform` forces one. The
///    context is made current on the calling thread and stays bound to it. Destroy it before
///    main returns (not in a static's destructor): a driver may tear its EGL down at exit.
///  - `Context::adopt_current()`: the context the caller already made current (a GLFW window of
///    their own, say). lightslab never destroys or re-binds an adopted context, and its draws,
///    uploads and read-backs leave the context's state as they found it and do not depend on it
///    (gl/state.hpp).
/// Function pointers come from libepoxy, for EGL and GL alike.
///
/// Failures are `gl::ContextError` (a lightslab::Error) naming the step that failed and the EGL
/// or GL error: no EGL display (no driver: glvnd found no vendor), no config, a context below
/// 4.5 core, a context lost after a GPU reset. `check()` is what every GL entry point of the
/// library calls first: it throws when this context is not current on the calling thread (for a
/// headless context) or reports a reset (GL_KHR_robustness: the context is created robust where
/// the driver offers it, so a reset is reported rather than hidden).
///
/// @code
///   auto ctx = lightslab::gl::Context::headless();
///   std::cout << ctx.renderer() << "\n";   // "llvmpipe (LLVM 15.0.6, 256 bits)" or the GPU's name
/// @endcode
#pragma once

#include <epoxy/egl.h>
#include <epoxy/gl.h>

#include <atomic>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "../core/error.hpp"

namespace lightslab::gl {

/// A GL context is missing, could not be made, is not current or was lost.
class ContextError : public Error {
 public:
  explicit ContextError(const std::string& what) : Error(what) {}
};

/// The context's limits that uploads check against.
struct Limits {
  GLint max_texture_size = 0;         ///< GL_MAX_TEXTURE_SIZE: the largest width or height
  GLint max_array_texture_layers = 0; ///< GL_MAX_ARRAY_TEXTURE_LAYERS
  GLint max_3d_texture_size = 0;      ///< GL_MAX_3D_TEXTURE_SIZE
  GLint max_texture_buffer_size = 0;  ///< GL_MAX_TEXTURE_BUFFER_SIZE, in texels
  GLint max_renderbuffer_size = 0;    ///< GL_MAX_RENDERBUFFER_SIZE: the largest frame
};

enum class Platform {
  automatic,    ///< the first GPU device that initializes, else surfaceless, else a software device
  device,       ///< EGL_EXT_platform_device: the hardware devices in the driver's order, then the software ones
  surfaceless,  ///< EGL_MESA_platform_surfaceless
};

struct HeadlessOptions {
  Platform platform = Platform::automatic;
  bool debug = false;  ///< a debug context (GL_KHR_debug messages to stderr)
};

namespace detail {

inline std::string egl_error_name(EGLint e) {
  switch (e) {
    case EGL_SUCCESS: return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED: return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS: return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC: return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE: return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONTEXT: return "EGL_BAD_CONTEXT";
    case EGL_BAD_CONFIG: return "EGL_BAD_CONFIG";
    case EGL_BAD_CURRENT_SURFACE: return "EGL_BAD_CURRENT_SURFACE";
    case EGL_BAD_DISPLAY: return "EGL_BAD_DISPLAY";
    case EGL_BAD_SURFACE: return "EGL_BAD_SURFACE";
    case EGL_BAD_MATCH: return "EGL_BAD_MATCH";
    case EGL_BAD_PARAMETER: return "EGL_BAD_PARAMETER";
    case EGL_BAD_NATIVE_PIXMAP: return "EGL_BAD_NATIVE_PIXMAP";
    case EGL_BAD_NATIVE_WINDOW: return "EGL_BAD_NATIVE_WINDOW";
    case EGL_CONTEXT_LOST: return "EGL_CONTEXT_LOST";
    default: {
      std::ostringstream s;
      s << "EGL error 0x" << std::hex << e;
      return s.str();
    }
  }
}

inline std::string gl_error_name(GLenum e) {
  switch (e) {
    case GL_NO_ERROR: return "GL_NO_ERROR";
    case GL_INVALID_ENUM: return "GL_INVALID_ENUM";
    case GL_INVALID_VALUE: return "GL_INVALID_VALUE";
    case GL_INVALID_OPERATION: return "GL_INVALID_OPERATION";
    case GL_INVALID_FRAMEBUFFER_OPERATION: return "GL_INVALID_FRAMEBUFFER_OPERATION";
    case GL_OUT_OF_MEMORY: return "GL_OUT_OF_MEMORY";
    case GL_CONTEXT_LOST: return "GL_CONTEXT_LOST";
    default: {
      std::ostringstream s;
      s << "GL error 0x" << std::hex << e;
      return s.str();
    }
  }
}

[[noreturn]] inline void egl_fail(const std::string& what) {
  const EGLint e = eglGetError();
  throw ContextError("lightslab::gl::Context: " + what + (e == EGL_SUCCESS ? "" : " (" + egl_error_name(e) + ")"));
}

inline bool has_word(const char* list, std::string_view word) {
  if (!list) return false;
  std::string_view l(list);
  std::size_t p = 0;
  while (p < l.size()) {
    const std::size_t q = l.find(' ', p);
    const std::string_view w = l.substr(p, q == std::string_view::npos ? std::string_view::npos : q - p);
    if (w == word) return true;
    if (q == std::string_view::npos) break;
    p = q + 1;
  }
  return false;
}

/// Fault injection for tests: a reset status (GL_GUILTY_CONTEXT_RESET, ...) that Context::check
/// reports as if the driver had, for every context of the process; GL_NO_ERROR (the default):
/// the driver's own. A GPU reset cannot be caused on purpose, so this is how the handling of a
/// lost context is tested (tests/gl: GlFaults).
inline std::atomic<GLenum>& injected_reset_status() noexcept {
  static std::atomic<GLenum> s{GL_NO_ERROR};
  return s;
}

}  // namespace detail

class Context {
 public:
  /// A headless OpenGL 4.5 core context, current on the calling thread.
  /// @throws ContextError when no EGL driver, display, config or 4.5 core context can be had.
  static Context headless(const HeadlessOptions& options = {}) {
    Context c;
    c.owned_ = true;
    c.open_display(options.platform);
    c.create_context(options.debug);
    c.read_limits();
    return c;
  }

  /// The context current on the calling thread, created by the caller (a window's, say).
  /// @throws ContextError when none is current or it is below OpenGL 4.5.
  static Context adopt_current() {
    Context c;
    c.owned_ = false;
    // An EGL context, or (a GLX window's, say) any context whose glGetString answers.
    if (eglGetCurrentContext() == EGL_NO_CONTEXT && glGetString(GL_VERSION) == nullptr)
      throw ContextError("lightslab::gl::Context::adopt_current: no OpenGL context is current on this thread");
    c.read_limits();
    return c;
  }

  Context(Context&& o) noexcept { *this = std::move(o); }
  Context& operator=(Context&& o) noexcept {
    if (this != &o) {
      release();
      display_ = std::exchange(o.display_, EGL_NO_DISPLAY);
      context_ = std::exchange(o.context_, EGL_NO_CONTEXT);
      owned_ = std::exchange(o.owned_, false);
      platform_ = std::move(o.platform_);
      limits_ = o.limits_;
      renderer_ = std::move(o.renderer_);
      version_ = std::move(o.version_);
      robust_ = o.robust_;
      version_number_ = o.version_number_;
      id_ = o.id_;
    }
    return *this;
  }
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;
  ~Context() { release(); }

  /// GL_RENDERER, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)" or "NVIDIA H100 80GB HBM3/PCIe/SSE2".
  const std::string& renderer() const noexcept { return renderer_; }
  /// GL_VERSION.
  const std::string& version() const noexcept { return version_; }
  /// "device", "surfaceless" or "adopted".
  const std::string& platform() const noexcept { return platform_; }
  const Limits& limits() const noexcept { return limits_; }
  /// Whether the context reports resets (created robust, GL_LOSE_CONTEXT_ON_RESET).
  bool robust() const noexcept { return robust_; }
  /// A number unique to this context in the process (kept when the Context is moved): the key
  /// under which fields cache their uploads (GL object names belong to one context).
  std::uint64_t id() const noexcept { return id_; }
  /// Whether lightslab made (and will destroy) this context, rather than adopting it.
  bool owned() const noexcept { return owned_; }
  /// A software renderer (llvmpipe, softpipe, SwiftShader).
  bool software() const noexcept {
    return renderer_.find("llvmpipe") != std::string::npos || renderer_.find("softpipe") != std::string::npos ||
           renderer_.find("SwiftShader") != std::string::npos;
  }

  /// Makes this (headless) context current on the calling thread.
  void make_current() const {
    if (!owned_) return;
    if (!eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, context_)) detail::egl_fail("eglMakeCurrent failed");
  }

  /// Throws ContextError when this context cannot be used now: a headless context not current on
  /// the calling thread, or a context that reports a reset (lost). `who` names the caller.
  void check(const char* who) const {
    if (owned_) {
      if (context_ == EGL_NO_CONTEXT) throw ContextError(std::string(who) + ": the GL context was destroyed or moved from");
      if (eglGetCurrentContext() != context_)
        throw ContextError(std::string(who) +
                           ": the GL context is not current on this thread (another context was made current, or "
                           "it was released); call make_current() first");
    }
    GLenum reset = detail::injected_reset_status().load();
    if (reset == GL_NO_ERROR) reset = glGetGraphicsResetStatus();
    if (reset != GL_NO_ERROR) {
      const char* kind = reset == GL_GUILTY_CONTEXT_RESET     ? "caused by this context"
                         : reset == GL_INNOCENT_CONTEXT_RESET ? "caused elsewhere"
                                                              : "of unknown cause";
      throw ContextError(std::string(who) + ": the GL context was lost (a GPU reset " + kind +
                         "); create a new context and upload the fields again");
    }
  }

  /// Throws ContextError (GL_CONTEXT_LOST) or Error (any other GL error) if GL reported one
  /// since the last call. `what` says what was being done.
  void check_errors(const std::string& what) const {
    const GLenum e = glGetError();
    if (e == GL_NO_ERROR) return;
    while (glGetError() != GL_NO_ERROR) {
    }
    if (e == GL_CONTEXT_LOST) throw ContextError("lightslab::gl: " + what + ": the GL context was lost");
    throw Error("lightslab::gl: " + what + " failed with " + detail::gl_error_name(e));
  }

  /// For fault tests: makes no context current on this thread (as if another library had
  /// released it), so the next check() throws.
  void release_current() const {
    if (owned_) eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  }

 private:
  Context() : id_(next_id()) {}
  static std::uint64_t next_id() noexcept {
    static std::atomic<std::uint64_t> n{0};
    return ++n;
  }

  void open_display(Platform want) {
    const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    if (!client)
      detail::egl_fail("no EGL client extensions: EGL 1.5 or EGL_EXT_client_extensions is needed");
    // EGL_EXT_device_base is enumeration and query in one (NVIDIA's drivers may name only it)
    const bool has_base = detail::has_word(client, "EGL_EXT_device_base");
    const bool has_device = detail::has_word(client, "EGL_EXT_platform_device") &&
                            (has_base || detail::has_word(client, "EGL_EXT_device_enumeration"));
    const bool has_query = has_base || detail::has_word(client, "EGL_EXT_device_query");
    const bool has_surfaceless = detail::has_word(client, "EGL_MESA_platform_surfaceless");
    std::vector<EGLDeviceEXT> devices, hardware, software;
    if (has_device && want != Platform::surfaceless) {
      EGLint n = 0;
      if (eglQueryDevicesEXT(0, nullptr, &n) && n > 0) {
        devices.resize(static_cast<std::size_t>(n));
        if (!eglQueryDevicesEXT(n, devices.data(), &n)) n = 0;
        devices.resize(static_cast<std::size_t>(n));
      }
      // hardware first, in the driver's order; a device that cannot be queried counts as hardware
      for (EGLDeviceEXT d : devices) {
        const char* ext = has_query ? eglQueryDeviceStringEXT(d, EGL_EXTENSIONS) : nullptr;
        (detail::has_word(ext, "EGL_MESA_device_software") ? software : hardware).push_back(d);
      }
    }
    auto try_device = [&](EGLDeviceEXT dev) {
      display_ = eglGetPlatformDisplayEXT(EGL_PLATFORM_DEVICE_EXT, dev, nullptr);
      if (display_ != EGL_NO_DISPLAY && initialize()) {
        platform_ = "device";
        return true;
      }
      display_ = EGL_NO_DISPLAY;
      return false;
    };
    auto try_surfaceless = [&] {
      display_ = eglGetPlatformDisplayEXT(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
      if (display_ != EGL_NO_DISPLAY && initialize()) {
        platform_ = "surfaceless";
        return true;
      }
      display_ = EGL_NO_DISPLAY;
      return false;
    };
    // every hardware device before the surfaceless platform (Mesa's, which may be llvmpipe),
    // then the software devices
    bool ok = false;
    if (want != Platform::surfaceless)
      for (std::size_t i = 0; i < hardware.size() && !ok; ++i) ok = try_device(hardware[i]);
    if (!ok && want != Platform::device && has_surfaceless) ok = try_surfaceless();
    if (!ok && want != Platform::surfaceless)
      for (std::size_t i = 0; i < software.size() && !ok; ++i) ok = try_device(software[i]);
    if (!ok) {
      std::string why;
      if (want == Platform::surfaceless && !has_surfaceless) why = "EGL_MESA_platform_surfaceless is not offered";
      else if (want == Platform::device && !has_device) why = "EGL_EXT_platform_device is not offered";
      else if (!has_device && !has_surfaceless) why = "neither EGL_EXT_platform_device nor EGL_MESA_platform_surfaceless is offered (no EGL driver installed? Mesa's libegl-mesa0 provides llvmpipe)";
      else why = "no EGL display could be initialized on " + std::to_string(devices.size()) + " device(s)" +
                 (has_surfaceless ? " or the surfaceless platform" : "");
      detail::egl_fail("no headless EGL display: " + why);
    }
  }

  bool initialize() {
    EGLint major = 0, minor = 0;
    return eglInitialize(display_, &major, &minor) == EGL_TRUE;
  }

  void create_context(bool debug) {
    if (!eglBindAPI(EGL_OPENGL_API)) detail::egl_fail("eglBindAPI(EGL_OPENGL_API) failed: the driver has no desktop OpenGL");
    const char* ext = eglQueryString(display_, EGL_EXTENSIONS);
    EGLConfig config = nullptr;
    if (detail::has_word(ext, "EGL_KHR_no_config_context")) {
      config = EGL_NO_CONFIG_KHR;
    } else {
      const EGLint attribs[] = {EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
      EGLint n = 0;
      if (!eglChooseConfig(display_, attribs, &config, 1, &n) || n < 1)
        detail::egl_fail("no EGL config renders desktop OpenGL");
    }
    const bool can_robust = detail::has_word(ext, "EGL_EXT_create_context_robustness") || egl_version_at_least_1_5();
    for (int attempt = can_robust ? 0 : 1; attempt < 2 && context_ == EGL_NO_CONTEXT; ++attempt) {
      std::vector<EGLint> a = {EGL_CONTEXT_MAJOR_VERSION, 4, EGL_CONTEXT_MINOR_VERSION, 5,
                               EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT};
      if (debug) a.insert(a.end(), {EGL_CONTEXT_OPENGL_DEBUG, EGL_TRUE});
      if (attempt == 0)
        a.insert(a.end(), {EGL_CONTEXT_OPENGL_ROBUST_ACCESS, EGL_TRUE, EGL_CONTEXT_OPENGL_RESET_NOTIFICATION_STRATEGY,
                           EGL_LOSE_CONTEXT_ON_RESET});
      a.push_back(EGL_NONE);
      context_ = eglCreateContext(display_, config, EGL_NO_CONTEXT, a.data());
      robust_ = attempt == 0 && context_ != EGL_NO_CONTEXT;
    }
    if (context_ == EGL_NO_CONTEXT) detail::egl_fail("cannot create an OpenGL 4.5 core context on the " + platform_ + " platform");
    if (!detail::has_word(ext, "EGL_KHR_surfaceless_context") && !egl_version_at_least_1_5())
      throw ContextError("lightslab::gl::Context: the EGL display cannot make a context current without a surface "
                         "(EGL_KHR_surfaceless_context missing)");
    make_current();
  }

  bool egl_version_at_least_1_5() const {
    const char* v = eglQueryString(display_, EGL_VERSION);
    if (!v) return false;
    int major = 0, minor = 0;
    std::istringstream s(v);
    char dot = 0;
    s >> major >> dot >> minor;
    return major > 1 || (major == 1 && minor >= 5);
  }

  void read_limits() {
    const int v = epoxy_gl_version();
    version_number_ = v;
    auto str = [](GLenum e) {
      const GLubyte* s = glGetString(e);
      return s ? std::string(reinterpret_cast<const char*>(s)) : std::string("?");
    };
    renderer_ = str(GL_RENDERER);
    version_ = str(GL_VERSION);
    if (v < 45) {
      std::ostringstream s;
      s << "lightslab::gl::Context: OpenGL 4.5 is needed, the context has " << version_ << " (" << renderer_ << ")";
      throw ContextError(s.str());
    }
    if (!owned_) platform_ = "adopted";
    glGetIntegerv(GL_MAX_TEXTURE_SIZE, &limits_.max_texture_size);
    glGetIntegerv(GL_MAX_ARRAY_TEXTURE_LAYERS, &limits_.max_array_texture_layers);
    glGetIntegerv(GL_MAX_3D_TEXTURE_SIZE, &limits_.max_3d_texture_size);
    glGetIntegerv(GL_MAX_TEXTURE_BUFFER_SIZE, &limits_.max_texture_buffer_size);
    glGetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &limits_.max_renderbuffer_size);
    if (!owned_) {
      GLint strategy = 0;
      glGetIntegerv(GL_RESET_NOTIFICATION_STRATEGY, &strategy);
      robust_ = strategy == GL_LOSE_CONTEXT_ON_RESET;
    }
  }

  void release() noexcept {
    if (owned_ && display_ != EGL_NO_DISPLAY) {
      if (eglGetCurrentContext() == context_) eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
      if (context_ != EGL_NO_CONTEXT) eglDestroyContext(display_, context_);
      // The display is not terminated: other contexts of this process may share it (EGL displays
      // are per platform and device, not per context).
    }
    display_ = EGL_NO_DISPLAY;
    context_ = EGL_NO_CONTEXT;
  }

  EGLDisplay display_ = EGL_NO_DISPLAY;
  EGLContext context_ = EGL_NO_CONTEXT;
  bool owned_ = false;
  bool robust_ = false;
  int version_number_ = 0;
  std::uint64_t id_ = 0;
  std::string platform_;
  std::string renderer_, version_;
  Limits limits_;
};

}  // namespace lightslab::gl
