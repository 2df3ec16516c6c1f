#include "daemon/catalog/dataset_files.h"

#include <system_error>

namespace flarerig {

Result<std::vector<std::string>> capture_files_on_disk(const std::filesystem::path& root) {
  namespace fs = std::filesystem;
  std::vector<std::string> out;
  std::error_code ec;
  auto scan = [&](const fs::path& dir, bool frames_only) -> Status {
    if (std::error_code none; !fs::is_directory(dir, none)) return {};
    for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
      if (!it->is_regular_file(ec)) continue;
      if (frames_only && it->path().parent_path().filename() != "frames") continue;
      out.push_back(fs::relative(it->path(), root, ec).generic_string());
    }
    if (ec) return fail(ErrorCode::Io, "cannot scan " + dir.string() + ": " + ec.message());
    return {};
  };
  if (auto s = scan(root / "sessions", false); !s) return std::unexpected(s.error());
  if (auto s = scan(root / "calibrations", true); !s) return std::unexpected(s.error());
  return out;
}

}  // namespace flarerig
