#include "daemon/synth/catalog_ghosts.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace flarerig::synth {
namespace {

constexpr double kReachRadii = 2.0;  // a sprite reaches this many ghost radii from its centre
constexpr double kFadeFrom = 0.75;   // fraction of the reach where the sprite's edge starts to fade

// The ghost at `g` in the template's frame: sprite pixel q shows the layer at g + (q.x - m) u + (q.y - m) v,
// less the sprite's sky (the scattering flare's smooth tail under the ghost), without the pixels nearer
// another ghost than this one, faded out towards its edge so no square is cut into the output.
cv::Mat sprite_of(const cv::Mat& added, cv::Point2d g, cv::Point2d u, cv::Point2d v, int half,
                  const std::vector<cv::Point2d>& neighbours) {
  const int side = 2 * half + 1;
  const double m = half;
  const cv::Matx23d to_frame(u.x, v.x, g.x - (u.x + v.x) * m, u.y, v.y, g.y - (u.y + v.y) * m);
  cv::Mat patch;
  cv::warpAffine(added, patch, to_frame, cv::Size(side, side), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                 cv::BORDER_CONSTANT, cv::Scalar::all(0));
  // The sky under the ghost is the scattering flare's tail, a gradient towards the source: a plane fitted
  // (least squares) to the ring outside the ghost, per band, is taken out.
  std::vector<cv::Point> ring;
  for (int y = 0; y < side; ++y)
    for (int x = 0; x < side; ++x)
      if (std::hypot(x - m, y - m) / half >= kFadeFrom && std::hypot(x - m, y - m) / half <= 1.0)
        ring.emplace_back(x, y);
  cv::Mat a(static_cast<int>(ring.size()), 3, CV_64F);
  for (int i = 0; i < a.rows; ++i) {
    a.at<double>(i, 0) = 1;
    a.at<double>(i, 1) = ring[static_cast<size_t>(i)].x - m;
    a.at<double>(i, 2) = ring[static_cast<size_t>(i)].y - m;
  }
  std::vector<cv::Mat> bands(3);
  cv::split(patch, bands);
  for (auto& b : bands) {
    cv::Mat values(a.rows, 1, CV_64F), plane;
    for (int i = 0; i < a.rows; ++i) values.at<double>(i) = b.at<float>(ring[static_cast<size_t>(i)]);
    if (!cv::solve(a, values, plane, cv::DECOMP_SVD)) continue;
    for (int y = 0; y < side; ++y) {
      float* row = b.ptr<float>(y);
      for (int x = 0; x < side; ++x)
        row[x] = std::max(0.0f, row[x] - static_cast<float>(plane.at<double>(0) + plane.at<double>(1) * (x - m) +
                                                            plane.at<double>(2) * (y - m)));
    }
  }
  cv::merge(bands, patch);
  for (int y = 0; y < side; ++y) {
    auto* row = patch.ptr<cv::Vec3f>(y);
    for (int x = 0; x < side; ++x) {
      const double r = std::hypot(x - m, y - m) / half;
      double fade = r <= kFadeFrom ? 1.0
                    : r >= 1.0     ? 0.0
                                   : 0.5 * (1 + std::cos(CV_PI * (r - kFadeFrom) / (1 - kFadeFrom)));
      const cv::Point2d p = g + (x - m) * u + (y - m) * v;  // where this pixel is in the frame
      const double mine = cv::norm(p - g);
      for (const auto& n : neighbours)
        if (cv::norm(n - g) > 1e-6 && cv::norm(p - n) < mine) fade = 0;
      row[x] *= static_cast<float>(fade);
    }
  }
  return patch;
}

}  // namespace

Result<ReflectivePtr> reflective_from_ghosts(const std::vector<const CatalogGhost*>& ghosts,
                                             const std::vector<cv::Point2d>& neighbours, const cv::Mat& layer) {
  const CatalogGhost& first = *ghosts.front();
  const cv::Point2d c(first.centre_x, first.centre_y), s(first.source_x, first.source_y);
  const double distance = cv::norm(c - s);
  if (distance < 1)
    return fail(ErrorCode::BadInput, "capture " + std::to_string(first.capture_id) + ": light source " +
                                         std::to_string(first.source_idx) +
                                         " sits on the optical centre: its ghosts have no line");
  const cv::Point2d u = (c - s) / distance, v(-u.y, u.x);
  // The strip: the ghosts where they were, in the template's frame (x along u from the centre, y along v).
  struct Placed {
    cv::Point2d at;
    int half;
    double k;
  };
  std::vector<Placed> placed;
  double reach_x = 0, reach_y = 0;
  for (const auto* g : ghosts) {
    const cv::Point2d d = cv::Point2d(g->x_px, g->y_px) - c;
    const int half = std::max(4, static_cast<int>(std::ceil(kReachRadii * g->radius_px)) + 2);
    placed.push_back({{d.dot(u), d.dot(v)}, half, g->k});
    reach_x = std::max(reach_x, std::abs(d.dot(u)) + half);
    reach_y = std::max(reach_y, std::abs(d.dot(v)) + half);
  }
  const int hx = static_cast<int>(std::ceil(reach_x)) + 1, hy = static_cast<int>(std::ceil(reach_y)) + 1;
  auto t = std::make_shared<ReflectiveTemplate>();
  t->image = cv::Mat(2 * hy + 1, 2 * hx + 1, CV_32FC3, cv::Scalar::all(0));
  t->linear = true;
  t->anchor = {static_cast<double>(hx), static_cast<double>(hy)};
  t->axis = {1, 0};
  nlohmann::json listed = nlohmann::json::array();
  for (size_t i = 0; i < ghosts.size(); ++i) {
    const CatalogGhost& g = *ghosts[i];
    const Placed& p = placed[i];
    cv::Mat sprite = sprite_of(layer, {g.x_px, g.y_px}, u, v, p.half, neighbours);
    const cv::Point corner(static_cast<int>(std::lround(t->anchor.x + p.at.x)) - p.half,
                           static_cast<int>(std::lround(t->anchor.y + p.at.y)) - p.half);
    const cv::Rect where(corner, sprite.size());
    const cv::Rect inside = where & cv::Rect(0, 0, t->image.cols, t->image.rows);
    t->image(inside) += sprite(cv::Rect(inside.tl() - where.tl(), inside.size()));
    t->ghosts.push_back({g.k, sprite});
    t->ghost_centres.push_back(cv::Point2d(corner.x + p.half, corner.y + p.half));
    listed.push_back({{"idx", g.ghost_idx},
                      {"x_px", g.x_px},
                      {"y_px", g.y_px},
                      {"radius_px", g.radius_px},
                      {"k", g.k},
                      {"line_distance_px", g.line_distance_px}});
  }
  t->id =
      "catalog:capture:" + std::to_string(first.capture_id) + ":source:" + std::to_string(first.source_idx) + ":ghosts";
  t->hash = first.sha256;
  t->origin = {{"capture_id", first.capture_id},
               {"mode", first.mode},
               {"path", first.path},
               {"sha256", first.sha256},
               {"light_source_idx", first.source_idx},
               {"centre", {first.centre_x, first.centre_y}},
               {"source", {first.source_x, first.source_y}},
               {"ghosts", listed}};
  if (first.mode == "pair")
    t->origin["pair"] = {{"pair_id", first.pair_id}, {"gt", {{"path", first.gt_path}, {"sha256", first.gt_sha256}}}};
  return ReflectivePtr(t);
}

}  // namespace flarerig::synth
