#pragma once
// PNG files of RGB pixels (stb_image_write), written atomically.
#include <cstdint>
#include <filesystem>
#include <vector>

namespace sphcut::viewer {

// rgb: width * height * 3 bytes, top row first. Throws std::runtime_error naming the file.
void write_png(const std::filesystem::path& file, int width, int height,
               const std::vector<std::uint8_t>& rgb);

}  // namespace sphcut::viewer
