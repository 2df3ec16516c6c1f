// Field-dependent PSFs: the footprint d tan(theta) on the glass, cos^4, the cat's eye; cached per pixel.
#include "daemon/optics/field_psf.h"

#include <cmath>

namespace flarerig::optics {

cv::Point2d field_tangent(cv::Point2d p, cv::Size frame, const FieldOptics& optics) {
  const double pitch = optics.pixel_pitch_mm(frame.width);
  const cv::Point2d c((frame.width - 1) / 2.0, (frame.height - 1) / 2.0);
  return (p - c) * (pitch / optics.focal_length_mm);
}

cv::Point2d footprint_shift(const LensState& lens, cv::Point2d tan_theta) {
  return tan_theta * (lens.glass.distance_mm / lens.glass.footprint_radius_mm);
}

double cos4(cv::Point2d t) {
  const double c2 = 1.0 / (1.0 + t.x * t.x + t.y * t.y);
  return c2 * c2;
}

FieldPsf::FieldPsf(LensState lens, PupilGrid grid) : lens_(std::move(lens)), grid_(grid) {
  if (!lens_.glass.field_dependent()) {
    on_axis_ = make_psf_set(lens_, grid_);
    return;
  }
  for (size_t b = 0; b < 3; ++b) layers_[b] = make_glass_layer(lens_, grid_, kBandWavelengthsNm[b]);
}

PsfSet FieldPsf::at_shift(cv::Point2d shift) const {
  if (!lens_.glass.field_dependent()) return on_axis_;
  return make_psf_set(lens_, layers_, grid_, shift);
}

PsfSet FieldPsf::at_angle(cv::Point2d tan_theta) const {
  if (!lens_.glass.field_dependent()) return on_axis_;
  PsfSet set = at_shift(footprint_shift(lens_, tan_theta));
  set.throughput *= cos4(tan_theta);
  return set;
}

const PsfSet& FieldPsf::at_pixel(cv::Point2d p, cv::Size frame, const FieldOptics& optics) {
  if (!lens_.glass.field_dependent()) return on_axis_;
  const std::pair<int, int> key(static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y)));
  auto it = cache_.find(key);
  if (it != cache_.end()) return it->second;
  return cache_
      .emplace(key, at_angle(field_tangent({static_cast<double>(key.first), static_cast<double>(key.second)}, frame,
                                           optics)))
      .first->second;
}

PsfSet make_psf_set_at_field(const LensState& lens, const PupilGrid& grid, cv::Point2d tan_theta) {
  return FieldPsf(lens, grid).at_angle(tan_theta);
}

}  // namespace flarerig::optics
