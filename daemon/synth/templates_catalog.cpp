// Templates from the captured dataset: real flare layers extracted from the accepted pairs of a
// catalogue (catalog:ROOT). A scattering template is one light source of one pair's GT: flare − GT in
// linear light, the flare frame aligned by the pair's stored motion and denoised against both frames'
// sensor noise (template_extraction.h), in a feathered window around it (the neighbours' share taken out),
// plus the source core of the GT as its light-source counterpart. A template whose flare frame is clipped
// over it is skipped (named) unless kept. A reflective template is the ghosts of one light source
// of one pair, as the pair's stored ghost analysis found them (catalog_ghosts.cpp). Only the catalogue rows are read up front; a pair's two
// frames are decoded when one of its templates is first drawn, and every template of that pair goes
// into the LRU cache at once (a pair is decoded once while its templates stay cached).
#include <algorithm>
#include <cmath>
#include <map>

#include <opencv2/imgproc.hpp>

#include "daemon/catalog/synth_queries.h"
#include "daemon/catalog/catalog_location.h"
#include "daemon/synth/catalog_ghosts.h"
#include "daemon/synth/template_extraction.h"
#include "daemon/synth/templates.h"
#include "drivers/core/image_io.h"
#include "drivers/core/sha256.h"

namespace flarerig::synth {
namespace fs = std::filesystem;
namespace {

cv::Mat three_channels(const cv::Mat& m) {
  if (m.channels() == 3) return m;
  cv::Mat out;
  cv::cvtColor(m, out, cv::COLOR_GRAY2BGR);
  return out;
}

cv::Mat luminance(const cv::Mat& bgr) {
  cv::Mat y;
  cv::transform(bgr, y, cv::Matx13f(0.0722f, 0.7152f, 0.2126f));
  return y;
}

double source_radius_of(const PairLightSource& s) { return std::max(1.0, std::sqrt(s.area_px / CV_PI)); }

// Share of the flare at pixel p that source `a` accounts for: flux_a / r_a^2 over the sum for every
// source of the frame (a shift-invariant PSF whose tail falls as r^-2; r floored at the source radius).
cv::Mat ownership(cv::Rect window, const std::vector<const PairLightSource*>& sources, size_t a) {
  cv::Mat own(window.size(), CV_32F);
  std::vector<double> flux, floor2;
  for (const auto* s : sources) {
    flux.push_back(std::max(s->area_px * s->peak, 1e-6));
    floor2.push_back(std::pow(source_radius_of(*s), 2));
  }
  for (int y = 0; y < window.height; ++y) {
    float* row = own.ptr<float>(y);
    for (int x = 0; x < window.width; ++x) {
      const double px = window.x + x, py = window.y + y;
      double mine = 0, total = 0;
      for (size_t i = 0; i < sources.size(); ++i) {
        const double r2 = std::max(std::pow(px - sources[i]->x_px, 2) + std::pow(py - sources[i]->y_px, 2), floor2[i]);
        const double w = flux[i] / r2;
        total += w;
        if (i == a) mine = w;
      }
      row[x] = static_cast<float>(mine / total);
    }
  }
  return own;
}

class CatalogSource final : public TemplateSource {
 public:
  CatalogSource(fs::path root, std::vector<PairLightSource> rows, std::vector<CatalogGhost> ghosts, size_t budget,
                bool keep_clipped)
      : root_(std::move(root)),
        rows_(std::move(rows)),
        ghosts_(std::move(ghosts)),
        cache_(budget / 2),
        reflective_cache_(budget / 2),
        keep_clipped_(keep_clipped) {
    for (size_t i = 0; i < rows_.size(); ++i) pair_rows_[rows_[i].pair_id].push_back(i);
    for (size_t i = 0; i < ghosts_.size(); ++i) {
      const bool same = !groups_.empty() && ghosts_[groups_.back().back()].capture_id == ghosts_[i].capture_id &&
                        ghosts_[groups_.back().back()].source_idx == ghosts_[i].source_idx;
      if (!same) groups_.emplace_back();
      groups_.back().push_back(i);
    }
  }
  std::string describe() const override { return "catalog:" + root_.string(); }
  size_t scattering_count() const override { return rows_.size(); }
  size_t reflective_count() const override { return groups_.size(); }

