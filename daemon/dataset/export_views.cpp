// images/ + cameras.txt (COLMAP) or transforms.json (nerfstudio) for one multi-view sequence.
#include "daemon/dataset/export_views.h"

#include <fstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "daemon/catalog/view_store.h"
#include "drivers/core/image_io.h"

namespace flarerig {
namespace fs = std::filesystem;

namespace {

// Sensor widths of the bodies flarerig knows by model (what a camera's metadata does not say).
double known_sensor_width_mm(const std::string& model) {
  if (model == "flarerig SimCam") return 36.0;  // the sim: a 35 mm lens on a 36 mm wide sensor
  return 0;
}

Status write_text(const fs::path& path, const std::string& text) {
  std::ofstream f(path, std::ios::trunc);
  f << text;
  f.close();
  if (!f) return fail(ErrorCode::Io, "cannot write " + path.string());
  return {};
}

// run_colmap.sh: COLMAP 3.8 on the CPU with the flags a slider sequence needs (tests/integration/colmap_test.sh
// runs this script). COLMAP's defaults fail on it ("No good initial image pair found"): the baseline is
// short (0.4 m for facades 6 m away), so the initial pair needs a smaller triangulation angle than the
// default 16 deg; the intrinsics are known, so they are given and kept fixed.
std::string colmap_script(const std::optional<double>& focal_px, double cx, double cy) {
  std::string camera = "--ImageReader.single_camera 1";
  std::string fixed;
  if (focal_px) {
    camera = fmt::format(
        "--ImageReader.camera_model SIMPLE_PINHOLE --ImageReader.camera_params {:.6f},{:.6f},{:.6f} \\\n  "
        "--ImageReader.single_camera 1",
        *focal_px, cx, cy);
    fixed =
        " \\\n  --Mapper.ba_refine_focal_length 0 --Mapper.ba_refine_principal_point 0 --Mapper.ba_refine_extra_params "
        "0";
  }
  return fmt::format(
      "#!/bin/sh\n"
      "# COLMAP 3.8 on the CPU for this flarerig export: sparse reconstruction of the views in images/.\n"
      "#   sh run_colmap.sh [WORK_DIR]     (default: reconstruction/ next to this script)\n"
      "# A slider sequence has a short baseline: the initial pair needs a triangulation angle of 2 deg, not\n"
      "# COLMAP's default 16 (which fails with \"No good initial image pair found\").{}\n"
      "set -eu\n"
      "here=$(cd \"$(dirname \"$0\")\" && pwd)\n"
      "work=${{1:-$here/reconstruction}}\n"
      "export QT_QPA_PLATFORM=${{QT_QPA_PLATFORM:-offscreen}}\n"
      "mkdir -p \"$work/sparse\" \"$work/text\"\n"
      "colmap feature_extractor --database_path \"$work/database.db\" --image_path \"$here/images\" \\\n  {} "
      "--SiftExtraction.use_gpu 0\n"
      "colmap exhaustive_matcher --database_path \"$work/database.db\" --SiftMatching.use_gpu 0\n"
      "colmap mapper --database_path \"$work/database.db\" --image_path \"$here/images\" --output_path "
      "\"$work/sparse\" \\\n"
      "  --Mapper.init_min_tri_angle 2{}\n"
      "colmap model_converter --input_path \"$work/sparse/0\" --output_path \"$work/text\" --output_type TXT\n"
      "echo \"registered $(grep -v '^#' \"$work/text/images.txt\" | awk 'NR % 2 == 1' | wc -l) of $(ls "
      "\"$here/images\" | wc -l) views: $work/text\"\n",
      focal_px ? " The intrinsics are cameras.txt's,\n# given and kept fixed."
               : "\n# The camera's focal length was not known: COLMAP estimates the intrinsics.",
      camera, fixed);
}

}  // namespace

Result<ViewExportReport> export_view_sequence(Catalog& catalog, const ViewExportOptions& o) {
  if (o.layout != "colmap" && o.layout != "nerfstudio")
    return fail(ErrorCode::BadInput, "view layouts: colmap or nerfstudio, not '" + o.layout + "'");
  RowId seq = o.sequence_id;
  if (seq == 0) {
    auto newest = catalog.db().query_int("SELECT coalesce(max(id), 0) FROM view_sequence");
    if (!newest) return std::unexpected(newest.error());
    if (*newest == 0)
      return fail(ErrorCode::NotFound,
                  "this dataset has no multi-view sequence (flarerig session start --kind multiview)");
    seq = *newest;
  }
  auto views = accepted_views(catalog, seq);
  if (!views) return std::unexpected(views.error());
  if (views->size() < 3)
    return fail(
        ErrorCode::BadInput,
        fmt::format("view sequence {} has {} accepted view(s): a reconstruction needs at least 3", seq, views->size()));
  std::error_code ec;
  if (fs::exists(o.out) && !fs::is_empty(o.out, ec) && !o.force)
    return fail(ErrorCode::BadInput,
                o.out.string() + " is not empty (--force writes into it, replacing images/ and the layout's files)");
  fs::create_directories(o.out / "images", ec);
  if (ec) return fail(ErrorCode::Io, "cannot create " + (o.out / "images").string() + ": " + ec.message());

  ViewExportReport report;
  report.sequence_id = seq;
  const auto& first = views->front();
  auto model = catalog.db().prepare(
      "SELECT coalesce(cm.model, '') FROM capture c JOIN session s ON s.id = (SELECT session_id FROM view_sequence "
      "WHERE id = ?1) "
      "LEFT JOIN camera cm ON cm.id = s.camera_id WHERE c.id = ?2");
  if (!model) return std::unexpected(model.error());
  model->bind(1, seq).bind(2, first.capture_id);
  std::string camera_model;
  if (auto row = model->step(); row && *row) camera_model = model->column_text(0);
  const double sensor_mm = o.sensor_width_mm > 0 ? o.sensor_width_mm : known_sensor_width_mm(camera_model);
  if (first.focal_length_mm > 0 && sensor_mm > 0)
    report.focal_px = first.focal_length_mm / sensor_mm * first.width;
  else
    report.note =
        first.focal_length_mm > 0
            ? "the sensor width of '" + camera_model + "' is not known: give --sensor-width-mm to write the intrinsics"
            : "the camera reported no focal length: no intrinsics written (COLMAP estimates them)";

  nlohmann::json frames = nlohmann::json::array();
  for (const auto& v : *views) {
    auto img = load_linear_image(catalog.root() / v.path);
    if (!img) return std::unexpected(img.error());
    const std::string name = fmt::format("view_{:03d}.png", v.view_idx + 1);
    if (auto s = write_png8_srgb(o.out / "images" / name, img->linear); !s) return std::unexpected(s.error());
    // Nominal pose: the slider translates the camera along its image x axis (nerfstudio: OpenGL axes,
    // x right, y up, z back), in metres; no slider: the plan's step per view.
    const double x_m = v.slider_mm.value_or(0) / 1000.0;
    frames.push_back({{"file_path", "images/" + name},
                      {"transform_matrix", {{1, 0, 0, x_m}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}}},
                      {"flarerig_capture_id", v.capture_id}});
    ++report.views;
  }
  const double cx = first.width / 2.0, cy = first.height / 2.0;
  if (o.layout == "colmap") {
    if (report.focal_px) {
      // COLMAP's cameras.txt: CAMERA_ID MODEL WIDTH HEIGHT PARAMS[] (SIMPLE_PINHOLE: f, cx, cy; pixel centres at +0.5).
      const std::string text = fmt::format(
          "# Camera list with one line of data per camera:\n#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
          "# Number of cameras: 1\n1 SIMPLE_PINHOLE {} {} {:.6f} {:.6f} {:.6f}\n",
          first.width, first.height, *report.focal_px, cx, cy);
      if (auto s = write_text(o.out / "cameras.txt", text); !s) return std::unexpected(s.error());
    }
    const fs::path script = o.out / "run_colmap.sh";
    if (auto s = write_text(script, colmap_script(report.focal_px, cx, cy)); !s) return std::unexpected(s.error());
    fs::permissions(script, fs::perms::owner_exec | fs::perms::group_exec | fs::perms::others_exec,
                    fs::perm_options::add, ec);
    report.script = script;
  } else {
    nlohmann::json t = {{"camera_model", "OPENCV"},
                        {"w", first.width},
                        {"h", first.height},
                        {"cx", cx},
                        {"cy", cy},
                        {"k1", 0},
                        {"k2", 0},
                        {"p1", 0},
                        {"p2", 0},
                        {"frames", frames}};
    if (report.focal_px) t["fl_x"] = t["fl_y"] = *report.focal_px;
    if (auto s = write_text(o.out / "transforms.json", t.dump(2) + "\n"); !s) return std::unexpected(s.error());
  }
  return report;
}

}  // namespace flarerig
