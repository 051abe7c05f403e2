#include "gl_context.hpp"

#include <epoxy/egl.h>
#include <epoxy/gl.h>
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include <cstdlib>
#include <string>

namespace sphcut::viewer {
namespace {

std::string glfw_error;

void on_glfw_error(int, const char* description) { glfw_error = description; }

bool have_display() {
  const char* d = std::getenv("DISPLAY");
  const char* w = std::getenv("WAYLAND_DISPLAY");
  return (d && *d) || (w && *w);
}

// GLFW initialised once for the process.
bool init_glfw(std::string& error) {
  static int state = 0;  // 0: not tried, 1: ok, -1: failed
  if (state == 0) {
    glfwSetErrorCallback(on_glfw_error);
    state = glfwInit() ? 1 : -1;
    if (state < 0) error = "cannot initialise GLFW: " + glfw_error;
  } else if (state < 0) {
    error = "cannot initialise GLFW: " + glfw_error;
  }
  return state > 0;
}

GLFWwindow* make_window(int width, int height, const char* title, bool visible,
                        std::string& error) {
  if (!have_display()) {
    error =
        "no display: DISPLAY is not set (run under X, or headless with `xvfb-run -a sphcut "
        "...`; `sphcut render` needs no display)";
    return nullptr;
  }
  if (!init_glfw(error)) return nullptr;
  glfwDefaultWindowHints();
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  glfwWindowHint(GLFW_VISIBLE, visible ? GLFW_TRUE : GLFW_FALSE);
  glfwWindowHint(GLFW_SAMPLES, 4);
  GLFWwindow* w = glfwCreateWindow(width, height, title, nullptr, nullptr);
  if (!w) {
    error = "cannot create an OpenGL 3.3 core context: " + glfw_error;
    return nullptr;
  }
  glfwMakeContextCurrent(w);
  return w;
}

}  // namespace

std::unique_ptr<GlContext> GlContext::window(int width, int height, const char* title,
                                             std::string& error) {
  GLFWwindow* w = make_window(width, height, title, true, error);
  if (!w) return nullptr;
  std::unique_ptr<GlContext> c(new GlContext);
  c->kind_ = Kind::Window;
  c->window_ = w;
  return c;
}

std::unique_ptr<GlContext> GlContext::offscreen(std::string& error) {
  if (have_display()) {
    GLFWwindow* w = make_window(64, 64, "sphcut render", false, error);
    if (!w) return nullptr;
    std::unique_ptr<GlContext> c(new GlContext);
    c->kind_ = Kind::HiddenWindow;
    c->window_ = w;
    return c;
  }
  // No display: EGL on Mesa's surfaceless platform, drawing into framebuffer objects.
  if (!epoxy_has_egl_extension(EGL_NO_DISPLAY, "EGL_MESA_platform_surfaceless")) {
    error =
        "no display (DISPLAY is not set) and EGL has no surfaceless platform "
        "(EGL_MESA_platform_surfaceless): run under `xvfb-run -a`";
    return nullptr;
  }
  EGLDisplay display =
      eglGetPlatformDisplayEXT(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
  EGLint major = 0, minor = 0;
  if (display == EGL_NO_DISPLAY || !eglInitialize(display, &major, &minor)) {
    error = "no display, and EGL's surfaceless display cannot be initialised";
    return nullptr;
  }
  const EGLint config_attributes[] = {EGL_SURFACE_TYPE, EGL_PBUFFER_BIT, EGL_RENDERABLE_TYPE,
                                      EGL_OPENGL_BIT, EGL_NONE};
  EGLConfig config = nullptr;
  EGLint configs = 0;
  eglChooseConfig(display, config_attributes, &config, 1, &configs);
  if (!eglBindAPI(EGL_OPENGL_API)) {
    error = "no display, and EGL cannot bind the OpenGL API";
    eglTerminate(display);
    return nullptr;
  }
  const EGLint context_attributes[] = {EGL_CONTEXT_MAJOR_VERSION,
                                       3,
                                       EGL_CONTEXT_MINOR_VERSION,
                                       3,
                                       EGL_CONTEXT_OPENGL_PROFILE_MASK,
                                       EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                                       EGL_NONE};
  EGLContext context = eglCreateContext(display, configs > 0 ? config : EGL_NO_CONFIG_KHR,
                                        EGL_NO_CONTEXT, context_attributes);
  if (context == EGL_NO_CONTEXT ||
      !eglMakeCurrent(display, EGL_NO_SURFACE, EGL_NO_SURFACE, context)) {
    error = "no display, and EGL cannot make an OpenGL 3.3 core context";
    if (context != EGL_NO_CONTEXT) eglDestroyContext(display, context);
    eglTerminate(display);
    return nullptr;
  }
  std::unique_ptr<GlContext> c(new GlContext);
  c->kind_ = Kind::Surfaceless;
  c->egl_display_ = display;
  c->egl_context_ = context;
  return c;
}

GlContext::~GlContext() {
  if (window_) glfwDestroyWindow(window_);
  if (egl_display_) {
    eglMakeCurrent(egl_display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglDestroyContext(egl_display_, egl_context_);
    eglTerminate(egl_display_);
    // eglTerminate leaves this thread's EGL state (Mesa's and libglvnd's, 56 bytes each)
    // allocated until the thread releases it; LeakSanitizer reports it otherwise.
    eglReleaseThread();
  }
}

std::string GlContext::description() const {
  const auto text = [](GLenum name) {
    const GLubyte* s = glGetString(name);
    return s ? std::string(reinterpret_cast<const char*>(s)) : std::string("?");
  };
  return text(GL_RENDERER) + ", OpenGL " + text(GL_VERSION);
}

}  // namespace sphcut::viewer