  Result<ScatteringPtr> scattering(size_t i) override {
    const std::string key = std::to_string(i);
    if (auto hit = cache_.find(key)) return hit;
    const PairLightSource& row = rows_.at(i);
    auto frames = decode_pair(row);
    if (!frames) return std::unexpected(frames.error());
    const auto& [gt, flare] = *frames;
    const ExtractedFlare extracted = extract_added_flare(gt, flare, PairMotion{row.dx_px, row.dy_px, row.rotation_deg});
    const cv::Mat& added = extracted.added;  // what the degraded lens added, without the frames' noise
    const cv::Mat added_lum = luminance(added);
    // What noise survives the shrinkage as a positive haze: the reach level stays above it.
    cv::Mat sorted = added_lum.reshape(1, 1).clone();
    const int mid = sorted.cols / 2;
    std::nth_element(sorted.ptr<float>(), sorted.ptr<float>() + mid, sorted.ptr<float>() + sorted.cols);
    const double level = std::max(kReachLevel, 3.0 * sorted.at<float>(mid));
    std::vector<const PairLightSource*> sources;
    for (size_t r : pair_rows_.at(row.pair_id)) sources.push_back(&rows_[r]);
    ScatteringPtr wanted;
    for (size_t a = 0; a < sources.size(); ++a) {
      const size_t index = pair_rows_.at(row.pair_id)[a];
      auto t = extract(*sources[a], sources, a, gt, extracted, added_lum, level);
      if (!t) {
        if (index == i) return std::unexpected(t.error());
        continue;
      }
      if (index == i) {
        wanted = *t;
        continue;
      }
      if (!cache_.find(std::to_string(index))) cache_.insert(std::to_string(index), *t, bytes_of(**t));
    }
    cache_.insert(key, wanted, bytes_of(*wanted));  // last: the one asked for is the newest
    return wanted;
  }

  // One (capture, light source) of the stored ghost analyses: the analysed frame (less the pair's GT for a
  // pair analysis) is decoded again — ghost templates are few against scattering ones, and the LRU keeps
  // what is drawn often.
  Result<ReflectivePtr> reflective(size_t i) override {
    const std::string key = std::to_string(i);
    if (auto hit = reflective_cache_.find(key)) return hit;
    std::vector<const CatalogGhost*> group;
    for (size_t g : groups_.at(i)) group.push_back(&ghosts_[g]);
    const CatalogGhost& first = *group.front();
    const std::string what = "capture " + std::to_string(first.capture_id);
    auto layer = decode_checked(what, first.path, first.sha256);
    if (!layer) return std::unexpected(layer.error());
    if (first.mode == "pair") {
      auto gt = decode_checked(what, first.gt_path, first.gt_sha256);
      if (!gt) return std::unexpected(gt.error());
      if (gt->size() != layer->size())
        return fail(ErrorCode::BadInput, what + ": its pair's GT and flare frames differ in size");
      *layer = cv::max(*layer - *gt, 0.0);
    }
    std::vector<cv::Point2d> neighbours;
    for (const auto& g : ghosts_)
      if (g.capture_id == first.capture_id) neighbours.emplace_back(g.x_px, g.y_px);
    auto t = reflective_from_ghosts(group, neighbours, *layer);
    if (!t) return std::unexpected(t.error());
    size_t bytes = mat_bytes((*t)->image);
    for (const auto& g : (*t)->ghosts) bytes += mat_bytes(g.patch);
    reflective_cache_.insert(key, *t, bytes);
    return *t;
  }

 private:
  static constexpr double kReachLevel = 0.002;  // ring-mean luminance (of white) where a flare ends
  static constexpr int kMinHalf = 16, kMaxHalf = 512;
  static constexpr int kMaxClippedPx = 4;    // flare-frame clipped pixels a template may hold (a source's own rim)
  static constexpr double kFadeFrom = 0.75;  // fraction of the window's half-size where its edge starts to fade

  static size_t bytes_of(const ScatteringTemplate& t) { return mat_bytes(t.compound) + mat_bytes(t.light_source); }

  // One catalogued frame, linear BGR, checked against its catalogued SHA-256 first.
  Result<cv::Mat> decode_checked(const std::string& what, const std::string& path, const std::string& sha256) {
    const fs::path file = root_ / path;
    auto h = sha256_file(file);
    if (!h) return fail(ErrorCode::BadInput, what + ": cannot read " + file.string() + ": " + h.error().message);
    if (*h != sha256)
      return fail(ErrorCode::BadInput, what + ": " + file.string() + " differs from its catalogued SHA-256");
    auto img = load_linear_image(file);
    if (!img) return fail(ErrorCode::BadInput, what + ": " + img.error().message);
    return three_channels(img->linear);
  }

  Result<std::pair<cv::Mat, cv::Mat>> decode_pair(const PairLightSource& row) {
    const std::string what = "pair " + std::to_string(row.pair_id);
    auto gt = decode_checked(what, row.gt_path, row.gt_sha256);
    if (!gt) return std::unexpected(gt.error());
    auto flare = decode_checked(what, row.flare_path, row.flare_sha256);
    if (!flare) return std::unexpected(flare.error());
    if (gt->size() != flare->size()) return fail(ErrorCode::BadInput, what + ": GT and flare frames differ in size");
    return std::pair{std::move(*gt), std::move(*flare)};
  }

