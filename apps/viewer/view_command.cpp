// `sphcut view [SCENE|REPLAY]`: the interactive viewer. The simulation runs on its own
// thread (driver/simulation_thread.hpp); this thread only draws the newest frame, handles
// input and pushes scalpel poses and parameter changes to the simulation's queue. Controls:
// docs/viewer.md.
#include <epoxy/gl.h>
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <imgui.h>
#include <imgui_impl_glfw.h>
#include <imgui_impl_opengl3.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <memory>
#include <vector>

#include "gl_context.hpp"
#include "png.hpp"
#include "sphcut/driver/run.hpp"
#include "sphcut/driver/simulation_thread.hpp"
#include "sphcut/surface/mesh_analysis.hpp"
#include "viewer.hpp"
#include "viewer_session.hpp"

namespace sphcut::viewer {

OrbitCamera camera_for(const Scene& scene, const CameraAngles& angles);  // render_command.cpp

namespace {

// SIGINT and SIGTERM close the viewer as Esc does (the replay and screenshot are written).
volatile std::sig_atomic_t stop_requested = 0;
extern "C" void on_stop_signal(int) { stop_requested = 1; }

// The mouse and keys between two frames (GLFW callbacks write it).
struct Input {
  double wheel = 0;
  std::vector<int> pressed;  // keys pressed since the last frame (a tap can fall between two)
};
Input input;

void on_scroll(GLFWwindow* w, double dx, double dy) {
  ImGui_ImplGlfw_ScrollCallback(w, dx, dy);
  if (!ImGui::GetIO().WantCaptureMouse) input.wheel += dy;
}

void on_key(GLFWwindow* w, int key, int scancode, int action, int mods) {
  ImGui_ImplGlfw_KeyCallback(w, key, scancode, action, mods);
  if (action == GLFW_PRESS && !ImGui::GetIO().WantCaptureKeyboard) input.pressed.push_back(key);
}

const char* const surface_modes[] = {"full", "every k", "changed only", "iso band"};

class Viewer {
 public:
  Viewer(Replay replay, bool is_replay, const ViewOptions& options, GlContext& context)
      : options_(options),
        context_(context),
        session_(std::move(replay), is_replay, session_options(options)) {
    session_.style = options.style;
    camera_ = camera_for(session_.replay().scene, options.camera);
    load_parameters();
  }

  // Returns the exit code.
  int run() {
    GLFWwindow* window = context_.glfw();
    while (!glfwWindowShouldClose(window) && !stop_requested) {
      glfwPollEvents();
      session_.refresh();
      handle_input(window);
      int width = 0, height = 0;
      glfwGetFramebufferSize(window, &width, &height);
      glBindFramebuffer(GL_FRAMEBUFFER, 0);
      SimulationFrame shown = session_.frame();
      if (!shown.blade || session_.user_moved_blade()) shown.blade = session_.blade();
      renderer_.draw(shown, camera_, style(), width, height);
      if (session_.movie) save_movie_frame(width, height);
      const bool end = options_.exit_at_end && session_.frame().at_end;
      if (end) {
        finish(width, height);
        return 0;
      }
      panel();
      glfwSwapBuffers(window);
      frames_since_ += 1;
      const double now = glfwGetTime();
      if (now - fps_start_ >= 0.5) {
        fps_ = frames_since_ / (now - fps_start_);
        fps_start_ = now;
        frames_since_ = 0;
      }
    }
    int width = 0, height = 0;
    glfwGetFramebufferSize(window, &width, &height);
    finish(width, height);
    return 0;
  }

 private:
  static SessionOptions session_options(const ViewOptions& v) {
    SessionOptions o;
    o.speed = v.speed;
    o.exit_at_end = v.exit_at_end;
    o.paused = v.paused;
    o.force = v.force;
    o.record = v.record;
    return o;
  }

  RenderStyle style() const {
    RenderStyle s = session_.style;
    s.spacing = session_.replay().scene.model.body.spacing;
    s.blade_length = session_.replay().scalpel.blade.length;
    return s;
  }

  void load_parameters() {
    const SimulationFrame& f = session_.frame();
    youngs_ = static_cast<float>(f.material_parameters.youngs_modulus);
    poisson_ = static_cast<float>(f.material_parameters.poisson_ratio);
    relaxation_ = static_cast<float>(f.material_parameters.relaxation_time);
    density_ = static_cast<float>(f.material_parameters.density);
    for (int k = 0; k < 3; ++k) gravity_[k] = static_cast<float>(f.gravity[k]);
    dt_ = static_cast<float>(f.dt);
    method_ = f.method == CutMethod::Split ? 0 : 1;
  }

