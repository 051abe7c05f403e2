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
      : replay_(std::move(replay)), is_replay_(is_replay), options_(options), context_(context) {
    style_ = options.style;
    start();
    camera_ = camera_for(replay_.scene, options.camera);
    const BoxBody& body = replay_.scene.model.body;
    // The blade waits beside the body, edge up, until the user moves it.
    pose_.tip = body.origin +
                Vec3(0.5 * body.extent().x(), -0.25 * body.extent().y(), -0.15 * body.extent().z());
    pose_.edge = Vec3::UnitZ();
  }

  // Returns the exit code.
  int run() {
    GLFWwindow* window = context_.glfw();
    while (!glfwWindowShouldClose(window) && !stop_requested) {
      glfwPollEvents();
      frame_ = thread_->latest();
      handle_input(window);
      int width = 0, height = 0;
      glfwGetFramebufferSize(window, &width, &height);
      glBindFramebuffer(GL_FRAMEBUFFER, 0);
      RenderStyle style = style_;
      style.spacing = replay_.scene.model.body.spacing;
      style.blade_length = replay_.scalpel.blade.length;
      SimulationFrame shown = *frame_;
      if (!shown.blade || user_moved_blade_) shown.blade = pose_;
      renderer_.draw(shown, camera_, style, width, height);
      if (movie_) save_movie_frame(width, height);
      const bool end = options_.exit_at_end && frame_->at_end;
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
  void start() {
    auto sim = std::make_unique<LiveSimulation>(replay_, options_.force);
    SimulationThreadOptions o;
    o.speed = options_.speed;
    o.playback = replay_.events;
    playback_ = replay_.events;
    o.end_step = is_replay_ || options_.exit_at_end ? replay_.steps : -1;
    o.surface = replay_.scene.surface.value_or(SurfaceSettings{});
    surface_settings_ = *o.surface;
    o.start_paused = options_.paused;
    paused_ = options_.paused;
    thread_.reset();
    thread_ = std::make_unique<SimulationThread>(std::move(sim), o);
    frame_ = thread_->latest();
    load_parameters();
  }

  void load_parameters() {
    const SimulationFrame& f = *frame_;
    youngs_ = static_cast<float>(f.material_parameters.youngs_modulus);
    poisson_ = static_cast<float>(f.material_parameters.poisson_ratio);
    relaxation_ = static_cast<float>(f.material_parameters.relaxation_time);
    density_ = static_cast<float>(f.material_parameters.density);
    for (int k = 0; k < 3; ++k) gravity_[k] = static_cast<float>(f.gravity[k]);
    dt_ = static_cast<float>(f.dt);
    method_ = f.method == CutMethod::Split ? 0 : 1;
  }

  void push_pose() {
    ReplayEvent e;
    e.pose = {pose_.tip, pose_.edge.normalized()};
    pose_.edge = e.pose.edge;
    thread_->push(e);
    user_moved_blade_ = true;
  }

  void push_set(ReplayParameter p, Real value) {
    ReplayEvent e;
    e.kind = ReplayEventKind::Set;
    e.parameter = p;
    e.value = Vec3(value, 0, 0);
    thread_->push(e);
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
    const Real dxl = replay_.scene.model.body.spacing;
    bool moved = false;
    if (mouse && right && (dx != 0 || dy != 0)) {
      // The tip follows the mouse on the plane through it that faces the camera.
      const float sx = static_cast<float>(2 * x / w - 1), sy = static_cast<float>(1 - 2 * y / h);
      pose_.tip = camera_.on_view_plane(sx, sy, aspect, pose_.tip.cast<float>()).cast<Real>();
      moved = true;
    }
    if (input.wheel != 0) {
      if (right) {  // with the right button: the blade in depth
        pose_.tip += 0.5 * dxl * input.wheel * camera_.forward().cast<Real>();
        moved = true;
      } else {
        camera_.zoom(std::pow(0.9f, static_cast<float>(input.wheel)));
      }
      input.wheel = 0;
    }
    if (!io.WantCaptureKeyboard) {
      const Vec3 forward = camera_.forward().cast<Real>(), side = camera_.right().cast<Real>();
      auto key = [&](int k) { return glfwGetKey(window, k) == GLFW_PRESS; };
      const Real turn = 0.03;  // radians per frame held
      if (key(GLFW_KEY_W)) pose_.tip += 0.1 * dxl * forward, moved = true;
      if (key(GLFW_KEY_S)) pose_.tip -= 0.1 * dxl * forward, moved = true;
      if (key(GLFW_KEY_Q)) pose_.edge = Eigen::AngleAxisd(turn, forward) * pose_.edge, moved = true;
      if (key(GLFW_KEY_E))
        pose_.edge = Eigen::AngleAxisd(-turn, forward) * pose_.edge, moved = true;
      if (key(GLFW_KEY_Z)) pose_.edge = Eigen::AngleAxisd(turn, side) * pose_.edge, moved = true;
      if (key(GLFW_KEY_X)) pose_.edge = Eigen::AngleAxisd(-turn, side) * pose_.edge, moved = true;
    }
    for (const int k : input.pressed) {
      switch (k) {
        case GLFW_KEY_SPACE:
          toggle_pause();
          break;
        case GLFW_KEY_N:
          thread_->single_step();
          break;
        case GLFW_KEY_R:
          camera_ = camera_for(replay_.scene, options_.camera);
          break;
        case GLFW_KEY_P:
          screenshot_requested_ = true;
          break;
        case GLFW_KEY_M:
          movie_ = !movie_;
          break;
        case GLFW_KEY_F2:
          save_replay();
          break;
        case GLFW_KEY_ESCAPE:
          glfwSetWindowShouldClose(window, GLFW_TRUE);
          break;
        default:
          break;
      }
    }
    input.pressed.clear();
    if (moved) push_pose();
  }

  void toggle_pause() {
    paused_ = !paused_;
    thread_->set_paused(paused_);
  }

  void panel() {
    ImGui_ImplOpenGL3_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    ImGui::NewFrame();
    ImGui::SetNextWindowPos(ImVec2(10, 10), ImGuiCond_FirstUseEver);
    ImGui::SetNextWindowSize(ImVec2(330, 0), ImGuiCond_FirstUseEver);
    ImGui::Begin("sphcut");
    const SimulationFrame& f = *frame_;
    ImGui::Text("%s", replay_.scene.name.c_str());
    ImGui::Text("step %lld   t = %.3f%s", static_cast<long long>(f.step), f.time,
                f.at_end ? "   (end of replay)" : "");
    ImGui::Text("%.0f fps   %.0f steps/s   surface %.2f ms", fps_, f.steps_per_second,
                f.surface_ms);
    ImGui::Text("material %d   hybrid %d   ghost %d", f.material, f.hybrid, f.ghost);
    ImGui::Text("cut surfaces %zu   blade %s", f.cuts.size(),
                f.blade_in_body ? "IN BODY" : "outside");
    if (!f.message.empty()) ImGui::TextColored(ImVec4(1, 0.4f, 0.3f, 1), "%s", f.message.c_str());
    if (ImGui::Button(paused_ ? "Run" : "Pause")) toggle_pause();
    ImGui::SameLine();
    if (ImGui::Button("Step")) thread_->single_step();
    ImGui::SameLine();
    if (ImGui::Button("Reset")) {
      start();
      user_moved_blade_ = false;
    }
    ImGui::SameLine();
    if (ImGui::Button("Save replay")) save_replay();
    ImGui::InputText("##scene", scene_path_, sizeof scene_path_);
    ImGui::SameLine();
    if (ImGui::Button("Load")) load(scene_path_);

    if (ImGui::CollapsingHeader("Material and time", ImGuiTreeNodeFlags_DefaultOpen)) {
      if (ImGui::InputFloat("E", &youngs_, 0, 0, "%.4g", ImGuiInputTextFlags_EnterReturnsTrue))
        push_set(ReplayParameter::YoungsModulus, youngs_);
      if (ImGui::InputFloat("nu", &poisson_, 0, 0, "%.4g", ImGuiInputTextFlags_EnterReturnsTrue))
        push_set(ReplayParameter::PoissonRatio, poisson_);
      if (ImGui::InputFloat("T", &relaxation_, 0, 0, "%.4g", ImGuiInputTextFlags_EnterReturnsTrue))
        push_set(ReplayParameter::RelaxationTime, relaxation_);
      if (ImGui::InputFloat("rho", &density_, 0, 0, "%.4g", ImGuiInputTextFlags_EnterReturnsTrue))
        push_set(ReplayParameter::Density, density_);
      if (ImGui::InputFloat3("gravity", gravity_, "%.4g", ImGuiInputTextFlags_EnterReturnsTrue)) {
        ReplayEvent e;
        e.kind = ReplayEventKind::Set;
        e.parameter = ReplayParameter::Gravity;
        e.value = Vec3(gravity_[0], gravity_[1], gravity_[2]);
        thread_->push(e);
      }
      if (ImGui::InputFloat("dt", &dt_, 0, 0, "%.4g", ImGuiInputTextFlags_EnterReturnsTrue))
        push_set(ReplayParameter::Dt, dt_);
      ImGui::TextDisabled("(Enter applies a value)");
    }
    if (ImGui::CollapsingHeader("Scalpel", ImGuiTreeNodeFlags_DefaultOpen)) {
      const char* methods[] = {"split", "convert"};
      if (ImGui::Combo("cut method", &method_, methods, 2)) {
        ReplayEvent e;
        e.kind = ReplayEventKind::Set;
        e.parameter = ReplayParameter::CutMethod;
        e.method = method_ == 0 ? CutMethod::Split : CutMethod::Convert;
        thread_->push(e);
      }
      if (ImGui::Button("End cut")) {
        ReplayEvent e;
        e.kind = ReplayEventKind::Finish;
        thread_->push(e);
      }
      ImGui::TextDisabled("right drag: move  wheel+right, W/S: depth  Q/E, Z/X: turn");
    }
    if (ImGui::CollapsingHeader("Display", ImGuiTreeNodeFlags_DefaultOpen)) {
      int body = static_cast<int>(style_.body);
      const char* bodies[] = {"surface", "splats", "none"};
      if (ImGui::Combo("body", &body, bodies, 3)) style_.body = static_cast<BodyStyle>(body);
      ImGui::Checkbox("particles", &style_.particles);
      ImGui::SameLine();
      ImGui::Checkbox("ghosts", &style_.ghosts);
      int colour = static_cast<int>(style_.colour);
      const char* colours[] = {"velocity", "kind"};
      if (ImGui::Combo("colour", &colour, colours, 2))
        style_.colour = static_cast<ParticleColour>(colour);
      ImGui::Checkbox("cut surfaces", &style_.cuts);
      ImGui::SameLine();
      ImGui::Checkbox("blade", &style_.blade);
      bool changed = ImGui::Combo("surface mode", &surface_mode_, surface_modes, 4);
      if (surface_mode_ == 1) changed = ImGui::SliderInt("k", &surface_every_, 1, 50) || changed;
      if (changed) {
        SurfaceSettings s = surface_settings_;
        s.density.mode = surface_mode_ == 2   ? DensityUpdateMode::MovedParticles
                         : surface_mode_ == 3 ? DensityUpdateMode::NearIso
                                              : DensityUpdateMode::Full;
        thread_->set_surface(s, surface_mode_ == 1 ? surface_every_ : 1);
      }
      if (ImGui::Button("Screenshot")) screenshot_requested_ = true;
      ImGui::SameLine();
      if (ImGui::Button(movie_ ? "Stop movie" : "Record movie")) movie_ = !movie_;
    }
    if (!status_.empty()) ImGui::TextWrapped("%s", status_.c_str());
    ImGui::End();
    ImGui::Render();
    if (screenshot_requested_) {  // the scene without the panel
      screenshot_requested_ = false;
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
      status_ = "saved " + file.string();
    } catch (const std::exception& e) {
      status_ = e.what();
    }
  }

  void save_movie_frame(int width, int height) {
    std::error_code ec;
    std::filesystem::create_directories(options_.movie_directory, ec);
    char name[32];
    std::snprintf(name, sizeof name, "frame_%05d.png", movie_frames_++);
    save_png(options_.movie_directory / name, width, height);
  }

  std::filesystem::path record_path() const {
    return options_.record.empty() ? std::filesystem::path("session.replay.json") : options_.record;
  }

  void save_replay() {
    // Stops the thread for a moment: the recording is the simulation's own.
    std::unique_ptr<LiveSimulation> sim = thread_->stop();
    // What the thread had not played yet goes to the next one.
    playback_.erase(playback_.begin(),
                    playback_.begin() + static_cast<std::ptrdiff_t>(thread_->playback_applied()));
    const Replay r = sim->recording();
    try {
      write_replay(record_path(), r);
      status_ = "saved " + record_path().string() + " (" + std::to_string(r.events.size()) +
                " events, " + std::to_string(r.steps) + " steps)";
    } catch (const std::exception& e) {
      status_ = e.what();
    }
    restart_with(std::move(sim));
  }

  // Continues a simulation taken out of its thread, where it was.
  void restart_with(std::unique_ptr<LiveSimulation> sim) {
    SimulationThreadOptions o;
    o.speed = options_.speed;
    o.end_step = is_replay_ || options_.exit_at_end ? replay_.steps : -1;
    o.playback = playback_;
    o.surface = surface_settings_;
    o.start_paused = paused_;
    thread_ = std::make_unique<SimulationThread>(std::move(sim), o);
  }

  void load(const std::string& path) {
    try {
      bool is_replay = false;
      Replay r = load_source(path, is_replay);
      replay_ = std::move(r);
      is_replay_ = is_replay;
      start();
      camera_ = camera_for(replay_.scene, options_.camera);
      user_moved_blade_ = false;
      status_ = "loaded " + path;
    } catch (const std::exception& e) {
      status_ = e.what();
    }
  }

  void finish(int width, int height) {
    if (!options_.screenshot.empty()) {
      // The last frame drawn, without the panel.
      RenderStyle style = style_;
      style.spacing = replay_.scene.model.body.spacing;
      style.blade_length = replay_.scalpel.blade.length;
      renderer_.draw(*frame_, camera_, style, width, height);
      save_png(options_.screenshot, width, height);
      std::printf("view: screenshot %s\n", options_.screenshot.string().c_str());
    }
    std::unique_ptr<LiveSimulation> sim = thread_->stop();
    const SimulationFrame& f = *frame_;
    const MeshAnalysis a = analyse_mesh(f.surface);
    std::printf(
        "view: %s ended at step %lld, t = %g: %d material, %d hybrid particles, %zu cut "
        "surfaces, organ surface %zu components (%d triangles)\n",
        replay_.scene.name.c_str(), static_cast<long long>(sim->state().step), sim->state().time,
        f.material, f.hybrid, f.cuts.size(), a.components.size(), a.triangles);
    if (!options_.record.empty()) {
      write_replay(options_.record, sim->recording());
      std::printf("view: replay %s\n", options_.record.string().c_str());
    }
  }

  Replay replay_;
  bool is_replay_;
  ViewOptions options_;
  GlContext& context_;
  Renderer renderer_;
  RenderStyle style_;
  OrbitCamera camera_;
  std::unique_ptr<SimulationThread> thread_;
  std::shared_ptr<const SimulationFrame> frame_;
  SurfaceSettings surface_settings_;
  std::vector<ReplayEvent> playback_;  // the replay's events the thread has not played yet
  BladePose pose_;
  bool user_moved_blade_ = false;
  bool paused_ = false;
  bool movie_ = false;
  bool screenshot_requested_ = false;
  int movie_frames_ = 0, screenshots_ = 0;
  double last_x_ = 0, last_y_ = 0;
  double fps_ = 0, fps_start_ = 0;
  int frames_since_ = 0;
  float youngs_ = 0, poisson_ = 0, relaxation_ = 0, density_ = 0, dt_ = 0;
  float gravity_[3] = {0, 0, 0};
  int method_ = 0;
  int surface_mode_ = 0, surface_every_ = 5;
  char scene_path_[512] = "";
  std::string status_;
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
