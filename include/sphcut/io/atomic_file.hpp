#pragma once
// Output files are written completely or not at all: to a temporary file beside the
// target, flushed, then renamed over it (rename is atomic on POSIX file systems).
#include <filesystem>
#include <string_view>

namespace sphcut {

// Throws std::runtime_error naming the path if the file cannot be written.
void write_file_atomically(const std::filesystem::path& path, std::string_view contents);

}  // namespace sphcut
