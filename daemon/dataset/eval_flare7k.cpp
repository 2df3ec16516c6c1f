// Flare7K's metrics over a catalogue's pairs (eval_flare7k.h).
#include "daemon/dataset/eval_flare7k.h"

#include <cmath>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "daemon/dataset/export.h"
#include "daemon/dataset/flare7k_masks.h"
#include "daemon/dataset/flare7k_metrics.h"
#include "daemon/dataset/predictions.h"
#include "drivers/core/image_io.h"

namespace flarerig {
namespace {

namespace fs = std::filesystem;

Result<cv::Mat> read_prediction8(const fs::path& p) {
  cv::Mat img;
  try {
    img = cv::imread(p.string(), cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    return fail(ErrorCode::BadInput, "cannot decode " + p.string() + ": " + e.what());
  }
  if (img.empty()) return fail(ErrorCode::BadInput, "not an image OpenCV can read: " + p.string());
  if (img.channels() == 4) cv::cvtColor(img, img, cv::COLOR_BGRA2BGR);
  if (img.channels() == 1) cv::cvtColor(img, img, cv::COLOR_GRAY2BGR);
  if (img.depth() == CV_16U) img.convertTo(img, CV_8U, 1.0 / 257.0);
  if (img.depth() != CV_8U)
    return fail(ErrorCode::BadInput,
                p.string() + ": --metrics flare7k scores 8-bit (or 16-bit) sRGB images, this one is neither");
  return img;
}

nlohmann::json db(double v) {
  if (std::isnan(v)) return nullptr;
  return std::min(v, 100.0);
}

struct Mean {
  double sum = 0;
  int n = 0;
  void add(const nlohmann::json& v) {
    if (v.is_number()) {
      sum += v.get<double>();
      ++n;
    }
  }
  nlohmann::json value() const { return n ? nlohmann::json(sum / n) : nlohmann::json(nullptr); }
};

}  // namespace

Result<EvalReport> evaluate_pairs_flare7k(Catalog& catalog, const EvalOptions& o) {
  auto pairs = query_pairs(catalog, o.filter);
  if (!pairs) return std::unexpected(pairs.error());
  const PredictionIndex predictions(o.pred);
  EvalReport r;
  static const char* keys[] = {"psnr", "ssim", "g_psnr", "s_psnr", "global_psnr"};
  Mean mean[5], mean_py[3];
  int pairs_scored = 0;
  for (const auto& p : table_to_json(*pairs)) {
    const std::string name = export_name(p);
    std::vector<PredictionFile> files;
    if (!o.baseline) {
      files = predictions.find(name);
      if (files.empty()) {
        r.missing.push_back(name);
        continue;
      }
    }
    auto gt_img = load_linear_image(catalog.root() / p["gt_path"].get<std::string>());
    if (!gt_img) return std::unexpected(gt_img.error());
    auto fl_img = load_linear_image(catalog.root() / p["flare_path"].get<std::string>());
    if (!fl_img) return std::unexpected(fl_img.error());
    auto colour = [](const cv::Mat& linear) {
      cv::Mat c = linear.channels() == 3 ? linear : cv::Mat();
      if (c.empty()) cv::cvtColor(linear, c, cv::COLOR_GRAY2BGR);
      return flare7k::encode_srgb8(c);
    };
    const cv::Mat gt8 = colour(gt_img->linear), fl8 = colour(fl_img->linear);
    const cv::Mat mask = flare7k::pair_mask_set(gt_img->linear, fl_img->linear).colour;
    if (o.baseline) files = {{{}, name, false, {0, 0}}};
    ++pairs_scored;
    for (const auto& file : files) {
      cv::Mat pred = fl8;
      if (!o.baseline) {
        auto read = read_prediction8(file.path);
        if (!read) return std::unexpected(read.error());
        pred = *read;
      }
      const cv::Rect frame(0, 0, gt8.cols, gt8.rows), at(file.at, pred.size());
      if ((!file.tile && pred.size() != gt8.size()) || (at & frame) != at)
        return fail(
            ErrorCode::BadInput,
            fmt::format("{}: the prediction is {}x{}{}, the GT is {}x{}", file.path.string(), pred.cols, pred.rows,
                        file.tile ? fmt::format(" at x {} y {}", at.x, at.y) : "", gt8.cols, gt8.rows));
      const cv::Mat g = gt8(at), m = mask(at);
      const auto regions = flare7k::regions_from_mask(m);
      const auto glare = flare7k::masked_psnr(g, pred, regions.glare),
                 streak = flare7k::masked_psnr(g, pred, regions.streak),
                 global = flare7k::masked_psnr(g, pred, regions.global);
      nlohmann::json row = {{"name", file.label},
                            {"pair_id", p["pair_id"]},
                            {"degradation", p["degradation"]},
                            {"width", at.width},
                            {"height", at.height},
                            {"psnr", db(flare7k::psnr(g, pred))},
                            {"ssim", flare7k::ssim(g, pred)},
                            {"g_psnr", db(glare.db)},
                            {"s_psnr", db(streak.db)},
                            {"global_psnr", db(global.db)},
                            {"glare_px", glare.area_px},
                            {"streak_px", streak.area_px},
                            {"global_px", global.area_px},
                            {"evaluate_py",
                             {{"g_psnr", db(glare.evaluate_py_db)},
                              {"s_psnr", db(streak.evaluate_py_db)},
                              {"global_psnr", db(global.evaluate_py_db)}}}};
      if (std::isnan(row["ssim"].get<double>())) row["ssim"] = nullptr;
      for (int k = 0; k < 5; ++k) mean[k].add(row[keys[k]]);
      for (int k = 0; k < 3; ++k) mean_py[k].add(row["evaluate_py"][keys[k + 2]]);
      r.per_pair.push_back(row);
    }
  }
  r.mean = nlohmann::json::object();
  for (int k = 0; k < 5; ++k) r.mean[keys[k]] = mean[k].value();
  auto score = [](const Mean* m) {
    for (int k = 0; k < 3; ++k)
      if (!m[k].n) return nlohmann::json(nullptr);
    return nlohmann::json((m[0].value().get<double>() + m[1].value().get<double>() + m[2].value().get<double>()) / 3);
  };
  r.mean["score"] = score(mean + 2);
  r.mean["evaluate_py"] = {{"g_psnr", mean_py[0].value()},
                           {"s_psnr", mean_py[1].value()},
                           {"global_psnr", mean_py[2].value()},
                           {"score", score(mean_py)}};
  r.mean["images"] = r.per_pair.size();
  r.mean["pairs"] = pairs_scored;
  return r;
}

}  // namespace flarerig