  Result<ScatteringPtr> extract(const PairLightSource& s, const std::vector<const PairLightSource*>& sources, size_t a,
                                const cv::Mat& gt, const ExtractedFlare& extracted, const cv::Mat& added_lum,
                                double level) const {
    const cv::Mat& added = extracted.added;
    const cv::Rect frame(0, 0, gt.cols, gt.rows);
    const cv::Point2d at(s.x_px, s.y_px);
    if (!frame.contains(cv::Point(static_cast<int>(at.x), static_cast<int>(at.y))))
      return fail(ErrorCode::BadInput, "pair " + std::to_string(s.pair_id) + ": light source " +
                                           std::to_string(s.source_idx) + " lies outside the frame");
    // Reach: measured on this source's share of the added light, out to kMaxHalf.
    const cv::Rect search = cv::Rect(static_cast<int>(at.x) - kMaxHalf, static_cast<int>(at.y) - kMaxHalf,
                                     2 * kMaxHalf + 1, 2 * kMaxHalf + 1) &
                            frame;
    const cv::Mat own_search = ownership(search, sources, a);
    const cv::Mat share = added_lum(search).mul(own_search);
    const int half = std::clamp(reach(share, at - cv::Point2d(search.tl()), level), kMinHalf, kMaxHalf);
    const cv::Rect window =
        cv::Rect(static_cast<int>(at.x) - half, static_cast<int>(at.y) - half, 2 * half + 1, 2 * half + 1) & frame;
    const cv::Rect in_search(window.tl() - search.tl(), window.size());
    // The window's edge fades out (cosine from 0.75 h to h from the source): no square cut in the output.
    cv::Mat own = own_search(in_search).clone();
    for (int y = 0; y < own.rows; ++y) {
      float* row = own.ptr<float>(y);
      for (int x = 0; x < own.cols; ++x) {
        const double r = std::hypot(window.x + x - at.x, window.y + y - at.y) / half;
        const double fade = r <= kFadeFrom ? 1.0
                            : r >= 1.0     ? 0.0
                                           : 0.5 * (1 + std::cos(CV_PI * (r - kFadeFrom) / (1 - kFadeFrom)));
        row[x] = static_cast<float>(row[x] * fade);
      }
    }
    cv::Mat own3;
    cv::merge(std::vector<cv::Mat>(3, own), own3);
    const cv::Mat flare_layer = added(window).mul(own3);
    // The flare frame clipped where this source's flare is (its share at least half, inside the fade):
    // the brightest flare there is cut flat, and a template of it teaches a network a plateau.
    cv::Mat mine = own > 0.5;
    const int clipped_px = cv::countNonZero(extracted.flare_clipped(window) & mine);
    if (clipped_px > kMaxClippedPx && !keep_clipped_)
      return fail(ErrorCode::BadInput, "pair " + std::to_string(s.pair_id) + ": light source " +
                                           std::to_string(s.source_idx) +
                                           ": its flare frame is clipped over the template (" +
                                           std::to_string(clipped_px) + " px): skipped (--keep-clipped keeps it)");
    // The source core: GT pixels at or above half the local peak near the detection, dilated by 1 px,
    // less the window's sky (per-channel median).
    const cv::Point2d local = at - cv::Point2d(window.tl());
    const cv::Mat gt_win = gt(window);
    const cv::Mat gt_lum = luminance(gt_win);
    cv::Mat near(window.size(), CV_8U, cv::Scalar(0));
    cv::circle(near, cv::Point(static_cast<int>(std::lround(local.x)), static_cast<int>(std::lround(local.y))),
               static_cast<int>(std::ceil(3 * source_radius_of(s) + 2)), cv::Scalar(255), cv::FILLED);
    double peak = 0;
    cv::minMaxLoc(gt_lum, nullptr, &peak, nullptr, nullptr, near);
    if (!(peak > 0))
      return fail(ErrorCode::BadInput, "pair " + std::to_string(s.pair_id) + ": light source " +
                                           std::to_string(s.source_idx) + " is black in the GT");
    cv::Mat core = (gt_lum >= 0.5 * peak) & near;
    const double core_px = cv::countNonZero(core);
    cv::dilate(core, core, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(3, 3)));
    std::vector<cv::Mat> bands(3);
    cv::split(gt_win, bands);
    cv::Mat light;
    for (auto& b : bands) {
      cv::Mat v = b.reshape(1, 1).clone();
      const int mid = v.cols / 2;
      std::nth_element(v.ptr<float>(), v.ptr<float>() + mid, v.ptr<float>() + v.cols);
      b = cv::max(b - v.at<float>(mid), 0.0);
      cv::Mat keep;
      b.copyTo(keep, core);
      b = keep;
    }
    cv::merge(bands, light);
    auto t = std::make_shared<ScatteringTemplate>();
    t->compound = flare_layer + light;
    t->light_source = light;
    t->light_bounds = nonzero_bounds(light);
    t->linear = true;
    t->source_at = local;
    t->source_radius = std::max(1.0, std::sqrt(core_px / CV_PI));
    t->id = "catalog:pair:" + std::to_string(s.pair_id) + ":source:" + std::to_string(s.source_idx);
    t->hash = s.flare_sha256;
    t->light_source_hash = s.gt_sha256;
    t->origin = {
        {"pair_id", s.pair_id},
        {"light_source_idx", s.source_idx},
        {"degradation", s.degradation},
        {"gt", {{"path", s.gt_path}, {"sha256", s.gt_sha256}}},
        {"flare", {{"path", s.flare_path}, {"sha256", s.flare_sha256}}},
        {"light_source",
         {{"x_px", s.x_px}, {"y_px", s.y_px}, {"area_px", s.area_px}, {"peak", s.peak}, {"saturated", s.saturated}}},
        {"window", {window.x, window.y, window.width, window.height}},
        {"motion", {{"dx_px", s.dx_px}, {"dy_px", s.dy_px}, {"rotation_deg", s.rotation_deg}}},
        {"flare_clipped_px", clipped_px},
        {"noise",
         {{"gt", {{"read_variance", extracted.gt_noise.read_variance}, {"gain", extracted.gt_noise.gain}}},
          {"flare", {{"read_variance", extracted.flare_noise.read_variance}, {"gain", extracted.flare_noise.gain}}}}}};
    return ScatteringPtr(t);
  }

