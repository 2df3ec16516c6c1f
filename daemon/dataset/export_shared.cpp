#include "daemon/dataset/export_shared.h"

#include <map>
#include <set>

#include "daemon/catalog/pg/shared_queries.h"
#include "drivers/core/sha256.h"

namespace flarerig::shared {
namespace {

namespace fs = std::filesystem;

std::string rig_prefix(const nlohmann::json& row) { return "r" + row["rig_uid"].get<std::string>().substr(0, 8) + "_"; }

}  // namespace

Result<ExportReport> export_shared_pairs(SharedCatalog& shared, const SharedExportOptions& o) {
  auto table = query_shared_pairs(shared, o.export_options.filter, o.rig);
  if (!table) return std::unexpected(table.error());
  const nlohmann::json rows = table_to_json(*table);
  std::error_code ec;
  const fs::path files = o.files.empty() ? fs::path() : fs::weakly_canonical(fs::absolute(o.files, ec), ec);
  if (!files.empty() && !fs::is_directory(files))
    return fail(ErrorCode::NotFound,
                "--files " + o.files.string() + " is not a directory (it is the DEST of `catalog sync --files DEST`)");

  PairFileSource source;
  std::set<fs::path> roots;
  nlohmann::json rigs = nlohmann::json::object();
  for (const auto& row : rows) {
    const std::string uid = row["rig_uid"].get<std::string>();
    const fs::path root = files.empty() ? fs::path(row["rig_root"].get<std::string>()) : files / uid;
    roots.insert(root);
    rigs[uid] = {{"host", row["rig_host"]}, {"root", row["rig_root"]}, {"files_from", root.string()}};
  }
  source.roots.assign(roots.begin(), roots.end());
  // A GT serves many flare shots: each file is hashed once.
  auto verified = std::make_shared<std::map<fs::path, std::string>>();
  source.resolve = [files, verified](const nlohmann::json& row, const char* path_key) -> Result<fs::path> {
    const std::string uid = row["rig_uid"].get<std::string>(), rel = row[path_key].get<std::string>();
    const fs::path file = (files.empty() ? fs::path(row["rig_root"].get<std::string>()) : files / uid) / rel;
    const std::string want = row[std::string(path_key) == "gt_path" ? "gt_sha256" : "flare_sha256"].get<std::string>();
    const std::string where = "pair " + row["pair_id"].dump() + " of rig " + uid + " (" +
                              row["rig_host"].get<std::string>() + "): " + file.string();
    if (auto it = verified->find(file); it != verified->end()) {
      if (it->second == want) return file;
      return fail(ErrorCode::BadInput, where + " is catalogued with two hashes");
    }
    std::error_code e;
    if (!fs::is_regular_file(file, e))
      return fail(ErrorCode::NotFound,
                  where +
                      " does not exist here: mount the rig's root at the path it synced from, or copy the files "
                      "with `catalog sync --files DEST` and export with --files DEST");
    auto got = sha256_file(file);
    if (!got) return std::unexpected(got.error());
    if (*got != want)
      return fail(ErrorCode::BadInput,
                  where + " has SHA-256 " + *got + ", the catalogue says " + want +
                      ": the file changed after its sync (run `catalog verify --root` on the rig)");
    (*verified)[file] = want;
    return file;
  };
  source.name = [](const nlohmann::json& row) { return rig_prefix(row) + export_name(row); };
  source.manifest = {{"source_catalog", "postgresql"},
                     {"source_rigs", rigs},
                     {"source_files", files.empty() ? "rig roots" : files.string()}};
  return export_pair_rows(rows, source, o.export_options);
}

}  // namespace flarerig::shared
