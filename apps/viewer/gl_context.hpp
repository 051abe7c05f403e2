#pragma once
// An OpenGL 3.3 core context: a GLFW window (the interactive viewer, or a hidden one for
// offscreen frames under X or Xvfb), or with no display an EGL context on Mesa's
// surfaceless platform (no window system at all). Failures come back as a message, not
// an exception or a crash, so that the commands can exit cleanly.
#include <memory>
#include <string>

struct GLFWwindow;

namespace sphcut::viewer {

class GlContext {
 public:
  enum class Kind { Window, HiddenWindow, Surfaceless };

  // A visible window of the given size.
  static std::unique_ptr<GlContext> window(int width, int height, const char* title,
                                           std::string& error);
  // A context to draw into framebuffer objects: a hidden GLFW window when there is a
  // display, else EGL surfaceless.
  static std::unique_ptr<GlContext> offscreen(std::string& error);

  ~GlContext();
  GlContext(const GlContext&) = delete;
  GlContext& operator=(const GlContext&) = delete;

  Kind kind() const { return kind_; }
  GLFWwindow* glfw() const { return window_; }  // null for Surfaceless
  std::string description() const;              // renderer and version strings

 private:
  GlContext() = default;
  Kind kind_ = Kind::Window;
  GLFWwindow* window_ = nullptr;
  void* egl_display_ = nullptr;
  void* egl_context_ = nullptr;
};

}  // namespace sphcut::viewer