  // First 4-px ring (beyond kMinHalf) whose mean is below `level`; kMaxHalf if none.
  static int reach(const cv::Mat& lum, cv::Point2d at, double level) {
    constexpr int kRing = 4;
    std::vector<double> sum(static_cast<size_t>(kMaxHalf / kRing + 1), 0.0), count(sum.size(), 0.0);
    for (int y = 0; y < lum.rows; ++y) {
      const float* row = lum.ptr<float>(y);
      for (int x = 0; x < lum.cols; ++x) {
        const size_t bin = static_cast<size_t>(std::hypot(x - at.x, y - at.y) / kRing);
        if (bin >= sum.size()) continue;
        sum[bin] += row[x];
        count[bin] += 1;
      }
    }
    for (size_t b = kMinHalf / kRing; b < sum.size(); ++b)
      if (count[b] > 0 && sum[b] / count[b] < level) return static_cast<int>((b + 1) * kRing);
    return kMaxHalf;
  }

  fs::path root_;
  std::vector<PairLightSource> rows_;
  std::vector<CatalogGhost> ghosts_;
  std::map<RowId, std::vector<size_t>> pair_rows_;
  std::vector<std::vector<size_t>> groups_;  // indices into ghosts_ of one (capture, light source) each
  TemplateCache<ScatteringTemplate> cache_;
  TemplateCache<ReflectiveTemplate> reflective_cache_;
  bool keep_clipped_ = false;
};

}  // namespace

Result<std::unique_ptr<TemplateSource>> open_catalog_template_source(const std::string& root_text, size_t cache_bytes,
                                                                     bool need_scattering, bool need_reflective,
                                                                     bool keep_clipped) {
  const fs::path root(root_text);
  if (!fs::exists(root / Catalog::kFileName))
    return fail(ErrorCode::NotFound, "no catalogue at " + root_text + " (catalog:ROOT takes a dataset root)");
  auto catalog = open_catalog_read_only(rig_catalog_at(root));
  if (!catalog) return std::unexpected(catalog.error());
  auto rows = accepted_pair_light_sources(*catalog);
  if (!rows) return std::unexpected(rows.error());
  if (need_scattering && rows->empty())
    return fail(ErrorCode::BadInput,
                "catalog:" + root_text + " has no accepted pair whose GT has a light source: no template to extract");
  auto ghosts = accepted_pair_ghosts(*catalog);
  if (!ghosts) return std::unexpected(ghosts.error());
  if (need_reflective && ghosts->empty())
    return fail(ErrorCode::BadInput,
                "catalog:" + root_text +
                    " has no stored ghost analysis (of an accepted pair's capture, with a fitted centre and "
                    "explained ghosts): run `flarerig ghosts analyze --capture ID --root " +
                    root_text +
                    "` on its GT captures "
                    "(or --pair ID with a ghost-free GT) first, or give --reflective sim or a Flare7K folder");
  return std::unique_ptr<TemplateSource>(
      std::make_unique<CatalogSource>(root, std::move(*rows), std::move(*ghosts), cache_bytes, keep_clipped));
}

}  // namespace flarerig::synth
