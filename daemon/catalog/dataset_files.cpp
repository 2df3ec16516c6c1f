#include "daemon/catalog/dataset_files.h"

#include <system_error>

namespace flarerig {

namespace {

Status scan(const std::filesystem::path& root, const std::filesystem::path& dir, bool frames_only,
            std::vector<std::string>& out) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (std::error_code none; !fs::is_directory(dir, none)) return {};
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator();
       it.increment(ec)) {
    if (!it->is_regular_file(ec)) continue;
    if (frames_only && it->path().parent_path().filename() != "frames") continue;
    out.push_back(fs::relative(it->path(), root, ec).generic_string());
  }
  if (ec) return fail(ErrorCode::Io, "cannot scan " + dir.string() + ": " + ec.message());
  return {};
}

}  // namespace

Result<std::vector<std::string>> capture_files_on_disk(const std::filesystem::path& root) {
  std::vector<std::string> out;
  if (auto s = scan(root, root / "sessions", false, out); !s) return std::unexpected(s.error());
  if (auto s = scan(root, root / "calibrations", true, out); !s) return std::unexpected(s.error());
  return out;
}

Result<std::vector<std::string>> fused_files_on_disk(const std::filesystem::path& root) {
  std::vector<std::string> out;
  if (auto s = scan(root, root / "fused", false, out); !s) return std::unexpected(s.error());
  return out;
}

}  // namespace flarerig
