#include "daemon/dataset/pair_metrics.h"

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "daemon/analysis/light_sources.h"
#include "daemon/dataset/export.h"
#include "daemon/dataset/predictions.h"
#include "drivers/core/image_io.h"

namespace flarerig {

double psnr(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask) {
  cv::Mat d;
  cv::absdiff(a, b, d);
  d = d.mul(d);
  const double n = mask.empty() ? static_cast<double>(d.total()) : cv::countNonZero(mask);
  if (n == 0) return std::nan("");
  double total = 0;
  if (mask.empty()) {
    total = cv::sum(d)[0];
  } else {
    cv::Mat m;
    cv::Mat(mask > 0).convertTo(m, d.type(), 1.0 / 255.0);
    total = cv::sum(d.mul(m))[0];
  }
  const double mse = total / n;
  return 10.0 * std::log10(1.0 / std::max(mse, 1e-10));  // identical images: capped at 100 dB
}

double ssim(const cv::Mat& x, const cv::Mat& y, const cv::Mat& mask) {
  constexpr double C1 = 0.01 * 0.01, C2 = 0.03 * 0.03;
  cv::Mat a, b;
  x.convertTo(a, CV_64F);
  y.convertTo(b, CV_64F);
  auto blur = [](const cv::Mat& m) {
    cv::Mat out;
    cv::GaussianBlur(m, out, cv::Size(11, 11), 1.5, 1.5, cv::BORDER_REFLECT);
    return out;
  };
  const cv::Mat mu_a = blur(a), mu_b = blur(b);
  const cv::Mat s_aa = blur(a.mul(a)) - mu_a.mul(mu_a), s_bb = blur(b.mul(b)) - mu_b.mul(mu_b),
                s_ab = blur(a.mul(b)) - mu_a.mul(mu_b);
  cv::Mat num = (2 * mu_a.mul(mu_b) + C1).mul(2 * s_ab + C2);
  cv::Mat den = (mu_a.mul(mu_a) + mu_b.mul(mu_b) + C1).mul(s_aa + s_bb + C2);
  cv::Mat map;
  cv::divide(num, den, map);
  if (mask.empty()) return cv::mean(map)[0];
  if (cv::countNonZero(mask) == 0) return std::nan("");
  return cv::mean(map, mask)[0];
}

PairMasks pair_masks(const cv::Mat& gt, const cv::Mat& fl) {
  PairMasks m;
  const auto sources = detect_light_sources(gt);
  m.sources = saturation_mask(gt, 0.98, 4) | flare_region_mask(gt.size(), sources, 6.0, 1.5);
  cv::Mat g, f;
  cv::GaussianBlur(gt, g, cv::Size(), 2.0);
  cv::GaussianBlur(fl, f, cv::Size(), 2.0);
  cv::Mat added = (f - g) > (0.1 * g + 0.01);
  m.glare = added & ~m.sources;
  return m;
}

Result<EvalReport> evaluate_pairs(Catalog& catalog, const EvalOptions& o) {
  auto pairs = query_pairs(catalog, o.filter);
  if (!pairs) return std::unexpected(pairs.error());
  EvalReport r;
  double sums[6] = {0, 0, 0, 0, 0, 0};
  int counts[6] = {0, 0, 0, 0, 0, 0};
  const PredictionIndex predictions(o.pred);
  for (const auto& p : table_to_json(*pairs)) {
    const std::string name = export_name(p);
    auto gt_img = load_linear_image(catalog.root() / p["gt_path"].get<std::string>());
    if (!gt_img) return std::unexpected(gt_img.error());
    auto fl_img = load_linear_image(catalog.root() / p["flare_path"].get<std::string>());
    if (!fl_img) return std::unexpected(fl_img.error());
    std::vector<PredictionFile> files{{{}, name, false, {0, 0}}};  // --baseline: the flare input, whole
    if (!o.baseline) {
      files = predictions.find(name);  // the whole frame, or the tiles of `export --crop`
      if (files.empty()) {
        r.missing.push_back(name);
        continue;
      }
    }
    const cv::Mat gt = to_luminance(gt_img->linear), fl = to_luminance(fl_img->linear);
    const PairMasks masks = pair_masks(gt, fl);
    for (const auto& file : files) {
      cv::Mat pred = fl;
      if (!o.baseline) {
        auto pi = load_linear_image(file.path);
        if (!pi) return std::unexpected(pi.error());
        pred = to_luminance(pi->linear);
      }
      const cv::Rect frame(0, 0, gt.cols, gt.rows), at(file.at, pred.size());
      if ((!file.tile && pred.size() != gt.size()) || (at & frame) != at)
        return fail(ErrorCode::BadInput,
                    file.label + ": prediction is " + std::to_string(pred.cols) + "x" + std::to_string(pred.rows) +
                        (file.tile ? " at x " + std::to_string(at.x) + " y " + std::to_string(at.y) : "") + ", GT is " +
                        std::to_string(gt.cols) + "x" + std::to_string(gt.rows));
      const cv::Mat g = gt(at), s = masks.sources(at), gl = masks.glare(at);
      const double v[6] = {psnr(pred, g),    ssim(pred, g),     psnr(pred, g, s),
                           ssim(pred, g, s), psnr(pred, g, gl), ssim(pred, g, gl)};
      static const char* keys[6] = {"psnr", "ssim", "psnr_sources", "ssim_sources", "psnr_glare", "ssim_glare"};
      nlohmann::json row = {{"name", file.label}, {"pair_id", p["pair_id"]}, {"degradation", p["degradation"]}};
      for (int k = 0; k < 6; ++k) {
        row[keys[k]] = std::isfinite(v[k]) ? nlohmann::json(v[k]) : nlohmann::json(nullptr);
        if (std::isfinite(v[k])) {
          sums[k] += v[k];
          ++counts[k];
        }
      }
      r.per_pair.push_back(row);
    }
  }
  static const char* keys[6] = {"psnr", "ssim", "psnr_sources", "ssim_sources", "psnr_glare", "ssim_glare"};
  r.mean = nlohmann::json::object();
  for (int k = 0; k < 6; ++k)
    r.mean[keys[k]] = counts[k] ? nlohmann::json(sums[k] / counts[k]) : nlohmann::json(nullptr);
  r.mean["pairs"] = r.per_pair.size();
  return r;
}

}  // namespace flarerig
