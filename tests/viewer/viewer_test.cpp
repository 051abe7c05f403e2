// `sphcut view` as a user runs it, under Xvfb: it plays a replay to its end, saves a
// screenshot and exits by itself; what it records replays headless bit for bit; with no
// display or no OpenGL 3.3 it says so and exits non-zero.
#include <gtest/gtest.h>

#include "viewer_test_support.hpp"

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wconversion"
#pragma GCC diagnostic ignored "-Wsign-conversion"
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wunused-function"
#define STB_IMAGE_IMPLEMENTATION
#define STBI_ONLY_PNG
#include <stb/stb_image.h>
#pragma GCC diagnostic pop

namespace sphcut::test {

Image read_png(const fs::path& file) {
  Image image;
  int channels = 0;
  unsigned char* data = stbi_load(file.string().c_str(), &image.width, &image.height, &channels, 3);
  if (!data) return image;
  image.rgb.assign(data, data + static_cast<std::size_t>(image.width) * image.height * 3);
  stbi_image_free(data);
  return image;
}

namespace {

TEST(Viewer, PlaysAReplayToItsEndAndItsScreenshotShowsTheOrganCutInTwo) {
  const fs::path dir = fs::temp_directory_path() / "sphcut_viewer_end";
  fs::remove_all(dir);
  const fs::path replay = short_replay(dir);
  const fs::path shot = dir / "end.png";
  const Command c = run_command(cli() + " view " + replay.string() +
                                " --exit-at-end --speed 0 --width 640 --height 480 --screenshot " +
                                shot.string());
  ASSERT_EQ(c.status, 0) << c.output;
  EXPECT_NE(c.output.find("ended at step 200"), std::string::npos) << c.output;
  // A full cut: the organ surface is two closed pieces.
  EXPECT_NE(c.output.find("organ surface 2 components"), std::string::npos) << c.output;
  const Image image = read_png(shot);
  ASSERT_EQ(image.width, 640);
  ASSERT_EQ(image.height, 480);
  // The camera frames the body's bounding sphere with some margin: the two pieces fill
  // about a sixth of the image (0.152 measured with Mesa llvmpipe); the range admits other
  // lighting and rasterisers but not an empty image or one the organ covers.
  const double organ = organ_fraction(image);
  std::printf("organ covers %.3f of the screenshot\n", organ);
  EXPECT_GT(organ, 0.08);
  EXPECT_LT(organ, 0.5);
}

TEST(Viewer, ItsRecordingRunsHeadlessBitIdentically) {
  const fs::path dir = fs::temp_directory_path() / "sphcut_viewer_recording";
  fs::remove_all(dir);
  const fs::path replay = short_replay(dir, 150);
  const fs::path recorded = dir / "recorded.replay.json";
  const Command v = run_command(cli() + " view " + replay.string() +
                                " --exit-at-end --speed 0 --width 320 --height 240 --record " +
                                recorded.string());
  ASSERT_EQ(v.status, 0) << v.output;
  // The viewer applied the replay's events from its simulation thread; its recording is
  // what it did. Both, run headless, give the same particles, bit for bit.
  const Command a = run_command(cli() + " run --replay " + replay.string() + " --out " +
                                (dir / "original").string());
  const Command b = run_command(cli() + " run --replay " + recorded.string() + " --out " +
                                (dir / "recorded").string());
  ASSERT_EQ(a.status, 0) << a.output;
  ASSERT_EQ(b.status, 0) << b.output;
  const std::string last = "particles_000150.vtu";
  const std::string original = read_file(dir / "original" / last);
  ASSERT_FALSE(original.empty());
  EXPECT_EQ(original, read_file(dir / "recorded" / last));
  EXPECT_EQ(read_file(dir / "original" / "probes.csv"), read_file(dir / "recorded" / "probes.csv"));
}

TEST(Viewer, MouseDragsTheBladeThroughTheBody) {
  if (run_command("command -v xdotool").status != 0) GTEST_SKIP() << "xdotool is not installed";
  const fs::path dir = fs::temp_directory_path() / "sphcut_viewer_drag";
  fs::remove_all(dir);
  fs::create_directories(dir);
  // The uncut thesis cube: the blade is the user's.
  const std::string scene = std::string(SPHCUT_SOURCE_DIR) + "/scenes/thesis_prestretch.json";
  const Command c =
      run_command("timeout 120 " + std::string(SPHCUT_SOURCE_DIR) + "/tests/viewer/drag_blade.sh " +
                  cli() + " " + scene + " " + dir.string());
  ASSERT_EQ(c.status, 0) << c.output;
  const Replay r = load_replay(dir / "drag.replay.json");
  // One pose per drawn frame while the mouse moved (some 50 at 60 fps); a few at least,
  // whatever the frame rate under load.
  std::size_t poses = 0;
  for (const ReplayEvent& e : r.events) poses += e.kind == ReplayEventKind::Pose;
  EXPECT_GE(poses, 5u) << c.output;
  // The blade went into the body and cut it: some particles became hybrids.
  EXPECT_EQ(c.output.find(" 0 hybrid particles"), std::string::npos) << c.output;
  EXPECT_EQ(c.output.find(" 0 cut surfaces"), std::string::npos) << c.output;
  // The key reached the viewer (a callback, so that a tap between two frames counts).
  EXPECT_NE(c.output.find("drag_blade: Esc closed the viewer"), std::string::npos) << c.output;
}

TEST(Viewer, KeysStepScreenshotRecordAndQuit) {
  if (run_command("command -v xdotool").status != 0) GTEST_SKIP() << "xdotool is not installed";
  const fs::path dir = fs::temp_directory_path() / "sphcut_viewer_keys";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string scene = std::string(SPHCUT_SOURCE_DIR) + "/scenes/thesis_prestretch.json";
  const Command c =
      run_command("timeout 120 " + std::string(SPHCUT_SOURCE_DIR) + "/tests/viewer/press_keys.sh " +
                  cli() + " " + scene + " " + dir.string());
  ASSERT_EQ(c.status, 0) << c.output;
  EXPECT_NE(c.output.find("press_keys: Esc closed the viewer"), std::string::npos) << c.output;
  // P: a screenshot of the window's size in the working directory.
  const Image shot = read_png(dir / "screenshot_000.png");
  EXPECT_EQ(shot.width, 640) << c.output;
  EXPECT_GT(organ_fraction(shot), 0.03) << c.output;
  // M, M: at least one movie frame between the two presses.
  EXPECT_TRUE(fs::exists(dir / "movie" / "frame_00000.png")) << c.output;
  // F2 saved the replay while paused: the three steps of N N N and the poses of W (held,
  // then tapped), a pose a frame.
  const Replay f2 = load_replay(dir / "f2.replay.json");
  EXPECT_EQ(f2.steps, 3) << c.output;
  std::size_t poses = 0;
  for (const ReplayEvent& e : f2.events) poses += e.kind == ReplayEventKind::Pose;
  EXPECT_GE(poses, 1u) << c.output;
  // Space ran it on; at exit the whole session was saved.
  EXPECT_NE(c.output.find("view: replay"), std::string::npos) << c.output;
  const Replay r = load_replay(dir / "keys.replay.json");
  EXPECT_GT(r.steps, 3) << c.output;
  EXPECT_EQ(r.events.size(), f2.events.size()) << c.output;
}

TEST(Viewer, WithoutADisplayItExitsWithAMessage) {
  const Command c = run_command("env -u DISPLAY -u WAYLAND_DISPLAY " + cli() + " view");
  EXPECT_EQ(c.status, 5) << c.output;
  EXPECT_NE(c.output.find("sphcut view: no display: DISPLAY is not set"), std::string::npos)
      << c.output;
}

TEST(Viewer, WithoutOpenGL33ItExitsWithAMessage) {
  // Mesa told to offer OpenGL 3.0 at most: the 3.3 core context the viewer asks for fails.
  const Command c = run_command("env MESA_GL_VERSION_OVERRIDE=3.0 " + cli() + " view");
  EXPECT_EQ(c.status, 5) << c.output;
  EXPECT_NE(c.output.find("sphcut view: cannot create an OpenGL 3.3 core context"),
            std::string::npos)
      << c.output;
}

}  // namespace
}  // namespace sphcut::test
