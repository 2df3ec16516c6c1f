// Linear-light composition: templates are decoded (only the part that lands in the frame), warped by
// their placement, summed, colour-shifted, blurred, offset, clipped and added to the background.
#include "daemon/synth/compose.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <opencv2/imgproc.hpp>

namespace flarerig::synth {
namespace {

constexpr double kDegree = std::numbers::pi / 180.0;
constexpr double kMaskLevel = 0.05;

// 2x3 map: template point p -> at + R(rotation) Shear(shear) S(scale) (p - from).
cv::Matx23d placement(cv::Point2d from, cv::Point2d at, double scale, double rotation_deg, double shear_deg = 0) {
  const double c = std::cos(rotation_deg * kDegree), s = std::sin(rotation_deg * kDegree),
               h = std::tan(shear_deg * kDegree);
  const cv::Matx22d a = cv::Matx22d(c, -s, s, c) * cv::Matx22d(1, h, 0, 1) * scale;
  const cv::Vec2d t = cv::Vec2d(at.x, at.y) - a * cv::Vec2d(from.x, from.y);
  return {a(0, 0), a(0, 1), t[0], a(1, 0), a(1, 1), t[1]};
}

cv::Point2d apply(const cv::Matx23d& m, cv::Point2d p) {
  return {m(0, 0) * p.x + m(0, 1) * p.y + m(0, 2), m(1, 0) * p.x + m(1, 1) * p.y + m(1, 2)};
}

// Adds gain * template (decoded to linear) warped by `m` into `dst` (size x size, CV_32FC3). Only the
// template region that can land in the frame (and inside `within`, the template's non-zero part when
// known) is decoded, and only the frame rectangle it lands on is warped.
// Returns the frame rectangle it wrote to (empty when the template missed the frame).
cv::Rect add_warped(cv::Mat& dst, const cv::Mat& tmpl, bool linear, const Transfer& transfer, const cv::Matx23d& m,
                    double gain, cv::Rect within = {}) {
  cv::Matx23d inverse;
  cv::invertAffineTransform(m, inverse);
  std::vector<cv::Point2f> corners;
  for (cv::Point2d p :
       {cv::Point2d(0, 0), cv::Point2d(dst.cols, 0), cv::Point2d(0, dst.rows), cv::Point2d(dst.cols, dst.rows)})
    corners.emplace_back(apply(inverse, p));
  cv::Rect region =
      (cv::boundingRect(corners) + cv::Size(2, 2) - cv::Point(1, 1)) & cv::Rect(0, 0, tmpl.cols, tmpl.rows);
  if (within.area() > 0) region &= within + cv::Size(2, 2) - cv::Point(1, 1);
  if (region.area() == 0) return {};
  // Where the region lands: its corners mapped forward, one pixel of margin for the interpolation.
  std::vector<cv::Point2f> landed;
  for (cv::Point2d p : {cv::Point2d(region.x, region.y), cv::Point2d(region.br().x, region.y),
                        cv::Point2d(region.x, region.br().y), cv::Point2d(region.br().x, region.br().y)})
    landed.emplace_back(apply(m, p));
  const cv::Rect roi =
      (cv::boundingRect(landed) + cv::Size(2, 2) - cv::Point(1, 1)) & cv::Rect(0, 0, dst.cols, dst.rows);
  if (roi.area() == 0) return {};
  const cv::Mat part = linear ? tmpl(region) : decode_to_linear(tmpl(region), transfer);
  cv::Matx23d shifted = m;
  shifted(0, 2) += m(0, 0) * region.x + m(0, 1) * region.y - roi.x;
  shifted(1, 2) += m(1, 0) * region.x + m(1, 1) * region.y - roi.y;
  cv::Mat warped;
  cv::warpAffine(part, warped, shifted, roi.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  cv::Mat target = dst(roi);
  cv::scaleAdd(warped, gain, target, target);
  return roi;
}

// The crop, in linear light: the one place a background's encoding matters. A display-encoded one is
// decoded with the item's transfer curve (unprocessed too under --isp); a linear one (a catalogued GT,
// scene-linear as the sensor saw it) is taken as it is — decoding it again would darken it twice.
cv::Mat prepare_background(const cv::Mat& pixels, PixelEncoding encoding, const AugmentPlan& a,
                           const Transfer& transfer, int size, cv::Point& origin) {
  origin = {static_cast<int>(std::floor(a.crop_x * (pixels.cols - size + 1))),
            static_cast<int>(std::floor(a.crop_y * (pixels.rows - size + 1)))};
  origin.x = std::min(origin.x, pixels.cols - size);
  origin.y = std::min(origin.y, pixels.rows - size);
  const cv::Mat crop = pixels(cv::Rect(origin, cv::Size(size, size)));
  cv::Mat bg;
  if (encoding == PixelEncoding::Linear)
    crop.convertTo(bg, CV_32FC3);  // a copy: the source's pixels stay as they are
  else
    bg = decode_to_linear(crop, transfer);
  if (a.flip_horizontal) cv::flip(bg, bg, 1);
  if (a.flip_vertical) cv::flip(bg, bg, 0);
  bg *= a.background_gain;
  if (a.noise_sigma > 0) {
    cv::Mat noise(bg.size(), CV_32FC3);
    cv::RNG rng(a.noise_seed);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, a.noise_sigma);
    bg += noise;
  }
  return cv::min(cv::max(bg, 0.0), 1.0);
}

// Colour shift, blur, DC offset (the flare only), clip (at white too unless the sensor clips later: ISP).
cv::Mat finish_flare(const cv::Mat& layer, const AugmentPlan& a, double offset, bool clip_white = true) {
  cv::Mat out;
  cv::multiply(layer, cv::Scalar(a.colour_gain[0], a.colour_gain[1], a.colour_gain[2]), out);
  cv::GaussianBlur(out, out, cv::Size(), a.blur_sigma, a.blur_sigma, cv::BORDER_CONSTANT);
  if (offset != 0) out += cv::Scalar::all(offset);
  out = cv::max(out, 0.0);
  return clip_white ? cv::Mat(cv::min(out, 1.0)) : out;
}

// finish_flare for a layer that is zero outside `touched`: the work is done on that rectangle plus the
// blur's reach only (the light sources cover a few hundred pixels of the frame).
cv::Mat finish_sparse(const cv::Mat& layer, cv::Rect touched, const AugmentPlan& a, bool clip_white) {
  cv::Mat out(layer.size(), layer.type(), cv::Scalar::all(0));
  if (touched.area() == 0) return out;
  const int reach = static_cast<int>(std::ceil(4 * a.blur_sigma)) + 2;
  const cv::Rect area =
      (touched + cv::Size(2 * reach, 2 * reach) - cv::Point(reach, reach)) & cv::Rect(0, 0, layer.cols, layer.rows);
  cv::Mat part;
  cv::multiply(layer(area), cv::Scalar(a.colour_gain[0], a.colour_gain[1], a.colour_gain[2]), part);
  cv::GaussianBlur(part, part, cv::Size(), a.blur_sigma, a.blur_sigma, cv::BORDER_CONSTANT | cv::BORDER_ISOLATED);
  part = cv::max(part, 0.0);
  if (clip_white) part = cv::min(part, 1.0);
  part.copyTo(out(area));
  return out;
}

double mean_luminance(const cv::Mat& linear) {
  const cv::Scalar m = cv::mean(linear);
  return 0.0722 * m[0] + 0.7152 * m[1] + 0.2126 * m[2];
}

// The camera after the sensor: e x light clipped at white, then the tone curve (once).
cv::Mat expose_and_tone(const cv::Mat& scene, double exposure) {
  const cv::Mat x = cv::min(scene * exposure, 1.0);
  cv::Mat y;
  x.convertTo(y, -1, -2.0, 3.0);  // 3 - 2x
  return x.mul(x).mul(y);         // smoothstep (tone_curve in synth_types.h)
}

void place_reflective(ComposedPair& out, const ReflectivePlan& r, const ReflectiveTemplate& t, const SourcePlan& s,
                      cv::Point2d c, const Transfer& transfer) {
  cv::Point2d toward = c - s.at;  // from the source through the centre
  const double distance = cv::norm(toward);
  const cv::Point2d u = distance > 1e-9 ? toward / distance : cv::Point2d(1, 0);
  const double line_deg = std::atan2(u.y, u.x) / kDegree, axis_deg = std::atan2(t.axis.y, t.axis.x) / kDegree;
  if (r.centrosymmetric && !t.ghosts.empty()) {
    // The ghost model's own ratios: every ghost at c + k (c - s), whatever the source's distance.
    for (size_t g = 0; g < t.ghosts.size(); ++g) {
      const GhostSprite& sprite = t.ghosts[g];
      const cv::Point2d at = c + sprite.k * (c - s.at);
      const cv::Point2d mid((sprite.patch.cols - 1) / 2.0, (sprite.patch.rows - 1) / 2.0);
      add_warped(out.reflective, sprite.patch, true, transfer, placement(mid, at, r.scale, line_deg - axis_deg),
                 s.intensity);
      out.ghosts.push_back({r.source, at, sprite.k, true, t.id});
    }
    return;
  }
  const cv::Matx23d m = r.centrosymmetric
                            ? placement(t.anchor, c + r.anchor_k * (c - s.at), r.scale, line_deg - axis_deg)
                            : placement(t.anchor, r.anchor_at, r.scale, r.rotation_deg);
  add_warped(out.reflective, t.image, t.linear, transfer, m, s.intensity);
  for (const auto& centre : t.ghost_centres) {
    const cv::Point2d at = apply(m, centre);
    const double k = distance > 1e-9 ? (at - c).dot(u) / distance : 0;
    out.ghosts.push_back({r.source, at, k, r.centrosymmetric, t.id});
  }
}

}  // namespace

Result<ComposedPair> compose_pair(const ComposeInputs& in) {
  const PairPlan& plan = *in.plan;
  const AugmentPlan& a = plan.augment;
  if (in.background.cols < in.size || in.background.rows < in.size)
    return fail(ErrorCode::BadInput, "background smaller than --size " + std::to_string(in.size));
  if (in.scattering.size() != plan.sources.size() || in.reflective.size() != plan.reflectives.size())
    return fail(ErrorCode::Internal, "compose: templates do not match the plan");
  ComposedPair out;
  Transfer background_transfer = a.transfer;
  background_transfer.unprocess = in.isp;
  out.background =
      prepare_background(in.background, in.background_encoding, a, background_transfer, in.size, out.crop_origin);
  const cv::Size frame(in.size, in.size);
  out.scattering = cv::Mat(frame, CV_32FC3, cv::Scalar::all(0));
  out.light_source = out.scattering.clone();
  out.reflective = out.scattering.clone();
  cv::Rect light_touched;  // where the light sources landed (their layer is zero elsewhere)
  for (size_t i = 0; i < plan.sources.size(); ++i) {
    const SourcePlan& s = plan.sources[i];
    const ScatteringTemplate& t = *in.scattering[i];
    const cv::Matx23d m = placement(t.source_at, s.at, s.scale, s.rotation_deg, s.shear_deg);
    add_warped(out.scattering, t.compound, t.linear, a.transfer, m, s.intensity);
    light_touched |= add_warped(out.light_source, t.light_source, t.linear, a.transfer, m, s.intensity, t.light_bounds);
    out.sources.push_back({s.at, t.source_radius * s.scale, s.intensity});
  }
  for (size_t i = 0; i < plan.reflectives.size(); ++i) {
    const ReflectivePlan& r = plan.reflectives[i];
    place_reflective(out, r, *in.reflective[i], plan.sources[r.source], in.centre, a.transfer);
  }
  if (in.isp) {
    apply_isp(out, finish_flare(out.scattering + out.reflective, a, a.dc_offset, false),
              finish_sparse(out.light_source, light_touched, a, false), in.keep_light_source);
    return out;
  }
  out.flare = finish_flare(out.scattering + out.reflective, a, a.dc_offset);
  const cv::Mat light = finish_sparse(out.light_source, light_touched, a, true);
  out.input = cv::min(out.background + out.flare, 1.0);
  out.gt = in.keep_light_source ? cv::Mat(cv::min(out.background + light, 1.0)) : out.background.clone();
  cv::Mat y;
  cv::transform(light, y, cv::Matx13f(0.0722f, 0.7152f, 0.2126f));
  out.mask = y > kMaskLevel;
  return out;
}

void apply_isp(ComposedPair& out, const cv::Mat& flare, const cv::Mat& light, bool keep_light_source) {
  const cv::Mat scene = out.background + flare;
  IspRecord& r = out.isp;
  r.applied = true;
  r.metered_background = mean_luminance(cv::min(out.background, 1.0));
  r.metered_with_flare = mean_luminance(cv::min(scene, 1.0));
  r.exposure = std::clamp(
      std::max(r.metered_background, IspLaws::kDarkMean) / std::max(r.metered_with_flare, IspLaws::kDarkMean),
      IspLaws::kMinExposure, 1.0);
  out.input = expose_and_tone(scene, r.exposure);
  const cv::Mat background = expose_and_tone(out.background, r.exposure);
  out.gt = keep_light_source ? expose_and_tone(out.background + light, r.exposure) : background.clone();
  out.flare = cv::max(out.input - background, 0.0);  // what the lens added, as the camera's output shows it
  out.background = background;
  cv::Mat y;
  cv::transform(light, y, cv::Matx13f(0.0722f, 0.7152f, 0.2126f));
  out.mask = y > kMaskLevel;
}

nlohmann::json describe_pair(const PairPlan& plan, const ComposedPair& pair) {
  using nlohmann::json;
  json sources = json::array(), ghosts = json::array(), reflectives = json::array();
  for (size_t i = 0; i < plan.sources.size(); ++i) {
    const auto& s = plan.sources[i];
    const auto& r = pair.sources[i];
    sources.push_back(
        {{"x", r.at.x},
         {"y", r.at.y},
         {"radius", r.radius},
         {"intensity", r.intensity},
         {"relative_size", s.relative_size},
         {"affine", {{"scale", s.affine_scale}, {"rotation_deg", s.rotation_deg}, {"shear_deg", s.shear_deg}}},
         {"template_scale", s.scale},
         {"cluster", s.cluster}});
  }
  for (const auto& g : pair.ghosts)
    ghosts.push_back({{"source", g.source},
                      {"x", g.at.x},
                      {"y", g.at.y},
                      {"k", g.centrosymmetric ? json(g.k) : json(nullptr)},
                      {"centrosymmetric", g.centrosymmetric},
                      {"template", g.template_id}});
  for (const auto& r : plan.reflectives)
    reflectives.push_back({{"source", r.source},
                           {"centrosymmetric", r.centrosymmetric},
                           {"scale", r.scale},
                           {"anchor_k", r.centrosymmetric ? json(r.anchor_k) : json(nullptr)},
                           {"anchor_at", r.centrosymmetric ? json(nullptr) : json{r.anchor_at.x, r.anchor_at.y}},
                           {"rotation_deg", r.centrosymmetric ? json(nullptr) : json(r.rotation_deg)}});
  return {{"light_sources", sources},
          {"ghosts", ghosts},
          {"reflective_placements", reflectives},
          {"background_crop", {pair.crop_origin.x, pair.crop_origin.y}},
          {"augmentation", augment_json(plan.augment)},
          {"isp", pair.isp.applied ? json{{"exposure", pair.isp.exposure},
                                          {"metered_background", pair.isp.metered_background},
                                          {"metered_with_flare", pair.isp.metered_with_flare},
                                          {"tone_curve", "smoothstep 3x^2-2x^3, after the addition"},
                                          {"min_exposure", IspLaws::kMinExposure},
                                          {"dark_mean", IspLaws::kDarkMean}}
                                   : json(nullptr)}};
}

}  // namespace flarerig::synth
