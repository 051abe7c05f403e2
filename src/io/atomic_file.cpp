#include "sphcut/io/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <stdexcept>
#include <string>
#include <system_error>
#include <utility>

namespace sphcut {
namespace {

// `code` is an errno value, captured by the caller before anything can overwrite errno.
[[noreturn]] void fail(const std::filesystem::path& path, const std::string& what, int code) {
  throw std::runtime_error("cannot write '" + path.string() + "': " + what + ": " +
                           std::system_category().message(code));
}

// Removes the temporary file unless the rename succeeded, so that no failure path
// (including exceptions from std::filesystem) leaves debris next to the output.
class TempFile {
 public:
  explicit TempFile(std::filesystem::path path) : path_(std::move(path)) {}
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
  ~TempFile() {
    if (fd_ >= 0) ::close(fd_);
    if (!committed_) ::unlink(path_.c_str());
  }
  const std::filesystem::path& path() const { return path_; }
  int& fd() { return fd_; }
  void commit() { committed_ = true; }

 private:
  std::filesystem::path path_;
  int fd_ = -1;
  bool committed_ = false;
};

// Unique within the process (counter) and across processes (pid); O_EXCL catches the rest.
std::filesystem::path temp_path_for(const std::filesystem::path& path) {
  static std::atomic<unsigned long long> counter{0};
  // Appended piecewise: `"." + string` trips a false -Wrestrict in GCC 12 (PR 105329).
  std::string name(".");
  name += path.filename().string();
  name += ".tmp.";
  name += std::to_string(static_cast<long long>(::getpid()));
  name += '.';
  name += std::to_string(counter.fetch_add(1));
  return path.parent_path() / name;
}

}  // namespace

void write_file_atomically(const std::filesystem::path& path, std::string_view contents) {
  if (path.empty() || !path.has_filename())
    throw std::runtime_error("cannot write '" + path.string() + "': not a file name");

  // The caller owns the output directory; say so plainly instead of a bare ENOENT.
  const std::filesystem::path directory =
      path.parent_path().empty() ? std::filesystem::path(".") : path.parent_path();
  std::error_code ec;
  if (!std::filesystem::is_directory(directory, ec))
    throw std::runtime_error("cannot write '" + path.string() + "': directory '" +
                             directory.string() + "' does not exist or is not a directory");

  TempFile temp(temp_path_for(path));
  // 0666 minus the umask: the result gets the permissions an ordinary new file would.
  temp.fd() = ::open(temp.path().c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
  if (temp.fd() < 0) {
    const int code = errno;
    temp.commit();  // nothing was created (O_EXCL): never unlink someone else's file
    fail(path, "cannot create temporary file '" + temp.path().string() + "'", code);
  }

  // write() may be partial or interrupted; loop until every byte is out.
  const char* data = contents.data();
  std::size_t left = contents.size();
  while (left > 0) {
    const ssize_t written = ::write(temp.fd(), data, left);
    if (written < 0) {
      const int code = errno;
      if (code == EINTR) continue;
      fail(path, "write failed", code);
    }
    data += written;
    left -= static_cast<std::size_t>(written);
  }

  // Data must be on disk before the rename publishes it, or a crash could leave an
  // empty or truncated file under the final name.
  if (::fsync(temp.fd()) != 0) {
    const int code = errno;
    fail(path, "fsync failed", code);
  }
  const int fd = temp.fd();
  temp.fd() = -1;  // close exactly once, even if it fails
  if (::close(fd) != 0) {
    const int code = errno;
    fail(path, "close failed", code);
  }

  std::filesystem::rename(temp.path(), path, ec);
  if (ec)
    throw std::runtime_error("cannot write '" + path.string() + "': rename of '" +
                             temp.path().string() + "' failed: " + ec.message());
  temp.commit();

  // Best effort: persist the directory entry too. A failure here cannot undo the
  // rename, and the file is complete either way, so it is not reported.
  const int dir_fd = ::open(directory.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir_fd >= 0) {
    ::fsync(dir_fd);
    ::close(dir_fd);
  }
}

}  // namespace sphcut
