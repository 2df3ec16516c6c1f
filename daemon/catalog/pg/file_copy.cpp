#include "daemon/catalog/pg/file_copy.h"

#include <fcntl.h>
#include <unistd.h>

#include "drivers/core/sha256.h"

namespace flarerig::shared {
namespace {

namespace fs = std::filesystem;

Status fsync_path(const fs::path& p) {
  const int fd = ::open(p.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return fail(ErrorCode::Io, "cannot open " + p.string() + " to fsync it");
  const int rc = ::fsync(fd);
  ::close(fd);
  if (rc != 0) return fail(ErrorCode::Io, "fsync " + p.string() + " failed");
  return {};
}

struct Row {
  std::string path, sha256;
  std::int64_t bytes = 0;
};

}  // namespace

Result<FileCopyReport> copy_files(Catalog& local, const std::string& rig_uid, const fs::path& dest,
                                  const std::function<void(std::int64_t, std::int64_t)>& progress) {
  std::vector<Row> rows;
  {
    auto st = local.db().prepare("SELECT path, sha256, bytes FROM capture ORDER BY id");
    if (!st) return std::unexpected(st.error());
    for (;;) {
      auto r = st->step();
      if (!r) return std::unexpected(r.error());
      if (!*r) break;
      rows.push_back({st->column_text(0), st->column_text(1), st->column_int(2)});
    }
  }
  std::error_code ec;
  if (fs::weakly_canonical(fs::absolute(dest), ec)
          .string()
          .starts_with(fs::weakly_canonical(fs::absolute(local.root())).string() + "/"))
    return fail(ErrorCode::BadInput, "--files must not be inside the dataset root");
  FileCopyReport out;
  const fs::path base = dest / rig_uid;
  for (size_t i = 0; i < rows.size(); ++i) {
    const auto& row = rows[i];
    const fs::path src = local.root() / row.path, dst = base / row.path;
    if (progress) progress(static_cast<std::int64_t>(i), static_cast<std::int64_t>(rows.size()));
    if (fs::exists(dst, ec) && fs::file_size(dst, ec) == static_cast<std::uintmax_t>(row.bytes)) {
      ++out.present;
      continue;
    }
    if (!fs::exists(src, ec)) {
      out.failed.push_back(row.path + ": missing under the dataset root");
      continue;
    }
    fs::create_directories(dst.parent_path(), ec);
    const fs::path part = dst.parent_path() / ("." + dst.filename().string() + ".part");
    if (ec || !fs::copy_file(src, part, fs::copy_options::overwrite_existing, ec) || ec) {
      out.failed.push_back(row.path + ": copy failed: " + ec.message());
      fs::remove(part, ec);
      continue;
    }
    if (auto s = fsync_path(part); !s) {
      out.failed.push_back(row.path + ": " + s.error().message);
      fs::remove(part, ec);
      continue;
    }
    auto hash = sha256_file(part);
    if (!hash || *hash != row.sha256) {
      out.failed.push_back(row.path + ": the copy's SHA-256 is " + (hash ? *hash : hash.error().message) +
                           ", the catalogue's " + row.sha256 +
                           " (the file under the dataset root was altered, or the copy was damaged); not placed");
      fs::remove(part, ec);
      continue;
    }
    fs::rename(part, dst, ec);
    if (ec) {
      out.failed.push_back(row.path + ": rename into place failed: " + ec.message());
      fs::remove(part, ec);
      continue;
    }
    (void)fsync_path(dst.parent_path());
    ++out.copied;
    out.bytes_copied += row.bytes;
  }
  if (progress) progress(static_cast<std::int64_t>(rows.size()), static_cast<std::int64_t>(rows.size()));
  return out;
}

}  // namespace flarerig::shared
