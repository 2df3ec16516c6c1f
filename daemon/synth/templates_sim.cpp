// Templates from the project's physics: scattering = a small source disc through the pupil PSF of a
// degraded lens (daemon/optics/pupil_psf), reflective = the sim's ghost model (tinted blurred discs at ratios k).
#include <algorithm>
#include <array>
#include <cmath>
#include <string_view>

#include <opencv2/imgproc.hpp>

#include "daemon/synth/synth_types.h"
#include "daemon/synth/templates.h"
#include "drivers/core/sha256.h"
#include "daemon/optics/pupil_psf.h"
#include "daemon/optics/renderer.h"

namespace flarerig::synth {
namespace {

constexpr std::array<const char*, 5> kLenses = {"oil", "fingerprint", "dust", "scratch", "heavy"};
constexpr size_t kScatteringTemplates = 10, kReflectiveTemplates = 8;
constexpr int kPsfGrid = 384;
constexpr double kSourceRadiusPx = 2.5;
constexpr int kStripWidth = 1024, kStripHeight = 128;
constexpr double kStripReferenceDistance = 500;  // the strip shows the ghosts of a source this far from the centre
const cv::Point2d kStripCentre{250, 64};

std::string pixel_hash(const cv::Mat& m) {
  const cv::Mat c = m.isContinuous() ? m : m.clone();
  return sha256_hex(std::string_view(reinterpret_cast<const char*>(c.data), mat_bytes(c)));
}

cv::Mat soft_disc(int side, cv::Point2d centre, double radius) {
  cv::Mat disc(side, side, CV_32F);
  for (int y = 0; y < side; ++y)
    for (int x = 0; x < side; ++x)
      disc.at<float>(y, x) =
          static_cast<float>(std::clamp(radius + 0.5 - std::hypot(x - centre.x, y - centre.y), 0.0, 1.0));
  return disc;
}

Result<ScatteringPtr> render_scattering(size_t index) {
  const std::string lens_name = kLenses[index % kLenses.size()];
  const std::uint64_t seed = 1 + index / kLenses.size();
  auto lens = optics::lens_preset(lens_name, seed);
  if (!lens) return std::unexpected(lens.error());
  const optics::PsfSet psf = optics::make_psf_set(*lens, {kPsfGrid, 2.0});
  const int n = kPsfGrid;
  const cv::Point2d centre(n / 2, n / 2);
  cv::Mat disc = soft_disc(n, centre, kSourceRadiusPx);
  disc /= cv::sum(disc)[0];
  std::vector<cv::Mat> flare(3), light(3);
  cv::Mat light_band;
  cv::GaussianBlur(disc, light_band, cv::Size(), 0.7);
  for (int b = 0; b < 3; ++b) {
    flare[static_cast<size_t>(b)] = cv::max(optics::fft_convolve(disc, psf.band[static_cast<size_t>(b)]), 0.0);
    light[static_cast<size_t>(b)] = light_band.clone();
  }
  cv::Mat compound, light_source;
  cv::merge(flare, compound);
  cv::merge(light, light_source);
  // Flux: the glare 8-40 px from the source averages 0.03 of white (the core is far above white, as a lamp is).
  cv::Mat ring = soft_disc(n, centre, 40) - soft_disc(n, centre, 8);
  cv::Mat y;
  cv::transform(compound, y, cv::Matx13f(0.0722f, 0.7152f, 0.2126f));
  const double glare = cv::mean(y, ring > 0.5)[0];
  const double flux = 0.03 / std::max(glare, 1e-12);
  auto t = std::make_shared<ScatteringTemplate>();
  t->compound = compound * flux;
  t->light_source = light_source * flux;
  t->light_bounds = nonzero_bounds(t->light_source);
  t->linear = true;
  t->id = "sim:scattering:" + lens_name + ":" + std::to_string(seed);
  t->hash = pixel_hash(t->compound);
  t->light_source_hash = pixel_hash(t->light_source);
  t->source_at = centre;
  t->source_radius = kSourceRadiusPx;
  return ScatteringPtr(t);
}

// A ghost: soft disc of radius r blurred by sigma, tinted, peak `level` of white.
cv::Mat ghost_patch(double radius, double blur, cv::Vec3d tint, double level) {
  const int half = static_cast<int>(std::ceil(radius + 3 * blur)) + 2;
  cv::Mat disc = soft_disc(2 * half + 1, {double(half), double(half)}, radius);
  cv::GaussianBlur(disc, disc, cv::Size(), blur, blur, cv::BORDER_CONSTANT);
  double peak = 0;
  cv::minMaxLoc(disc, nullptr, &peak);
  std::vector<cv::Mat> bands(3);
  for (int b = 0; b < 3; ++b) bands[static_cast<size_t>(b)] = disc * (level * tint[b] / std::max(peak, 1e-12));
  cv::Mat patch;
  cv::merge(bands, patch);
  return patch;
}

ReflectivePtr render_reflective(size_t index) {
  ItemRandom rng(0x5EEDull, index);
  auto t = std::make_shared<ReflectiveTemplate>();
  t->image = cv::Mat(kStripHeight, kStripWidth, CV_32FC3, cv::Scalar::all(0));
  t->linear = true;
  t->anchor = kStripCentre;
  t->axis = {1, 0};
  const int count = rng.integer(3, 5);
  std::vector<std::pair<double, double>> taken;  // (k, reach in px)
  for (int tries = 0; static_cast<int>(t->ghosts.size()) < count && tries < 200; ++tries) {
    const double k = rng.uniform(-0.35, 1.3), radius = rng.log_uniform(5, 28), blur = rng.uniform(1, 3.5);
    const double reach = radius + 3 * blur;
    const bool clear = std::all_of(taken.begin(), taken.end(), [&](const auto& o) {
      return std::abs(o.first - k) * kStripReferenceDistance > o.second + reach + 4;
    });
    if (!clear || std::abs(k) * kStripReferenceDistance < reach + 12) continue;  // not on the source itself
    const cv::Vec3d tint(rng.uniform(0.4, 1.0), rng.uniform(0.4, 1.0), rng.uniform(0.4, 1.0));
    cv::Mat patch = ghost_patch(radius, blur, tint, rng.uniform(0.04, 0.25));
    const cv::Point2d at = kStripCentre + cv::Point2d(k * kStripReferenceDistance, 0);
    const cv::Rect where(static_cast<int>(at.x) - patch.cols / 2, static_cast<int>(at.y) - patch.rows / 2, patch.cols,
                         patch.rows);
    const cv::Rect clipped = where & cv::Rect(0, 0, kStripWidth, kStripHeight);
    t->image(clipped) += patch(cv::Rect(clipped.tl() - where.tl(), clipped.size()));
    t->ghosts.push_back({k, patch});
    t->ghost_centres.push_back(cv::Point2d(where.x + patch.cols / 2, where.y + patch.rows / 2));
    taken.emplace_back(k, reach);
  }
  t->id = "sim:reflective:" + std::to_string(index);
  t->hash = pixel_hash(t->image);
  return t;
}

class SimSource final : public TemplateSource {
 public:
  explicit SimSource(size_t budget) : scattering_cache_(budget / 2), reflective_cache_(budget / 2) {}
  std::string describe() const override { return "sim"; }
  size_t scattering_count() const override { return kScatteringTemplates; }
  size_t reflective_count() const override { return kReflectiveTemplates; }
  Result<ScatteringPtr> scattering(size_t i) override {
    const std::string key = std::to_string(i);
    if (auto hit = scattering_cache_.find(key)) return hit;
    auto t = render_scattering(i);
    if (!t) return t;
    scattering_cache_.insert(key, *t, mat_bytes((*t)->compound) * 2);
    return t;
  }
  Result<ReflectivePtr> reflective(size_t i) override {
    const std::string key = std::to_string(i);
    if (auto hit = reflective_cache_.find(key)) return hit;
    ReflectivePtr t = render_reflective(i);
    reflective_cache_.insert(key, t, mat_bytes(t->image) * 2);
    return t;
  }

 private:
  TemplateCache<ScatteringTemplate> scattering_cache_;
  TemplateCache<ReflectiveTemplate> reflective_cache_;
};

}  // namespace

std::unique_ptr<TemplateSource> make_sim_template_source(size_t cache_bytes) {
  return std::make_unique<SimSource>(cache_bytes);
}

}  // namespace flarerig::synth
