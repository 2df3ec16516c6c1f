#include "daemon/dataset/export_paths.h"

#include <fmt/format.h>

namespace flarerig {

namespace fs = std::filesystem;

bool path_within(const fs::path& p, const fs::path& dir) {
  const std::string s = p.string(), d = dir.string();
  return s == d || s.rfind(d.back() == '/' ? d : d + "/", 0) == 0;
}

Status check_export_target(const fs::path& dst, const fs::path& out, const fs::path& root) {
  std::error_code ec;
  const fs::path folder = fs::weakly_canonical(fs::absolute(dst.parent_path(), ec), ec);
  if (ec) return fail(ErrorCode::Io, "cannot resolve " + dst.parent_path().string() + ": " + ec.message());
  if (path_within(folder, root))
    return fail(
        ErrorCode::BadInput,
        fmt::format("{} leads into the dataset root ({}) through a symlink: an export never writes into the dataset; "
                    "remove the link (or export into a new folder)",
                    dst.parent_path().string(), folder.string()));
  if (!path_within(folder, out))
    return fail(ErrorCode::BadInput,
                fmt::format("{} leads outside the export folder {} (to {}) through a symlink: refusing to write there; "
                            "remove the link",
                            dst.parent_path().string(), out.string(), folder.string()));
  return {};
}

}  // namespace flarerig
