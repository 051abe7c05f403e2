// `sphcut render`: frames drawn offscreen, with no display (EGL surfaceless) and under Xvfb
// (a hidden GLFW window), in each body style; bad input is refused naming the field.
#include <gtest/gtest.h>

#include "viewer_test_support.hpp"

namespace sphcut::test {
namespace {

TEST(Render, WritesFramesOffscreenWithoutADisplay) {
  const fs::path dir = fs::temp_directory_path() / "sphcut_render_nodisplay";
  fs::remove_all(dir);
  const fs::path replay = short_replay(dir);
  const fs::path out = dir / "frames";
  const Command c =
      run_command("env -u DISPLAY -u WAYLAND_DISPLAY " + cli() + " render " + replay.string() +
                  " --every 100 --width 400 --height 300 --out " + out.string());
  ASSERT_EQ(c.status, 0) << c.output;
  EXPECT_NE(c.output.find("render: 3 frames of 400x300"), std::string::npos) << c.output;
  EXPECT_NE(c.output.find("surface 2 components"), std::string::npos) << c.output;
  EXPECT_EQ(read_file(out / "frames.csv").substr(0, 22), "frame,step,time,file\n0");
  EXPECT_NE(read_file(out / "frames.csv").find("2,200,2"), std::string::npos);
  for (const char* name : {"frame_00000.png", "frame_00001.png", "frame_00002.png"}) {
    const Image image = read_png(out / name);
    ASSERT_EQ(image.width, 400) << name;
    // As in the viewer's test: the organ fills about a sixth of the frame (0.18 measured).
    EXPECT_GT(organ_fraction(image), 0.08) << name;
    EXPECT_LT(organ_fraction(image), 0.5) << name;
  }
}

TEST(Render, UnderXvfbAndWithSplatsAndParticles) {
  const fs::path dir = fs::temp_directory_path() / "sphcut_render_styles";
  fs::remove_all(dir);
  const fs::path replay = short_replay(dir, 20);
  double surface = 0;
  for (const char* style :
       {"--body surface", "--body splats", "--body none --particles --colour kind"}) {
    const fs::path out = dir / "out";
    fs::remove_all(out);
    const Command c = run_command(cli() + " render " + replay.string() + " " + style +
                                  " --width 320 --height 240 --out " + out.string());
    ASSERT_EQ(c.status, 0) << style << "\n" << c.output;
    const Image image = read_png(out / "frame_00001.png");
    ASSERT_EQ(image.height, 240) << style;
    const double organ = organ_fraction(image);
    std::printf("%s: organ covers %.3f of the frame\n", style, organ);
    if (std::string(style) == "--body surface") surface = organ;
    // Measured with Mesa llvmpipe: surface 0.146, splats (surface particles, discs of
    // radius 0.75 dx along their normals) 0.149, spheres (radius 0.3 dx, material ones red
    // by kind; the layers behind fill the gaps) 0.121; the solid blade hides some of it.
    EXPECT_GT(organ, 0.03) << style;
    EXPECT_LT(organ, 0.5) << style;
    if (std::string(style) == "--body splats") {
      EXPECT_NEAR(organ, surface, 0.5 * surface) << style;
    }
  }
}

TEST(Render, Mp4WritesTheFramesAsAMovie) {
  if (run_command("command -v ffmpeg && command -v ffprobe").status != 0)
    GTEST_SKIP() << "ffmpeg is not installed (scripts/setup.sh installs it)";
  const fs::path dir = fs::temp_directory_path() / "sphcut_render_mp4";
  fs::remove_all(dir);
  const fs::path replay = short_replay(dir, 20);
  const fs::path out = dir / "frames";
  // 161 x 121: odd sizes, which H.264 with yuv420p refuses unless padded to even ones.
  const Command c =
      run_command("env -u DISPLAY -u WAYLAND_DISPLAY " + cli() + " render " + replay.string() +
                  " --every 5 --width 161 --height 121 --mp4" + " --out " + out.string());
  ASSERT_EQ(c.status, 0) << c.output;
  EXPECT_NE(c.output.find("render: " + (out / "frames.mp4").string()), std::string::npos)
      << c.output;
  // Steps 0, 5, 10, 15, 20: five frames, padded to 162 x 122.
  const Command probe = run_command(
      "ffprobe -v error -count_frames -select_streams v:0 -show_entries "
      "stream=codec_name,width,height,nb_read_frames -of csv=p=0 " +
      (out / "frames.mp4").string());
  ASSERT_EQ(probe.status, 0) << probe.output;
  EXPECT_EQ(probe.output, "h264,162,122,5\n") << probe.output;
}

TEST(Render, Mp4WithoutFfmpegSaysSoAndKeepsTheFrames) {
  const fs::path dir = fs::temp_directory_path() / "sphcut_render_mp4_none";
  fs::remove_all(dir);
  const fs::path replay = short_replay(dir, 10);
  const fs::path out = dir / "frames";
  // A PATH without ffmpeg (the CLI itself is named by its full path).
  const Command c =
      run_command("env -u DISPLAY -u WAYLAND_DISPLAY PATH=/nonexistent " + cli() + " render " +
                  replay.string() + " --width 80 --height 60 --mp4 --out " + out.string());
  ASSERT_EQ(c.status, 0) << c.output;
  EXPECT_NE(c.output.find("render: no ffmpeg on the PATH, so no frames.mp4"), std::string::npos)
      << c.output;
  EXPECT_FALSE(fs::exists(out / "frames.mp4"));
  EXPECT_TRUE(fs::exists(out / "frame_00001.png"));
}

TEST(Render, RefusesABadReplayNamingTheField) {
  const fs::path dir = fs::temp_directory_path() / "sphcut_render_bad";
  fs::create_directories(dir);
  const fs::path bad = dir / "bad.replay.json";
  {
    std::ofstream out(bad);
    out << R"({"format": "sphcut-replay", "version": 1, "scene": {}, "steps": 10,
              "events": [{"step": 11, "finish": true}]})";
  }
  const std::string out = " --out " + (dir / "o").string();
  for (const std::string& command : {" render " + bad.string() + out, " view " + bad.string(),
                                     " run --replay " + bad.string() + out}) {
    const Command c = run_command(cli() + command);
    EXPECT_EQ(c.status, 2) << command << c.output;
    EXPECT_NE(c.output.find("replay " + bad.string() +
                            ": events[0].step = 11: must lie in [0, steps = 10]"),
              std::string::npos)
        << command << c.output;
  }
}

}  // namespace
}  // namespace sphcut::test
