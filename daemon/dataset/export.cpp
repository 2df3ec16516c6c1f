#include "daemon/dataset/export.h"

#include <algorithm>
#include <fstream>
#include <map>
#include <set>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>

#include "daemon/dataset/export_folder.h"
#include "daemon/dataset/export_paths.h"
#include "daemon/dataset/export_tiles.h"
#include "daemon/dataset/flare7k_masks.h"
#include "daemon/dataset/flare7k_metrics.h"
#include "drivers/core/durable_file.h"
#include "drivers/core/image_io.h"

namespace flarerig {
namespace {

namespace fs = std::filesystem;

std::string sanitise(const std::string& s) {
  std::string out;
  for (char c : s) out += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_') ? c : '_';
  return out.empty() ? "_" : out;
}

// The same bytes are already there (a hard link to the source, or this export's earlier output).
bool same_inode(const fs::path& a, const fs::path& b) {
  std::error_code ec;
  return fs::exists(a, ec) && fs::exists(b, ec) && fs::equivalent(a, b, ec);
}

Status place(const fs::path& src, const fs::path& dst, bool copy, ExportReport& r) {
  std::error_code ec;
  fs::create_directories(dst.parent_path(), ec);
  if (same_inode(src, dst)) {
    ++r.files_unchanged;
    return {};
  }
  const fs::path tmp = temp_path_for(dst);
  fs::remove(tmp, ec);
  bool linked = false;
  if (!copy) linked = (fs::create_hard_link(src, tmp, ec), !ec);
  if (!linked) {
    ec.clear();
    fs::copy_file(src, tmp, fs::copy_options::overwrite_existing, ec);
    if (ec) return fail(ErrorCode::Io, "copy " + src.string() + " -> " + tmp.string() + ": " + ec.message());
  }
  fs::rename(tmp, dst, ec);
  if (ec) return fail(ErrorCode::Io, "rename into " + dst.string() + ": " + ec.message());
  linked ? ++r.files_linked : ++r.files_written;
  return {};
}

Status write_image(const cv::Mat& linear, const fs::path& dst, const std::string& format) {
  std::error_code ec;
  fs::create_directories(dst.parent_path(), ec);
  // Always a new file renamed over dst: dst (or a leftover temporary) may be a hard link into the dataset,
  // and writing through it would change the dataset's own, hashed bytes.
  const fs::path tmp = temp_path_for(dst);
  fs::remove(tmp, ec);
  Status s;
  if (format == "png16") {
    s = write_png16(tmp, linear);
  } else if (format == "png16-srgb") {
    s = write_png16(tmp, flare7k::encode_srgb_float(linear));
  } else if (format == "png8" || format == "mask") {  // a mask is already 8-bit: written as it is
    s = write_png8_srgb(tmp, linear);
  } else {
    cv::Mat u16;
    linear.convertTo(u16, CV_16U, 65535.0);
    std::vector<uchar> bytes;
    if (!cv::imencode(".tiff", u16, bytes)) return fail(ErrorCode::Io, "cannot encode TIFF for " + dst.string());
    std::ofstream f(tmp, std::ios::binary);
    f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    if (!f) return fail(ErrorCode::Io, "cannot write " + tmp.string());
  }
  if (!s) return s;
  fs::rename(tmp, dst, ec);
  if (ec) return fail(ErrorCode::Io, "rename into " + dst.string() + ": " + ec.message());
  return {};
}

}  // namespace

std::string export_name(const nlohmann::json& p) {
  return sanitise(fmt::format("s{:04d}_sc{:02d}_d{:02d}_{}_{:06d}", p.value("session_id", 0), p.value("scene", 0),
                              p.value("degradation_index", 0), p.value("degradation", std::string("x")),
                              p.value("flare_capture_id", 0)));
}

Result<ExportReport> export_pairs(Catalog& catalog, const ExportOptions& o) {
  std::error_code ec;
  // Absolute first: weakly_canonical leaves a relative path that does not exist yet relative.
  const fs::path root = fs::weakly_canonical(fs::absolute(catalog.root(), ec), ec);
  PairFileSource source;
  source.roots = {root};
  source.resolve = [root](const nlohmann::json& row, const char* path_key) -> Result<fs::path> {
    return root / row[path_key].get<std::string>();
  };
  source.name = [](const nlohmann::json& row) { return export_name(row); };
  source.manifest = {{"source_root", root.string()}};
  auto pairs = query_pairs(catalog, o.filter);
  if (!pairs) return std::unexpected(pairs.error());
  return export_pair_rows(table_to_json(*pairs), source, o);
}

Result<ExportReport> export_pair_rows(const nlohmann::json& rows, const PairFileSource& source,
                                      const ExportOptions& o) {
  if (o.layout != "flare7k" && o.layout != "pairs-csv")
    return fail(ErrorCode::BadInput, "layout is flare7k or pairs-csv, not '" + o.layout + "'");
  if (o.format != "png16" && o.format != "png8" && o.format != "png16-srgb" && o.format != "tiff")
    return fail(ErrorCode::BadInput, std::string("format is ") + kExportFormats + ", not '" + o.format + "'");
  if (o.crop < 0 || o.stride < 0 || (o.crop > 0 && o.crop < 16))
    return fail(ErrorCode::BadInput, "--crop wants at least 16 px");
  if (o.crop > 0 && o.layout == "pairs-csv")
    return fail(ErrorCode::BadInput,
                "--crop cuts tiles in the flare7k layout; pairs-csv points at the dataset's whole files (drop --crop, "
                "or use --layout flare7k)");
  if (o.stride > 0 && o.crop == 0) return fail(ErrorCode::BadInput, "--stride needs --crop");
  if (o.crop > 0 && o.crop_policy != "cover" && o.crop_policy != "drop")
    return fail(ErrorCode::BadInput,
                "--crop-policy is " + std::string(kCropPolicies) + ", not '" + o.crop_policy + "'");
  std::error_code ec;
  const fs::path out = fs::weakly_canonical(fs::absolute(o.out, ec), ec);
  for (const auto& root : source.roots)
    if (out == root || out.string().rfind(root.string() + "/", 0) == 0)
      return fail(ErrorCode::BadInput, "the export must go outside the dataset root (" + root.string() + ")");
  // Every file the export writes stays inside `out` and outside every source root (export_paths.h).
  auto check_target = [&](const fs::path& dst) -> Status {
    for (const auto& root : source.roots)
      if (auto s = check_export_target(dst, out, root); !s) return s;
    return {};
  };
  auto folder = inspect_export_folder(out);
  if (!folder) return std::unexpected(folder.error());
  if (!folder->empty && !folder->previous_export && !o.force) {
    std::string listing;
    for (const auto& n : folder->unrelated) listing += (listing.empty() ? "" : ", ") + n;
    return fail(
        ErrorCode::BadInput,
        fmt::format(
            "{} is not empty ({}{}) and holds no flarerig export (no manifest.json of one): export into an empty "
            "or new folder, or add --force to merge into it",
            out.string(), listing, folder->unrelated.size() >= 5 ? ", ..." : ""));
  }
  // The files of an export must always be what its manifest says: other settings mean other bytes.
  nlohmann::json settings = {{"layout", o.layout}, {"format", o.format}, {"crop", o.crop}, {"stride", o.stride}};
  if (o.crop > 0) settings["crop_policy"] = o.crop_policy;
  const bool same_settings = folder->previous_export && folder->previous_settings == settings;
  if (folder->previous_export && folder->previous_complete && !same_settings && !o.force)
    return fail(
        ErrorCode::BadInput,
        fmt::format(
            "{} holds an export made as {}; this one is {}, so its files would change: add --force to re-encode "
            "them (files the new manifest does not list are removed), or export into a new folder",
            out.string(), describe_settings(folder->previous_settings), describe_settings(settings)));
  const bool reuse_files = same_settings && folder->previous_complete;
  fs::create_directories(out, ec);
  if (ec) return fail(ErrorCode::Io, "cannot create " + out.string() + ": " + ec.message());
  // Until the end, the manifest says the folder is being rewritten (an interrupted export is redone in full).
  if (auto s = write_manifest(out, {{"flarerig_export", 1},
                                    {"complete", false},
                                    {"settings", settings},
                                    {"previous_files", folder->previous_files}});
      !s)
    return std::unexpected(s.error());

  ExportReport r;
  const bool flare7k = o.layout == "flare7k";
  if (flare7k && (o.format == "png16" || o.format == "tiff"))
    r.warnings.push_back(
        "--format " + o.format +
        " writes linear light: Flare7K's loaders and evaluate.py expect sRGB-encoded 8-bit images "
        "(they would read these as a dark, mis-scaled image); use --format png8 (the default) for Flare7K's code");
  if (flare7k && o.format == "png16-srgb")
    r.warnings.push_back(
        "--format png16-srgb: Flare7K's loaders and evaluate.py do not read 16-bit files as they are (through PIL they "
        "keep the high byte of each value: truncated, up to 1 below png8); use --format png8 (the default) for "
        "Flare7K's code");
  std::set<std::string> current_files;
  nlohmann::json entries = nlohmann::json::array();
  const std::string ext = o.format == "tiff" ? ".tiff" : ".png";
  const bool convert = o.format != "png16" || o.crop > 0;
  std::string csv =
      "name,gt,flare,degradation,dx_px,dy_px,rotation_deg,confidence,shift_px,light_sources,iso,shutter_s,aperture_f,"
      "gt_sha256,flare_sha256\n";
  std::map<std::string, cv::Mat> gt_cache;  // one GT serves many flare shots
  auto load_gt = [&](const fs::path& src) -> Result<cv::Mat> {
    auto& gt = gt_cache[src.string()];
    if (gt.empty()) {
      auto g = load_linear_image(src);
      if (!g) return std::unexpected(g.error());
      gt = g->linear;
    }
    return gt;
  };
  // mask/<name>.png, always 8-bit PNG (Flare7K's colour code), beside input/ and gt/.
  auto put_mask = [&](const cv::Mat& colour, const std::string& tile_name, nlohmann::json& files) -> Status {
    const std::string rel = "mask/" + tile_name + ".png";
    const fs::path dst = out / rel;
    if (auto s = check_target(dst); !s) return s;
    files.push_back(rel);
    if (reuse_files && fs::exists(dst, ec)) {
      ++r.files_unchanged;
      return {};
    }
    if (auto s = write_image(colour, dst, "mask"); !s) return s;
    ++r.files_written;
    return {};
  };
  auto write_mask = [&](const fs::path& gt_src, const fs::path& fl_src, nlohmann::json& e) -> Status {
    auto gt = load_gt(gt_src);
    if (!gt) return std::unexpected(gt.error());
    auto fl = load_linear_image(fl_src);
    if (!fl) return std::unexpected(fl.error());
    return put_mask(flare7k::pair_mask_set(*gt, fl->linear).colour, e["name"].get<std::string>(), e["files"]);
  };
  for (const auto& p : rows) {
    const std::string name = source.name(p);
    auto gt_file = source.resolve(p, "gt_path");
    if (!gt_file) return std::unexpected(gt_file.error());
    auto fl_file = source.resolve(p, "flare_path");
    if (!fl_file) return std::unexpected(fl_file.error());
    const fs::path gt_src = *gt_file, fl_src = *fl_file;
    nlohmann::json e = {{"name", name},
                        {"pair_id", p["pair_id"]},
                        {"gt_capture_id", p["gt_capture_id"]},
                        {"flare_capture_id", p["flare_capture_id"]},
                        {"gt_sha256", p["gt_sha256"]},
                        {"flare_sha256", p["flare_sha256"]},
                        {"degradation", p["degradation"]},
                        {"degradation_note", p["degradation_note"]},
                        {"dx_px", p["dx_px"]},
                        {"dy_px", p["dy_px"]},
                        {"rotation_deg", p["rotation_deg"]},
                        {"confidence", p["confidence"]},
                        {"iso", p["iso"]},
                        {"shutter_s", p["shutter_s"]},
                        {"aperture_f", p["aperture_f"]}};
    if (o.layout == "pairs-csv") {
      auto q = [](const std::string& s) { return "\"" + s + "\""; };
      csv += fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", name, q(gt_src.string()), q(fl_src.string()),
                         p["degradation"].get<std::string>(), p["dx_px"].dump(), p["dy_px"].dump(),
                         p["rotation_deg"].dump(), p["confidence"].dump(), p["shift_px"].dump(),
                         p["light_sources"].dump(), p["iso"].dump(), p["shutter_s"].dump(), p["aperture_f"].dump(),
                         p["gt_sha256"].get<std::string>(), p["flare_sha256"].get<std::string>());
    } else if (!convert && gt_src.extension() == ".png" && fl_src.extension() == ".png") {
      if (auto s = check_target(out / "gt" / (name + ext)); !s) return std::unexpected(s.error());
      if (auto s = check_target(out / "input" / (name + ext)); !s) return std::unexpected(s.error());
      if (auto s = place(gt_src, out / "gt" / (name + ext), o.copy, r); !s) return std::unexpected(s.error());
      if (auto s = place(fl_src, out / "input" / (name + ext), o.copy, r); !s) return std::unexpected(s.error());
      e["files"] = {"gt/" + name + ext, "input/" + name + ext};
      if (flare7k)
        if (auto s = write_mask(gt_src, fl_src, e); !s) return std::unexpected(s.error());
    } else {
      auto gt_loaded = load_gt(gt_src);
      if (!gt_loaded) return std::unexpected(gt_loaded.error());
      const cv::Mat& gt = *gt_loaded;
      auto fl = load_linear_image(fl_src);
      if (!fl) return std::unexpected(fl.error());
      std::vector<cv::Rect> tiles{cv::Rect(0, 0, gt.cols, gt.rows)};
      if (o.crop > 0) {
        auto plan = plan_tiles(gt.size(), o.crop, o.stride, o.crop_policy);
        if (!plan) return std::unexpected(plan.error());
        tiles = plan->tiles;
        e["tiles"] = {{"columns", plan->columns},
                      {"rows", plan->rows},
                      {"overlap_x_px", plan->overlap_x_px},
                      {"overlap_y_px", plan->overlap_y_px},
                      {"dropped_right_px", plan->dropped_right_px},
                      {"dropped_bottom_px", plan->dropped_bottom_px}};
        const std::string d = describe_tile_plan(gt.size(), o.crop, *plan);
        if (std::find(r.crop_notes.begin(), r.crop_notes.end(), d) == r.crop_notes.end()) r.crop_notes.push_back(d);
      }
      nlohmann::json files = nlohmann::json::array();
      cv::Mat mask;
      if (flare7k) mask = flare7k::pair_mask_set(gt, fl->linear).colour;
      for (const auto& t : tiles) {
        const std::string tile_name = o.crop > 0 ? fmt::format("{}_y{:05d}_x{:05d}", name, t.y, t.x) : name;
        for (auto [dir, img] : {std::pair<const char*, const cv::Mat*>{"gt", &gt},
                                std::pair<const char*, const cv::Mat*>{"input", &fl->linear}}) {
          const fs::path dst = out / dir / (tile_name + ext);
          if (auto s = check_target(dst); !s) return std::unexpected(s.error());
          if (reuse_files && fs::exists(dst, ec)) {
            ++r.files_unchanged;
            files.push_back(std::string(dir) + "/" + tile_name + ext);
            continue;
          }
          if (auto s = write_image((*img)(t), dst, o.format); !s) return std::unexpected(s.error());
          ++r.files_written;
          files.push_back(std::string(dir) + "/" + tile_name + ext);
        }
        if (flare7k)
          if (auto s = put_mask(mask(t), tile_name, files); !s) return std::unexpected(s.error());
      }
      e["files"] = files;
      if (fl->was_raw)
        e["raw_develop"] = {
            {"library", "LibRaw"}, {"gamma", {1, 1}}, {"no_auto_bright", 1}, {"output_bps", 16}, {"use_camera_wb", 1}};
    }
    for (const auto& f : e.value("files", nlohmann::json::array())) current_files.insert(f.get<std::string>());
    entries.push_back(e);
    ++r.pairs;
  }
  if (o.layout == "pairs-csv") {
    const fs::path csv_path = out / "pairs.csv", tmp = temp_path_for(csv_path);
    fs::remove(tmp, ec);  // a leftover temporary may be a link: never written through
    std::ofstream(tmp) << csv;
    fs::rename(tmp, csv_path, ec);
    if (ec) return fail(ErrorCode::Io, "cannot write " + csv_path.string() + ": " + ec.message());
    ++r.files_written;
    current_files.insert("pairs.csv");
  }
  r.files_removed = remove_stale_files(out, folder->previous_files, current_files);
  nlohmann::json manifest = {
      {"flarerig_export", 1},
      {"complete", true},
      {"settings", settings},
      {"layout", o.layout},
      {"format", o.format},
      {"crop", o.crop},
      {"stride", o.stride},
      {"crop_policy", o.crop > 0 ? nlohmann::json(o.crop_policy) : nlohmann::json(nullptr)},
      {"crop_policy_means", o.crop > 0 ? nlohmann::json(kCropPolicies) : nlohmann::json(nullptr)},
      {"crop_tiles", r.crop_notes},
      {"verdict", o.filter.verdict},
      {"pairs", r.pairs},
      {"entries", entries}};
  manifest["format_means"] = kExportFormats;
  if (flare7k)
    manifest["mask"] = {
        {"folder", "mask/"},
        {"colours_rgb", {{"light_source", {0, 0, 255}}, {"glare", {255, 255, 0}}, {"streak", {255, 0, 0}}}},
        {"defined_in", "docs/dataset.md, \"The mask/ folder\""}};
  for (const auto& [k, v] : source.manifest.items()) manifest[k] = v;
  if (o.layout == "pairs-csv") manifest["files"] = {"pairs.csv"};
  r.manifest = out / "manifest.json";
  if (auto s = write_manifest(out, manifest); !s) return std::unexpected(s.error());
  return r;
}

}  // namespace flarerig
