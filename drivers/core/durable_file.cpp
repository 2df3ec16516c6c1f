// fsync / rename / directory fsync, in the order DESIGN.md requires for every shot.
#include "drivers/core/durable_file.h"

#include <fcntl.h>
#include <stdio.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace flarerig {

std::filesystem::path temp_path_for(const std::filesystem::path& final_path) {
  return final_path.parent_path() / ("." + final_path.filename().string() + ".part");
}

Status fsync_path(const std::filesystem::path& path) {
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return fail(ErrorCode::Io, "open " + path.string() + ": " + std::strerror(errno));
  int rc = ::fsync(fd);
  int e = errno;
  ::close(fd);
  if (rc != 0) return fail(ErrorCode::Io, "fsync " + path.string() + ": " + std::strerror(e));
  return {};
}

Status make_durable(const std::filesystem::path& temp, const std::filesystem::path& final_path) {
  if (auto s = fsync_path(temp); !s) return s;
  // renameat2(RENAME_NOREPLACE) would be ideal; link+unlink gives the same no-overwrite guarantee portably.
  if (::link(temp.c_str(), final_path.c_str()) != 0) {
    if (errno == EEXIST) return fail(ErrorCode::Io, "refusing to overwrite existing " + final_path.string());
    if (::rename(temp.c_str(), final_path.c_str()) != 0)
      return fail(ErrorCode::Io, "rename to " + final_path.string() + ": " + std::strerror(errno));
  } else {
    ::unlink(temp.c_str());
  }
  return fsync_path(final_path.parent_path().empty() ? "." : final_path.parent_path());
}

}  // namespace flarerig
