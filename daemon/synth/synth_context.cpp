// Opening a synth run (every up-front check) and making one pair from its plan.
#include "daemon/synth/synth_context.h"

#include <algorithm>
#include <chrono>
#include <cmath>

namespace flarerig::synth {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

}  // namespace

Result<std::unique_ptr<SynthContext>> SynthContext::open(const SynthOptions& o) {
  if (o.count < 1) return fail(ErrorCode::BadInput, "--count must be at least 1");
  if (o.size < 64 || o.size > 8192) return fail(ErrorCode::BadInput, "--size must be in [64, 8192]");
  if (o.shard_count < 1 || o.shard_index < 0 || o.shard_index >= o.shard_count)
    return fail(ErrorCode::BadInput, "--shard i/N needs 0 <= i < N");
  if (needs_reflective(o.variant) && o.reflective.empty())
    return fail(ErrorCode::BadInput, "variant " + to_string(o.variant) +
                                         " needs reflective templates: give --reflective DIR or --reflective sim");
  std::unique_ptr<SynthContext> ctx(new SynthContext());
  ctx->options_ = o;
  if (o.share_radius_px && o.calibration)
    return fail(ErrorCode::BadInput, "give --share-radius PX or --calibration RUN, not both");
  if (o.share_radius_px) {
    if (!(*o.share_radius_px > 0))
      return fail(ErrorCode::BadInput, "--share-radius must be a positive number of pixels");
    ctx->share_.px = *o.share_radius_px;
    ctx->share_.from = "--share-radius";
  }
  if (o.calibration) {
    fs::path root = o.root;
    if (root.empty() && o.scattering.starts_with("catalog:")) root = o.scattering.substr(8);
    if (root.empty())
      return fail(ErrorCode::BadInput, "--calibration RUN reads the run from a dataset's catalogue: give --root DIR");
    auto share = share_radius_from_calibration(root, *o.calibration);
    if (!share) return std::unexpected(share.error());
    ctx->share_ = *share;
  }
  auto backgrounds = open_background_source(o.backgrounds.string());
  if (!backgrounds) return std::unexpected(backgrounds.error());
  ctx->backgrounds_ = std::move(*backgrounds);
  auto scattering = open_template_source(o.scattering, o.cache_bytes, true, false, o.allow_missing, o.keep_clipped);
  if (!scattering) return std::unexpected(scattering.error());
  ctx->scattering_source_ = std::move(*scattering);
  if (needs_reflective(o.variant)) {
    auto reflective = open_template_source(o.reflective, o.cache_bytes, false, true, o.allow_missing);
    if (!reflective) return std::unexpected(reflective.error());
    ctx->reflective_source_ = std::move(*reflective);
  }
  // The first readable background decides whether --size fits.
  const BackgroundSource& bgs = *ctx->backgrounds_;
  for (size_t i = 0; i < bgs.count(); ++i) {
    auto bg = bgs.load(i);
    if (!bg) continue;
    const cv::Mat& img = bg->pixels;
    if (img.cols < o.size || img.rows < o.size)
      return fail(ErrorCode::BadInput, "--size " + std::to_string(o.size) + " is larger than the backgrounds (" +
                                           bgs.label(i) + " is " + std::to_string(img.cols) + "x" +
                                           std::to_string(img.rows) + ")");
    return ctx;
  }
  return fail(ErrorCode::BadInput, "no readable background image in " + bgs.describe());
}

void SynthContext::skip(const std::string& file, const std::string& reason, SynthReport& report) {
  if (skipped_.insert(file).second) report.skipped.push_back({file, reason});
}

Result<std::pair<size_t, Background>> SynthContext::background(size_t index, SynthReport& report) {
  const auto t0 = Clock::now();
  const size_t n = backgrounds_->count();
  for (size_t tries = 0; tries < n; ++tries, index = (index + 1) % n) {
    if (bad_backgrounds_.contains(index)) continue;
    auto bg = backgrounds_->load(index);
    const bool fits = bg && bg->pixels.cols >= options_.size && bg->pixels.rows >= options_.size;
    if (fits) {
      decode_seconds_ += since(t0);
      return std::pair{index, std::move(*bg)};
    }
    bad_backgrounds_.insert(index);
    skip(backgrounds_->file(index), bg ? "smaller than --size" : bg.error().message, report);
  }
  return fail(ErrorCode::BadInput, "no usable background left in " + backgrounds_->describe());
}

Result<std::pair<size_t, ScatteringPtr>> SynthContext::scattering(size_t index, SynthReport& report) {
  const size_t n = scattering_source_->scattering_count();
  for (size_t tries = 0; tries < n; ++tries, index = (index + 1) % n) {
    if (bad_scattering_.contains(index)) continue;
    auto t = scattering_source_->scattering(index);
    if (t) return std::pair{index, *t};
    bad_scattering_.insert(index);
    skip(t.error().message, "scattering template left out (unreadable, changed or clipped: the file field says which)",
         report);
  }
  return fail(ErrorCode::BadInput, "no readable scattering template in " + scattering_source_->describe());
}

