// How `flarerig calibrate` reports a run: progress with an ETA, the result and every grid point's score.
#include "cli/calibrate_print.h"
#include "daemon/catalog/catalog_location.h"

#include <cmath>
#include <cstdio>
#include <filesystem>

#include <unistd.h>

#include <fmt/format.h>

#include "daemon/catalog/calibration_store.h"

namespace flarerig::cli {
namespace {

std::string num4(const nlohmann::json& v) {
  return v.is_number() ? fmt::format("{:.4f}", v.get<double>()) : std::string("n/a");
}

// root/relative as an absolute path (relative empty: the root itself); relative as given without a root.
std::string absolute_under(const std::string& root, const std::string& relative) {
  if (root.empty()) return relative;
  std::error_code ec;
  auto p = std::filesystem::absolute(
      relative.empty() ? std::filesystem::path(root) : std::filesystem::path(root) / relative, ec);
  return ec ? (std::filesystem::path(root) / relative).string() : p.lexically_normal().string();
}

// One line per grid point from the catalogue: where the source was, how alike its PSF is to the reference.
void print_point_scores(const std::string& root, const nlohmann::json& run_id) {
  auto catalog = open_catalog_read_only(rig_catalog_at(root));
  if (!catalog || !run_id.is_number_integer()) return;
  auto points = calibration_points(*catalog, run_id.get<RowId>());
  if (!points) return;
  auto num = [](const nlohmann::json& v, const char* f) {
    return v.is_number() ? fmt::format(fmt::runtime(f), v.get<double>()) : std::string("-");
  };
  for (const auto& p : *points)
    std::printf("  point %3d  plate (%s, %s) mm  image (%s, %s) px  log-NCC %s  spectrum %s  EE80 %s px%s%s\n",
                p.value("idx", 0) + 1, num(p["plate_x_mm"], "{:.1f}").c_str(), num(p["plate_y_mm"], "{:.1f}").c_str(),
                num(p["x_px"], "{:.1f}").c_str(), num(p["y_px"], "{:.1f}").c_str(), num(p["log_ncc"], "{:.4f}").c_str(),
                num(p["spectrum_ncc"], "{:.4f}").c_str(), num(p["ee80_px"], "{:.0f}").c_str(),
                p["reason"].is_string() && !p["reason"].get<std::string>().empty() ? "  " : "",
                p["reason"].is_string() ? p["reason"].get<std::string>().c_str() : "");
}

}  // namespace

std::string field_similarity_line(const nlohmann::json& f) {
  if (!f.is_object()) return "field similarity: not analysed (a run analysed before #19: --reanalyse RUN)";
  auto n = [](const nlohmann::json& v, const char* fmt_) {
    return v.is_number() ? fmt::format(fmt::runtime(fmt_), v.get<double>()) : std::string();
  };
  const double threshold = f.value("threshold", 0.95);
  std::string line =
      !f["radius_px"].is_number() ? fmt::format("field similarity: >= {:.2f} over the whole measured field", threshold)
      : f.value("radius_is_bound", false)
          ? fmt::format(
                "field similarity: radius < {} px (a bound: the nearest point, {} px from the reference, is already "
                "below {:.2f}{})",
                n(f["radius_px"], "{:.0f}"), n(f["radius_px"], "{:.0f}"), threshold,
                f["fit_radius_px"].is_number() ? "; the fit crosses it near " + n(f["fit_radius_px"], "{:.0f}") + " px"
                                               : "")
          : fmt::format("field similarity: >= {:.2f} within {} px of the reference{}", threshold,
                        n(f["radius_px"], "{:.0f}"),
                        f["radius_mm"].is_number() ? " (" + n(f["radius_mm"], "{:.2f}") + " mm on the sensor)" : "");
  if (f.value("declines", false))
    line += fmt::format("; footprint shift {} pupil px/deg, fitted d {}{}",
                        f["shift_px_per_deg"].is_number() ? n(f["shift_px_per_deg"], "{:.2f}") : "n/a",
                        f["fitted_d_mm"].is_number() ? n(f["fitted_d_mm"], "{:.1f}") + " mm" : "n/a",
                        f.value("knee_observed", false) ? "" : " (extrapolated)");
  else
    line += "; no decline with distance (d ~ 0)";
  if (f.value("flagged", false) && f["flag"].is_string()) line += "\n  FIELD FLAGGED: " + f["flag"].get<std::string>();
  return line;
}

std::string format_duration(double seconds) {
  const long s = std::lround(std::max(0.0, seconds));
  if (s < 60) return fmt::format("{} s", s);
  if (s < 3600) return fmt::format("{} min {:02d} s", s / 60, s % 60);
  return fmt::format("{} h {:02d} min", s / 3600, (s % 3600) / 60);
}

void CalibrationProgress::update(const nlohmann::json& p) {
  if (!p.is_object()) return;
  const int done = p.value("frames_done", 0), total = p.value("frames", 1);
  if (!started_) {
    started_ = true;
    tty_ = ::isatty(2) != 0;
    start_ = std::chrono::steady_clock::now();
    first_frames_done_ = done;  // a resumed run: only the frames shot by this process count for the rate
  }
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const int shot_here = done - first_frames_done_;
  std::string rate;
  if (shot_here > 0 && elapsed > 0) {
    const double fps = shot_here / elapsed;
    rate = fmt::format("{}, ETA {}",
                       fps >= 1 ? fmt::format("{:.1f} frames/s", fps) : fmt::format("{:.1f} s/frame", 1 / fps),
                       format_duration((total - done) / fps));
  }
  const bool all = done >= total;
  if (all) {
    if (last_point_ == -2) return;
    last_point_ = -2;
    std::fprintf(stderr,
                 tty_ ? "\rcalibrate: all %d frames shot in %s; analysing                              "
                      : "calibrate: all %d frames shot in %s; analysing\n",
                 total, format_duration(elapsed).c_str());
    std::fflush(stderr);
    return;
  }
  const int point = p.value("point", 0);
  if (!tty_) {
    if (point == last_point_) return;
    last_point_ = point;
    std::fprintf(stderr, "calibrate: point %d/%d  (%d of %d frames%s%s)\n", point, p.value("points", 0), done, total,
                 rate.empty() ? "" : ", ", rate.c_str());
    return;
  }
  std::fprintf(stderr, "\rcalibrate: point %d/%d  frame %d/%d  (%d of %d frames%s%s)   ", point, p.value("points", 0),
               std::min(p.value("frame", 0) + 1, p.value("frames_per_point", 0)), p.value("frames_per_point", 0), done,
               total, rate.empty() ? "" : ", ", rate.c_str());
  std::fflush(stderr);
}

int print_calibration_result(const nlohmann::json& status, bool json, const std::string& root) {
  if (::isatty(2)) std::fprintf(stderr, "\n");
  const std::string state = status.value("state", "");
  const std::string run = status["calibration_run_id"].dump();
  if (json) std::printf("%s\n", status.dump(2).c_str());
  if (state == "aborted") {
    if (!json) std::printf("calibration run %s aborted: %s\n", run.c_str(), status.value("reason", "").c_str());
    return 1;
  }
  if (state == "suspended") {
    if (!json)
      std::printf(
          "calibration run %s suspended: %s\nthe frames so far are safe; fix the device and resume (`flarerig resume`, "
          "or run the same command again)\n",
          run.c_str(), status.value("fault", "").c_str());
    return 4;
  }
  const auto& r = status["result"];
  if (r.is_object() && r.contains("error")) {
    if (!json)
      std::printf("calibration run %s: frames catalogued, analysis failed: %s\n", run.c_str(),
                  r["error"].get<std::string>().c_str());
    return 1;
  }
  if (!json && r.is_object()) {
    const auto& s = r["summary"];
    std::printf(
        "calibration run %s (%s): %s points scored, %s not scored (border, overlap, empty); log-PSF similarity to the "
        "reference min %s, median %s; pairwise min %s; "
        "plate->pixel homography RMS %.2f px\n",
        run.c_str(), status.value("lens_state", "").c_str(), s["scored"].dump().c_str(), s["flagged"].dump().c_str(),
        num4(s["min_log_ncc"]).c_str(), num4(s["median_log_ncc"]).c_str(), num4(s["pairwise_min_log_ncc"]).c_str(),
        r.value("homography_rms_px", 0.0));
    std::printf("%s\n",
                field_similarity_line(s.contains("field_similarity") ? s["field_similarity"] : nlohmann::json(nullptr))
                    .c_str());
    if (!root.empty()) print_point_scores(root, status["calibration_run_id"]);
    const std::string dir = absolute_under(root, r.value("report_dir", ""));
    std::printf(
        "wrote %s/{similarity.json, heatmap.png, field_curve.png, contact_sheet.png}%s; %s frames catalogued (flarerig "
        "catalog calibration %s%s)\n",
        dir.c_str(), root.empty() ? " under flarerigd's --root" : "", r["frames"].dump().c_str(), run.c_str(),
        root.empty() ? " --root DIR" : (" --root " + absolute_under(root, "")).c_str());
  }
  return 0;
}

}  // namespace flarerig::cli
