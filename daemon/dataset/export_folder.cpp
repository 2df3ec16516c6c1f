// Export folder state and the two-step manifest: "complete": false while files change, true at the end.
#include "daemon/dataset/export_folder.h"

#include <fstream>

#include <fmt/format.h>

#include "daemon/dataset/export_paths.h"
#include "drivers/core/durable_file.h"

namespace flarerig {

namespace fs = std::filesystem;

Result<ExportFolder> inspect_export_folder(const fs::path& out) {
  ExportFolder f;
  std::error_code ec;
  if (!fs::exists(out, ec)) return f;
  if (!fs::is_directory(out, ec)) return fail(ErrorCode::BadInput, out.string() + " exists and is not a directory");
  for (const auto& e : fs::directory_iterator(out, ec)) {
    f.empty = false;
    if (f.unrelated.size() < 5) f.unrelated.push_back(e.path().filename().string() + (e.is_directory() ? "/" : ""));
  }
  if (ec) return fail(ErrorCode::Io, "cannot list " + out.string() + ": " + ec.message());
  const fs::path manifest_path = out / "manifest.json";
  if (!fs::exists(manifest_path, ec)) return f;
  std::ifstream in(manifest_path);
  const auto m = nlohmann::json::parse(in, nullptr, false);
  if (m.is_discarded() || !m.is_object() || !m.contains("flarerig_export")) return f;  // someone else's manifest.json
  f.previous_export = true;
  f.unrelated.clear();
  f.previous_complete = m.value("complete", true);  // exports before the two-step manifest wrote it only at the end
  f.previous_settings = m.contains("settings") ? m["settings"]
                                               : nlohmann::json{{"layout", m.value("layout", "flare7k")},
                                                                {"format", m.value("format", "png16")},
                                                                {"crop", m.value("crop", 0)},
                                                                {"stride", m.value("stride", 0)}};
  if (f.previous_settings.value("crop", 0) > 0 && !f.previous_settings.contains("crop_policy"))
    f.previous_settings["crop_policy"] = "drop";  // what --crop did before there was a policy
  for (const auto& e : m.value("entries", nlohmann::json::array()))
    for (const auto& file : e.value("files", nlohmann::json::array())) f.previous_files.insert(file.get<std::string>());
  for (const auto& file : m.value("files", nlohmann::json::array())) f.previous_files.insert(file.get<std::string>());
  for (const auto& file : m.value("previous_files", nlohmann::json::array()))
    f.previous_files.insert(file.get<std::string>());
  return f;
}

std::string describe_settings(const nlohmann::json& s) {
  std::string d = fmt::format("{} {}", s.value("layout", "?"), s.value("format", "?"));
  if (s.value("crop", 0) > 0)
    d += fmt::format(", crop {} ({}) stride {}", s.value("crop", 0), s.value("crop_policy", "?"), s.value("stride", 0));
  else
    d += ", no crop";
  return d;
}

Status write_manifest(const fs::path& out, const nlohmann::json& manifest) {
  const fs::path path = out / "manifest.json", tmp = temp_path_for(path);
  std::error_code ec;
  fs::remove(tmp, ec);
  {
    std::ofstream f(tmp);
    f << manifest.dump(2) << "\n";
    if (!f) return fail(ErrorCode::Io, "cannot write " + tmp.string());
  }
  fs::rename(tmp, path, ec);
  if (ec) return fail(ErrorCode::Io, "cannot write " + path.string() + ": " + ec.message());
  return {};
}

int remove_stale_files(const fs::path& out, const std::set<std::string>& previous,
                       const std::set<std::string>& current) {
  int removed = 0;
  std::error_code ec;
  const fs::path out_real = fs::weakly_canonical(fs::absolute(out, ec), ec);
  for (const auto& rel : previous) {
    const fs::path p(rel);
    if (current.contains(rel) || p.is_absolute() || rel.find("..") != std::string::npos || rel == "manifest.json")
      continue;
    // Never through a symlink out of the folder (OUT/gt pointing into a dataset would delete its files).
    if (!path_within(fs::weakly_canonical(fs::absolute((out / p).parent_path(), ec), ec), out_real)) continue;
    if (fs::is_regular_file(fs::symlink_status(out / p, ec)) && fs::remove(out / p, ec)) ++removed;
  }
  return removed;
}

}  // namespace flarerig