Result<std::pair<size_t, ReflectivePtr>> SynthContext::reflective(size_t index, SynthReport& report) {
  const size_t n = reflective_source_->reflective_count();
  for (size_t tries = 0; tries < n; ++tries, index = (index + 1) % n) {
    if (bad_reflective_.contains(index)) continue;
    auto t = reflective_source_->reflective(index);
    if (t) return std::pair{index, *t};
    bad_reflective_.insert(index);
    skip(t.error().message, "unreadable reflective template", report);
  }
  return fail(ErrorCode::BadInput, "no readable reflective template in " + reflective_source_->describe());
}

Result<MadePair> SynthContext::make_pair(size_t item, SynthReport& report) {
  return make_pair(item, options_.variant, report);
}

Result<MadePair> SynthContext::make_pair(size_t item, Variant variant, SynthReport& report) {
  LayoutOptions lo{variant,
                   options_.size,
                   scattering_source_->scattering_count(),
                   reflective_source_ ? reflective_source_->reflective_count() : 0,
                   backgrounds_->count(),
                   options_.srgb};
  lo.share_radius_px = share_.px * options_.size / LayoutLaws::kReferenceSize;
  MadePair made;
  made.plan = plan_pair(lo, options_.seed, item);
  PairPlan& plan = made.plan;
  auto bg = background(plan.background, report);
  if (!bg) return std::unexpected(bg.error());
  plan.background = bg->first;
  const auto t0 = Clock::now();
  ComposeInputs in;
  in.plan = &plan;
  in.background = bg->second.pixels;
  in.background_encoding = bg->second.encoding;
  in.size = options_.size;
  in.centre = options_.centre.value_or(cv::Point2d((options_.size - 1) / 2.0, (options_.size - 1) / 2.0));
  in.keep_light_source = options_.keep_light_source;
  in.isp = options_.isp;
  nlohmann::json templates = nlohmann::json::array();
  for (auto& s : plan.sources) {
    auto t = scattering(s.scattering, report);
    if (!t) return std::unexpected(t.error());
    s.scattering = t->first;
    in.scattering.push_back(t->second);
    nlohmann::json entry = {{"kind", "scattering"},
                            {"id", t->second->id},
                            {"sha256", t->second->hash},
                            {"light_source_sha256", t->second->light_source_hash}};
    if (!t->second->origin.is_null()) entry["origin"] = t->second->origin;  // catalog:ROOT: the pair and its files
    templates.push_back(std::move(entry));
  }
  for (auto& r : plan.reflectives) {
    auto t = reflective(r.reflective, report);
    if (!t) return std::unexpected(t.error());
    r.reflective = t->first;
    in.reflective.push_back(t->second);
    nlohmann::json entry = {
        {"kind", "reflective"}, {"id", t->second->id}, {"sha256", t->second->hash}, {"source", r.source}};
    if (!t->second->origin.is_null())
      entry["origin"] = t->second->origin;  // catalog:ROOT: the pair, its ghosts and files
    templates.push_back(std::move(entry));
  }
  template_seconds_ += since(t0);
  const auto t1 = Clock::now();
  auto composed = compose_pair(in);
  if (!composed) return std::unexpected(composed.error());
  compose_seconds_ += since(t1);
  made.composed = std::move(*composed);
  made.transfer = plan.augment.transfer;
  made.meta = describe_pair(plan, made.composed);
  made.meta["item"] = item;
  made.meta["seed"] = options_.seed;
  made.meta["variant"] = to_string(variant);
  made.meta["light_source_in_gt"] = options_.keep_light_source;
  made.meta["background"] =
      std::move(bg->second.record);  // folder: the file; catalog: capture, path, sha256, encoding, exposure
  made.meta["optical_centre"] = {in.centre.x, in.centre.y};
  made.meta["templates"] = templates;
  if (variant == Variant::Mrp) {
    nlohmann::json similarity = share_.to_json();
    similarity["share_radius_output_px"] =
        std::isfinite(lo.share_radius_px) ? nlohmann::json(lo.share_radius_px) : nlohmann::json(nullptr);
    similarity["clusters"] = plan.clusters;  // source indices; one scattering template per cluster
    made.meta["similarity"] = similarity;
  }
  return made;
}

nlohmann::json SynthContext::describe_run() const {
  const auto& o = options_;
  return {{"tool", "flarerig synth"},
          {"variant", to_string(o.variant)},
          {"light_source", o.keep_light_source ? "keep" : "remove"},
          {"count", o.count},
          {"size", o.size},
          {"seed", o.seed},
          {"shard", {{"index", o.shard_index}, {"count", o.shard_count}}},
          {"backgrounds", o.backgrounds.string()},
          {"background_files", backgrounds_->count()},
          {"scattering", scattering_source_->describe()},
          {"reflective", reflective_source_ ? nlohmann::json(reflective_source_->describe()) : nlohmann::json(nullptr)},
          {"isp", o.isp},
          {"similarity", share_.to_json()},
          {"format", o.png16 ? "png16-linear" : (o.srgb ? "png8-srgb" : "png8-gamma")},
          {"layout", {"input/", "gt/", "flare/", "mask/", "meta/"}},
          {"template_warnings", warnings()}};
}

std::vector<std::string> SynthContext::warnings() const {
  std::vector<std::string> w = scattering_source_->warnings();
  if (reflective_source_ && reflective_source_.get() != scattering_source_.get())
    for (const auto& r : reflective_source_->warnings())
      if (std::find(w.begin(), w.end(), r) == w.end()) w.push_back(r);
  return w;
}

}  // namespace flarerig::synth