  void handle_input(GLFWwindow* window) {
    const ImGuiIO& io = ImGui::GetIO();
    double x = 0, y = 0;
    glfwGetCursorPos(window, &x, &y);
    int w = 1, h = 1;
    glfwGetWindowSize(window, &w, &h);
    const float aspect = static_cast<float>(w) / static_cast<float>(std::max(h, 1));
    const float dx = static_cast<float>(x - last_x_), dy = static_cast<float>(y - last_y_);
    last_x_ = x;
    last_y_ = y;
    const bool mouse = !io.WantCaptureMouse;
    const bool shift = glfwGetKey(window, GLFW_KEY_LEFT_SHIFT) == GLFW_PRESS ||
                       glfwGetKey(window, GLFW_KEY_RIGHT_SHIFT) == GLFW_PRESS;
    const bool left = glfwGetMouseButton(window, GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS;
    const bool middle = glfwGetMouseButton(window, GLFW_MOUSE_BUTTON_MIDDLE) == GLFW_PRESS;
    const bool right = glfwGetMouseButton(window, GLFW_MOUSE_BUTTON_RIGHT) == GLFW_PRESS;
    if (mouse && left && !shift) camera_.orbit(-0.008f * dx, 0.008f * dy);
    if (mouse && (middle || (left && shift)))
      camera_.pan(-dx / static_cast<float>(h), dy / static_cast<float>(h));
    const Real dxl = session_.replay().scene.model.body.spacing;
    const Vec3 forward = camera_.forward().cast<Real>(), side = camera_.right().cast<Real>();
    if (mouse && right && (dx != 0 || dy != 0)) {
      // The tip follows the mouse on the plane through it that faces the camera.
      const float sx = static_cast<float>(2 * x / w - 1), sy = static_cast<float>(1 - 2 * y / h);
      BladePose p = session_.blade();
      p.tip = camera_.on_view_plane(sx, sy, aspect, p.tip.cast<float>()).cast<Real>();
      session_.move_blade(p);
    }
    if (input.wheel != 0) {
      if (right)  // with the right button: the blade in depth
        session_.push_blade(0.5 * dxl * input.wheel, forward);
      else
        camera_.zoom(std::pow(0.9f, static_cast<float>(input.wheel)));
      input.wheel = 0;
    }
    if (!io.WantCaptureKeyboard) {
      // Held, or pressed since the last frame (a tap shorter than a frame still counts).
      auto key = [&](int k) {
        return glfwGetKey(window, k) == GLFW_PRESS ||
               std::find(input.pressed.begin(), input.pressed.end(), k) != input.pressed.end();
      };
      const Real turn = 0.03;  // radians per frame held
      if (key(GLFW_KEY_W)) session_.push_blade(0.1 * dxl, forward);
      if (key(GLFW_KEY_S)) session_.push_blade(-0.1 * dxl, forward);
      if (key(GLFW_KEY_Q)) session_.turn_blade(turn, forward);
      if (key(GLFW_KEY_E)) session_.turn_blade(-turn, forward);
      if (key(GLFW_KEY_Z)) session_.turn_blade(turn, side);
      if (key(GLFW_KEY_X)) session_.turn_blade(-turn, side);
    }
    for (const int k : input.pressed) {
      switch (k) {
        case GLFW_KEY_SPACE:
          session_.toggle_pause();
          break;
        case GLFW_KEY_N:
          session_.single_step();
          break;
        case GLFW_KEY_R:
          camera_ = camera_for(session_.replay().scene, options_.camera);
          break;
        case GLFW_KEY_P:
          session_.screenshot_requested = true;
          break;
        case GLFW_KEY_M:
          session_.movie = !session_.movie;
          break;
        case GLFW_KEY_F2:
          session_.save_replay();
          break;
        case GLFW_KEY_ESCAPE:
          glfwSetWindowShouldClose(window, GLFW_TRUE);
          break;
        default:
          break;
      }
    }
    input.pressed.clear();
    session_.send_blade();
  }

  void panel() {
    ImGui_ImplOpenGL3_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    ImGui::NewFrame();
    ImGui::SetNextWindowPos(ImVec2(10, 10), ImGuiCond_FirstUseEver);
    ImGui::SetNextWindowSize(ImVec2(330, 0), ImGuiCond_FirstUseEver);
    ImGui::Begin("sphcut");
    const SimulationFrame& f = session_.frame();
    ImGui::Text("%s", session_.replay().scene.name.c_str());
    ImGui::Text("step %lld   t = %.3f%s", static_cast<long long>(f.step), f.time,
                f.at_end ? "   (end of replay)" : "");
    ImGui::Text("%.0f fps   %.0f steps/s   surface %.2f ms", fps_, f.steps_per_second,
                f.surface_ms);
    ImGui::Text("material %d   hybrid %d   ghost %d", f.material, f.hybrid, f.ghost);
    ImGui::Text("cut surfaces %zu   blade %s", f.cuts.size(),
                f.blade_in_body ? "IN BODY" : "outside");
    if (!f.message.empty()) ImGui::TextColored(ImVec4(1, 0.4f, 0.3f, 1), "%s", f.message.c_str());
    if (ImGui::Button(session_.paused() ? "Run" : "Pause")) session_.toggle_pause();
    ImGui::SameLine();
    if (ImGui::Button("Step")) session_.single_step();
    ImGui::SameLine();
    if (ImGui::Button("Reset")) {
      session_.reset();
      load_parameters();
    }
    ImGui::SameLine();
    if (ImGui::Button("Save replay")) session_.save_replay();
    ImGui::InputText("##scene", scene_path_, sizeof scene_path_);
    ImGui::SameLine();
    if (ImGui::Button("Load") && session_.load(scene_path_)) {
      camera_ = camera_for(session_.replay().scene, options_.camera);
      load_parameters();
    }

    if (ImGui::CollapsingHeader("Material and time", ImGuiTreeNodeFlags_DefaultOpen)) {
      if (ImGui::InputFloat("E", &youngs_, 0, 0, "%.4g", ImGuiInputTextFlags_EnterReturnsTrue))
        session_.set_parameter(ReplayParameter::YoungsModulus, youngs_);
      if (ImGui::InputFloat("nu", &poisson_, 0, 0, "%.4g", ImGuiInputTextFlags_EnterReturnsTrue))
        session_.set_parameter(ReplayParameter::PoissonRatio, poisson_);
      if (ImGui::InputFloat("T", &relaxation_, 0, 0, "%.4g", ImGuiInputTextFlags_EnterReturnsTrue))
        session_.set_parameter(ReplayParameter::RelaxationTime, relaxation_);
      if (ImGui::InputFloat("rho", &density_, 0, 0, "%.4g", ImGuiInputTextFlags_EnterReturnsTrue))
        session_.set_parameter(ReplayParameter::Density, density_);
      if (ImGui::InputFloat3("gravity", gravity_, "%.4g", ImGuiInputTextFlags_EnterReturnsTrue))
        session_.set_gravity(Vec3(gravity_[0], gravity_[1], gravity_[2]));
      if (ImGui::InputFloat("dt", &dt_, 0, 0, "%.4g", ImGuiInputTextFlags_EnterReturnsTrue))
        session_.set_parameter(ReplayParameter::Dt, dt_);
      ImGui::TextDisabled("(Enter applies a value)");
    }
    if (ImGui::CollapsingHeader("Scalpel", ImGuiTreeNodeFlags_DefaultOpen)) {
      const char* methods[] = {"split", "convert"};
      if (ImGui::Combo("cut method", &method_, methods, 2))
        session_.set_method(method_ == 0 ? CutMethod::Split : CutMethod::Convert);
      if (ImGui::Button("End cut")) session_.end_cut();
      ImGui::TextDisabled("right drag: move  wheel+right, W/S: depth  Q/E, Z/X: turn");
    }
    if (ImGui::CollapsingHeader("Display", ImGuiTreeNodeFlags_DefaultOpen)) {
      RenderStyle& style = session_.style;
      int body = static_cast<int>(style.body);
      const char* bodies[] = {"surface", "splats", "none"};
      if (ImGui::Combo("body", &body, bodies, 3)) style.body = static_cast<BodyStyle>(body);
      ImGui::Checkbox("particles", &style.particles);
      ImGui::SameLine();
      ImGui::Checkbox("ghosts", &style.ghosts);
      int colour = static_cast<int>(style.colour);
      const char* colours[] = {"velocity", "kind"};
      if (ImGui::Combo("colour", &colour, colours, 2))
        style.colour = static_cast<ParticleColour>(colour);
      ImGui::Checkbox("cut surfaces", &style.cuts);
      ImGui::SameLine();
      ImGui::Checkbox("blade", &style.blade);
      bool changed = ImGui::Combo("surface mode", &surface_mode_, surface_modes, 4);
      if (surface_mode_ == 1) changed = ImGui::SliderInt("k", &surface_every_, 1, 50) || changed;
      if (changed)
        session_.set_surface_mode(static_cast<SurfaceMode>(surface_mode_), surface_every_);
      if (ImGui::Button("Screenshot")) session_.screenshot_requested = true;
      ImGui::SameLine();
      if (ImGui::Button(session_.movie ? "Stop movie" : "Record movie"))
        session_.movie = !session_.movie;
    }
    if (!session_.status().empty()) ImGui::TextWrapped("%s", session_.status().c_str());
    ImGui::End();
    ImGui::Render();
    if (session_.screenshot_requested) {  // the scene without the panel
      session_.screenshot_requested = false;
      int width = 0, height = 0;
      glfwGetFramebufferSize(context_.glfw(), &width, &height);
      char name[40];
      std::snprintf(name, sizeof name, "screenshot_%03d.png", screenshots_++);
      save_png(name, width, height);
    }
    ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
  }

  void save_png(const std::filesystem::path& file, int width, int height) {
    try {
      glReadBuffer(GL_BACK);
      write_png(file, width, height, read_pixels(width, height));
      session_.set_status("saved " + file.string());
    } catch (const std::exception& e) {
      session_.set_status(e.what());
    }
  }

  void save_movie_frame(int width, int height) {
    std::error_code ec;
    std::filesystem::create_directories(options_.movie_directory, ec);
    char name[32];
    std::snprintf(name, sizeof name, "frame_%05d.png", movie_frames_++);
    save_png(options_.movie_directory / name, width, height);
  }

  void finish(int width, int height) {
    if (!options_.screenshot.empty()) {
      // The last frame drawn, without the panel.
      renderer_.draw(session_.frame(), camera_, style(), width, height);
      save_png(options_.screenshot, width, height);
      std::printf("view: screenshot %s\n", options_.screenshot.string().c_str());
    }
    std::unique_ptr<LiveSimulation> sim = session_.stop();
    const SimulationFrame& f = session_.frame();
    const MeshAnalysis a = analyse_mesh(f.surface);
    std::printf(
        "view: %s ended at step %lld, t = %g: %d material, %d hybrid particles, %zu cut "
        "surfaces, organ surface %zu components (%d triangles)\n",
        session_.replay().scene.name.c_str(), static_cast<long long>(sim->state().step),
        sim->state().time, f.material, f.hybrid, f.cuts.size(), a.components.size(), a.triangles);
    if (!options_.record.empty()) {
      write_replay(options_.record, sim->recording());
      std::printf("view: replay %s\n", options_.record.string().c_str());
    }
  }

  ViewOptions options_;
  GlContext& context_;
  Renderer renderer_;
  ViewerSession session_;
  OrbitCamera camera_;
  int movie_frames_ = 0, screenshots_ = 0;
  double last_x_ = 0, last_y_ = 0;
  double fps_ = 0, fps_start_ = 0;
  int frames_since_ = 0;
  float youngs_ = 0, poisson_ = 0, relaxation_ = 0, density_ = 0, dt_ = 0;
  float gravity_[3] = {0, 0, 0};
  int method_ = 0;
  int surface_mode_ = 0, surface_every_ = 5;
  char scene_path_[512] = "";
};

}  // namespace

int view(const std::string& source, const ViewOptions& options) {
  bool is_replay = false;
  Replay replay = load_source(source, is_replay);
  if (options.threads > 0) omp_set_num_threads(options.threads);
  std::string error;
  const auto context = GlContext::window(options.width, options.height, "sphcut", error);
  if (!context) {
    std::fprintf(stderr, "sphcut view: %s\n", error.c_str());
    return exit_no_display;
  }
  glfwSwapInterval(1);
  std::signal(SIGINT, on_stop_signal);
  std::signal(SIGTERM, on_stop_signal);
  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGui::GetIO().IniFilename = nullptr;  // no imgui.ini in the working directory
  ImGui::StyleColorsDark();
  ImGui_ImplGlfw_InitForOpenGL(context->glfw(), true);
  glfwSetScrollCallback(context->glfw(), on_scroll);
  glfwSetKeyCallback(context->glfw(), on_key);
  ImGui_ImplOpenGL3_Init("#version 330 core");
  int code = 0;
  {
    Viewer viewer(std::move(replay), is_replay, options, *context);
    code = viewer.run();
  }
  ImGui_ImplOpenGL3_Shutdown();
  ImGui_ImplGlfw_Shutdown();
  ImGui::DestroyContext();
  return code;
}

}  // namespace sphcut::viewer
