// The sim's city frames with known ghosts, and the scorer shared by the tests and the bench.
#include "tests/support/ghost_frames.h"

#include <cmath>
#include <random>

#include <opencv2/imgproc.hpp>

#include "mocks/sim/multiview_ghosts.h"
#include "daemon/optics/pupil_psf.h"
#include "daemon/optics/renderer.h"
#include "daemon/optics/sensor.h"

namespace flarerig::testing {
namespace {

const ExposureSettings kSettings{400, 0.25, 8.0, 35.0, "daylight"};  // one radiance unit = white

double luminance(const cv::Vec3d& bgr) { return 0.0722 * bgr[0] + 0.7152 * bgr[1] + 0.2126 * bgr[2]; }

bool inside(cv::Point2d p, cv::Size size, double margin) {
  return p.x >= margin && p.y >= margin && p.x <= size.width - 1 - margin && p.y <= size.height - 1 - margin;
}

}  // namespace

KnownFrame make_sim_ghost_scene(const SimGhostSceneSpec& spec) {
  std::mt19937_64 rng(spec.seed * 7919 + 3);
  auto uni = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  optics::SceneOptions so;
  so.seed = spec.seed;
  so.light_sources = spec.sources;
  so.source_flux = 6e4;
  so.repetitive_facade = spec.textured;
  so.facade_texture = spec.textured;
  optics::SimWorld world = optics::make_night_scene(so);
  world.ghost_centre_offset = spec.decentre;
  world.lens = *optics::lens_preset("clean", spec.seed);
  const cv::Size size = world.size();
  const cv::Point2d c = world.ghost_centre();
  // Sources: anywhere in the upper 3/4 of the frame, at least 60 px from each other and from the centre;
  // with near_collinear, sources 0 and 1 within 0.5-1.2 degrees of one line through c (same side or
  // opposite sides).
  size_t placed = 0;
  if (spec.near_collinear && world.sources.size() >= 2)
    for (int attempt = 0; attempt < 500; ++attempt) {
      const double a = uni(0, 2 * CV_PI), off = uni(0.5, 1.2) * CV_PI / 180 * (uni(0, 1) < 0.5 ? -1 : 1);
      const cv::Point2d u(std::cos(a), std::sin(a)), v(std::cos(a + off), std::sin(a + off));
      const cv::Point2d p0 = c + uni(140, 220) * u, p1 = c + (uni(0, 1) < 0.5 ? uni(280, 380) : -uni(160, 260)) * v;
      if (!inside(p0, size, 30) || !inside(p1, size, 30)) continue;
      world.sources[0].x = p0.x, world.sources[0].y = p0.y;
      world.sources[1].x = p1.x, world.sources[1].y = p1.y;
      placed = 2;
      break;
    }
  for (size_t i = placed; i < world.sources.size(); ++i)
    for (int attempt = 0; attempt < 200; ++attempt) {
      const cv::Point2d p(uni(0.06, 0.94) * size.width, uni(0.08, 0.78) * size.height);
      bool ok = cv::norm(p - c) > 60;
      for (size_t j = 0; j < i && ok; ++j) ok = cv::norm(p - cv::Point2d(world.sources[j].x, world.sources[j].y)) > 60;
      if (!ok) continue;
      world.sources[i].x = p.x, world.sources[i].y = p.y;
      break;
    }
  for (auto& s : world.sources)
    s.flux *= 6e4 / luminance(s.flux) * std::pow(10.0, uni(-0.25, 0.25));  // about one luminance flux, any colour
  // Three ghost families: k ~0.55 (greenish), ~1.1 (large, magenta), ~-0.25 (small, the source's side).
  world.ghosts = optics::default_ghosts();
  world.ghosts[0].k = uni(0.42, 0.68);
  world.ghosts[1].k = uni(0.95, 1.25);
  world.ghosts[2].k = uni(-0.34, -0.18);
  for (auto& g : world.ghosts) {
    g.radius_px *= uni(0.85, 1.2);
    const double level = spec.ghost_level * std::exp(uni(std::log(0.6), std::log(1.6)));
    g.fraction = level * CV_PI * g.radius_px * g.radius_px / (6e4 * luminance(g.tint));
  }
  const optics::PsfSet psf = optics::make_psf_set(world.lens, {});
  KnownFrame f;
  f.image = optics::expose(optics::render_splat(world, psf, {}), kSettings, {}, spec.seed * 7 + 1);
  optics::SimWorld bare = world;
  bare.ghosts.clear();
  f.ghost_free = optics::expose(optics::render_splat(bare, psf, {}), kSettings, {}, spec.seed * 7 + 2);
  f.centre = c;
  for (const auto& s : world.sources) f.sources.push_back({s.x, s.y});
  for (const auto& t : sim::ghost_truth(world))
    f.ghosts.push_back({t.at, t.source, t.k, t.radius_px, t.radiance, t.visible});
  return f;
}

KnownFrame known_frame_of(const independent::GhostFrame& g) {
  KnownFrame f;
  cv::cvtColor(g.flare, f.image, cv::COLOR_RGB2BGR);
  if (!g.gt.empty()) cv::cvtColor(g.gt, f.ghost_free, cv::COLOR_RGB2BGR);
  f.centre = g.centre;
  f.sources = g.sources;
  const cv::Size size = g.flare.size();
  for (const auto& t : g.ghosts) {
    KnownGhost k{t.pos, t.source, t.k, t.radius, t.peak, inside(t.pos, size, t.radius)};
    for (const auto& s : g.sources)
      if (cv::norm(t.pos - s) < t.radius + 12) k.visible = false;
    for (const auto& o : g.ghosts)
      if (&o != &t && cv::norm(t.pos - o.pos) < t.radius + o.radius) k.visible = false;
    f.ghosts.push_back(k);
  }
  return f;
}

independent::GhostFrameSpec independent_spec(std::uint64_t seed, int sources, bool near_collinear, double ghost_level,
                                             cv::Point2d decentre, bool with_gt) {
  const cv::Point2d c = cv::Point2d(511.5, 341.0) + decentre;
  independent::GhostFrameSpec spec =
      near_collinear ? independent::collinear_sources_spec(seed, 1.0, 180, 330, c) : independent::GhostFrameSpec{};
  spec.seed = seed;
  spec.centre = c;
  spec.ghost_level = ghost_level;
  spec.with_gt = with_gt;
  std::mt19937_64 rng(seed * 104729 + 11);
  auto uni = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  if (!near_collinear) spec.sources.clear();
  while (static_cast<int>(spec.sources.size()) < sources) {
    const cv::Point2d p(uni(0.06, 0.94) * spec.width, uni(0.08, 0.78) * spec.height);
    bool ok = cv::norm(p - c) > 60;
    for (const auto& s : spec.sources) ok = ok && cv::norm(p - s) > 60;
    if (ok) spec.sources.push_back(p);
  }
  spec.sources.resize(static_cast<size_t>(sources));
  return spec;
}

GhostScore score_ghosts(const KnownFrame& truth, const GhostAnalysis& a, double scale) {
  GhostScore s;
  s.ms = a.elapsed_ms;
  s.weak = a.fit.weak;
  s.point = a.fit.constraint == CentreConstraint::Point;
  if (s.point) {
    s.centre_error_px = cv::norm(a.fit.centre * (1.0 / scale) - truth.centre);
    s.centre_sigma_px = a.fit.centre_sigma_px / scale;
  }
  std::vector<int> detected_of(truth.sources.size(), -1);
  for (size_t i = 0; i < truth.sources.size(); ++i) {
    double best = 4;
    for (size_t d = 0; d < a.sources.size(); ++d) {
      const double dist =
          std::hypot(a.sources[d].x_px / scale - truth.sources[i].x, a.sources[d].y_px / scale - truth.sources[i].y);
      if (dist < best) best = dist, detected_of[i] = static_cast<int>(d);
    }
  }
  auto matches = [&](const KnownGhost& t, const GhostAssignment& g) {
    const auto& c = a.candidates[static_cast<size_t>(g.candidate)];
    return std::hypot(c.x_px / scale - t.at.x, c.y_px / scale - t.at.y) <= std::max(3.0, 0.3 * t.radius_px) &&
           g.source == detected_of[static_cast<size_t>(t.source)];
  };
  for (const auto& t : truth.ghosts) {
    if (!t.visible || t.level < 0.003) continue;
    const bool bright = t.level >= 0.01;
    (bright ? s.known_bright : s.known_faint)++;
    for (const auto& g : a.fit.ghosts)
      if (matches(t, g)) {
        (bright ? s.found_bright : s.found_faint)++;
        break;
      }
  }
  for (const auto& g : a.fit.ghosts) {
    ++s.reported;
    for (const auto& t : truth.ghosts)
      if (matches(t, g)) {
        ++s.correct;
        break;
      }
  }
  return s;
}

}  // namespace flarerig::testing
