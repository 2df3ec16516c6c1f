// The DESIGN.md order for every shot; a crash between any two steps loses nothing that is committed.
#include "daemon/capture/shot_recorder.h"

#include <system_error>

#include "drivers/core/crash_point.h"
#include "drivers/core/durable_file.h"
#include "drivers/core/image_size.h"
#include "drivers/core/sha256.h"

namespace flarerig {

Result<DurableShot> take_durable_shot(Camera& camera, const std::filesystem::path& root,
                                      const std::string& relative_stem) {
  // The extension is the camera's after the capture: a tethered body tells what it writes (TIF, NEF,
  // JPG) only with the first file.
  const std::filesystem::path planned = root / (relative_stem + camera.file_extension());
  std::error_code ec;
  std::filesystem::create_directories(planned.parent_path(), ec);
  if (ec) return fail(ErrorCode::Io, "cannot create " + planned.parent_path().string() + ": " + ec.message());
  if (std::filesystem::exists(planned, ec)) return fail(ErrorCode::Io, "refusing to overwrite " + planned.string());
  const std::filesystem::path temp = temp_path_for(planned);
  std::filesystem::remove(temp, ec);  // a leftover from a crash before rename: never catalogued
  auto frame = camera.capture(temp);
  if (!frame) {
    std::filesystem::remove(temp, ec);  // a download cut short (disk full, link lost) leaves nothing behind
    return std::unexpected(frame.error());
  }
  const std::string relative = relative_stem + camera.file_extension();
  const std::filesystem::path final_path = root / relative;
  if (final_path != planned && std::filesystem::exists(final_path, ec)) {
    std::filesystem::remove(temp, ec);
    return fail(ErrorCode::Io, "refusing to overwrite " + final_path.string());
  }
  crash_point("shot-downloaded");
  if (auto s = make_durable(temp, final_path); !s) {
    std::filesystem::remove(temp, ec);
    return std::unexpected(s.error());
  }
  crash_point("shot-linked");
  frame->path = final_path;
  auto hash = sha256_file(final_path);
  if (!hash) return std::unexpected(hash.error());
  crash_point("shot-hashed");
  DurableShot shot;
  shot.frame = std::move(*frame);
  shot.relative_path = relative;
  shot.sha256 = *hash;
  shot.bytes = static_cast<std::int64_t>(std::filesystem::file_size(final_path, ec));
  return shot;
}

std::vector<LightSourceRow> to_rows(const std::vector<LightSource>& sources) {
  std::vector<LightSourceRow> rows;
  for (const auto& s : sources) rows.push_back({s.x_px, s.y_px, s.area_px, s.peak, s.saturated});
  return rows;
}

Result<RowId> insert_shot_rows(Catalog& catalog, const DurableShot& shot, CaptureRow row,
                               const std::vector<LightSource>& sources) {
  row.path = shot.relative_path;
  row.sha256 = shot.sha256;
  row.bytes = shot.bytes;
  if (shot.frame.linear.empty()) {  // handed over undecoded (pipelined): the size from the file's header
    auto size = image_size_of(shot.frame.path);
    if (!size) return std::unexpected(size.error());
    row.width = size->width;
    row.height = size->height;
  } else {
    row.width = shot.frame.linear.cols;
    row.height = shot.frame.linear.rows;
  }
  row.exposure = shot.frame.metadata.exposure;
  row.camera_serial = shot.frame.metadata.camera_serial;
  if (row.captured_at.empty()) row.captured_at = utc_now_iso8601();
  auto id = catalog.insert_capture(row);
  if (!id) return std::unexpected(id.error());
  if (auto s = catalog.insert_light_sources(*id, to_rows(sources)); !s) return std::unexpected(s.error());
  return *id;
}

Result<RowId> commit_shot(Catalog& catalog, const DurableShot& shot, CaptureRow row,
                          const std::vector<LightSource>& sources, const std::function<Status(RowId)>& more) {
  auto tx = Transaction::begin(catalog.db());
  if (!tx) return std::unexpected(tx.error());
  auto id = insert_shot_rows(catalog, shot, std::move(row), sources);
  if (!id) return std::unexpected(id.error());
  if (more) {
    if (auto s = more(*id); !s) return std::unexpected(s.error());
  }
  crash_point("shot-in-transaction");
  if (auto s = tx->commit(); !s) return std::unexpected(s.error());
  crash_point("shot-committed");
  return *id;
}

}  // namespace flarerig
