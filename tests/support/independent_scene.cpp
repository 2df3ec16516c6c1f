// The independent generator's analytic scene: rendering at any rigid motion, and the night city.
#include <algorithm>
#include <cmath>

#include "tests/support/independent_detail.h"

namespace flarerig::independent::detail {
namespace {

constexpr double kFullWell = 12000.0;  // electrons at 1.0, to write radiances in e- at light_scale 1
double uni(std::mt19937_64& g, double a, double b) { return std::uniform_real_distribution<double>(a, b)(g); }
Rgb e(double r, double g, double b, double light) {
  return {r * light / kFullWell, g * light / kFullWell, b * light / kFullWell};
}

// Texture of n cosines with wavelengths in [lmin, lmax] px, RMS ~ amp, attenuated by the edge Gaussian's MTF.
std::vector<Wave> make_texture(std::mt19937_64& g, int n, double lmin, double lmax, double amp, double sigma) {
  std::vector<Wave> waves;
  for (int i = 0; i < n; ++i) {
    double lambda = std::exp(uni(g, std::log(lmin), std::log(lmax)));
    double th = uni(g, 0, CV_PI), k = 2 * CV_PI / lambda;
    double mtf = std::exp(-0.5 * sigma * sigma * k * k);
    waves.push_back({k * std::cos(th), k * std::sin(th), uni(g, 0, 2 * CV_PI), amp * std::sqrt(2.0 / n) * mtf});
  }
  return waves;
}

}  // namespace

cv::Point2d Motion::forward(cv::Point2d q) const {
  double c = std::cos(rot_rad), s = std::sin(rot_rad), x = q.x - cx, y = q.y - cy;
  return {c * x - s * y + cx + tx, s * x + c * y + cy + ty};
}
cv::Point2d Motion::inverse(cv::Point2d p) const {
  double c = std::cos(rot_rad), s = std::sin(rot_rad), x = p.x - cx - tx, y = p.y - cy - ty;
  return {c * x + s * y + cx, -s * x + c * y + cy};
}

std::vector<Blob> moved_sources(const Scene& scene, const Motion& m) {
  std::vector<Blob> out;
  for (const Blob& b : scene.blobs)
    if (b.source) {
      Blob moved = b;
      cv::Point2d p = m.forward({b.cx, b.cy});
      moved.cx = p.x, moved.cy = p.y;
      out.push_back(moved);
    }
  return out;
}

void add_blobs(cv::Mat& out, const std::vector<Blob>& blobs, double scale, int deriv) {
  for (const Blob& b : blobs) {
    double peak = std::max({b.rgb[0], b.rgb[1], b.rgb[2]}) * std::abs(scale);
    if (!(peak > 1e-8)) continue;
    double r = b.sigma * std::sqrt(2 * std::log(peak / 1e-8));
    for (int y = std::max(0, int(b.cy - r)); y <= std::min(out.rows - 1, int(b.cy + r) + 1); ++y)
      for (int x = std::max(0, int(b.cx - r)); x <= std::min(out.cols - 1, int(b.cx + r) + 1); ++x) {
        double g = scale * std::exp(-((x - b.cx) * (x - b.cx) + (y - b.cy) * (y - b.cy)) / (2 * b.sigma * b.sigma));
        if (deriv) g *= -((deriv == 1 ? x - b.cx : y - b.cy)) / (b.sigma * b.sigma);
        auto& px = out.at<cv::Vec3d>(y, x);
        for (int c = 0; c < 3; ++c) px[c] += b.rgb[c] * g;
      }
  }
}

cv::Mat render(const Scene& sc, const Motion& m, bool with_sources, cv::Mat* ddx, cv::Mat* ddy) {
  const bool grad = ddx && ddy;
  cv::Mat out(sc.height, sc.width, CV_64FC3), gx, gy;
  if (grad) gx = cv::Mat::zeros(out.size(), CV_64FC3), gy = cv::Mat::zeros(out.size(), CV_64FC3);
  // q = inverse(p) is affine: dq/dpx = (cr, -sr), dq/dpy = (sr, cr).
  const double cr = std::cos(m.rot_rad), sr = std::sin(m.rot_rad);
  for (int y = 0; y < sc.height; ++y)
    for (int x = 0; x < sc.width; ++x) {
      const double qy = m.inverse({double(x), double(y)}).y / sc.horizon_y;
      const double t = std::clamp(qy, 0.0, 1.0), dt = (qy > 0 && qy < 1) ? 2 * qy / sc.horizon_y : 0.0;
      auto& px = out.at<cv::Vec3d>(y, x);
      for (int c = 0; c < 3; ++c) {
        const double d = sc.sky_horizon[c] - sc.sky_top[c];
        px[c] = sc.sky_top[c] + d * t * t;
        if (grad) gx.at<cv::Vec3d>(y, x)[c] = d * dt * -sr, gy.at<cv::Vec3d>(y, x)[c] = d * dt * cr;
      }
    }
  auto moved_blobs = [&](bool under) {
    std::vector<Blob> moved;
    for (const Blob& b : sc.blobs) {
      if ((b.source && !with_sources) || b.under != under) continue;
      Blob mb = b;
      const cv::Point2d p = m.forward({b.cx, b.cy});
      mb.cx = p.x, mb.cy = p.y;
      moved.push_back(mb);
    }
    return moved;
  };
  {
    const std::vector<Blob> under = moved_blobs(true);
    add_blobs(out, under, 1.0);
    if (grad) add_blobs(gx, under, 1.0, 1), add_blobs(gy, under, 1.0, 2);
  }
  const double s = sc.edge_sigma, pad = 6 * s, ks = 1.0 / (s * std::sqrt(2.0)), kp = 1.0 / (s * std::sqrt(2 * CV_PI));
  // coverage of [-half, half] blurred by the Gaussian, and its derivative in u
  auto cov = [&](double u, double half, double& d) {
    const double au = std::abs(u);
    d = 0;
    if (au > half + pad) return 0.0;
    if (au < half - pad) return 1.0;
    const double a = (half - u) / s, b = (-half - u) / s;
    d = kp * (std::exp(-0.5 * b * b) - std::exp(-0.5 * a * a));
    return 0.5 * (std::erf((half - u) * ks) - std::erf((-half - u) * ks));
  };
  std::vector<double> pc, ps, sc_, ss_;  // texture phasors along a row and their per-pixel steps
  for (const Box& b : sc.boxes) {
    const double ca = std::cos(b.angle), sa = std::sin(b.angle);
    double x0 = 1e18, x1 = -1e18, y0 = 1e18, y1 = -1e18;
    for (int i = 0; i < 4; ++i) {
      double u = (i & 1 ? 1 : -1) * (b.hw + pad), v = (i & 2 ? 1 : -1) * (b.hh + pad);
      cv::Point2d p = m.forward({b.cx + ca * u - sa * v, b.cy + sa * u + ca * v});
      x0 = std::min(x0, p.x), x1 = std::max(x1, p.x), y0 = std::min(y0, p.y), y1 = std::max(y1, p.y);
    }
    const int ix0 = std::max(0, int(std::floor(x0))), ix1 = std::min(sc.width - 1, int(std::ceil(x1)));
    const int iy0 = std::max(0, int(std::floor(y0))), iy1 = std::min(sc.height - 1, int(std::ceil(y1)));
    if (ix0 > ix1 || iy0 > iy1) continue;
    const std::vector<Wave> none;
    const std::vector<Wave>& tex = b.texture >= 0 ? sc.textures[b.texture] : none;
    const std::size_t nw = tex.size();
    pc.resize(nw), ps.resize(nw), sc_.resize(nw), ss_.resize(nw);
    for (std::size_t i = 0; i < nw; ++i) {  // q advances by (cr, -sr) per pixel along a row
      const double step = tex[i].kx * cr - tex[i].ky * sr;
      sc_[i] = std::cos(step), ss_[i] = std::sin(step);
    }
    // du/dq = (ca, sa), dv/dq = (-sa, ca); chain to the frame axes
    const double ux = ca * cr - sa * sr, uy = ca * sr + sa * cr, vx = -sa * cr - ca * sr, vy = -sa * sr + ca * cr;
    for (int y = iy0; y <= iy1; ++y) {
      const cv::Point2d q0 = m.inverse({double(ix0), double(y)});
      for (std::size_t i = 0; i < nw; ++i) {
        const double ph = tex[i].kx * q0.x + tex[i].ky * q0.y + tex[i].phase;
        pc[i] = std::cos(ph), ps[i] = std::sin(ph);
      }
      auto* row = out.ptr<cv::Vec3d>(y);
      auto* rgx = grad ? gx.ptr<cv::Vec3d>(y) : nullptr;
      auto* rgy = grad ? gy.ptr<cv::Vec3d>(y) : nullptr;
      for (int x = ix0; x <= ix1; ++x) {
        const double qx = q0.x + (x - ix0) * cr, qy = q0.y - (x - ix0) * sr;
        const double dx = qx - b.cx, dy = qy - b.cy, u = ca * dx + sa * dy, v = -sa * dx + ca * dy;
        double du = 0, dv = 0, fx = 0, fy = 0;
        const double au = cov(u, b.hw, du), av = au > 0 ? cov(v, b.hh, dv) : 0.0;
        double f = 1 + b.gu * u / b.hw + b.gv * v / b.hh;
        for (std::size_t i = 0; i < nw; ++i) {
          f += tex[i].amp * pc[i];
          if (grad) {  // d cos(k.q)/dp = -sin(k.q) k.dq/dp
            fx -= tex[i].amp * ps[i] * (tex[i].kx * cr - tex[i].ky * sr);
            fy -= tex[i].amp * ps[i] * (tex[i].kx * sr + tex[i].ky * cr);
          }
          const double c2 = pc[i] * sc_[i] - ps[i] * ss_[i];
          ps[i] = ps[i] * sc_[i] + pc[i] * ss_[i], pc[i] = c2;
        }
        const double a = au * av;
        if (a < 1e-12) continue;
        fx += b.gu / b.hw * ux + b.gv / b.hh * vx, fy += b.gu / b.hw * uy + b.gv / b.hh * vy;
        if (f < 0) f = 0, fx = 0, fy = 0;
        const double ax = du * av * ux + au * dv * vx, ay = du * av * uy + au * dv * vy;
        for (int c = 0; c < 3; ++c) {
          const double col = b.rgb[c];
          if (grad) {
            if (b.over) {
              rgx[x][c] = rgx[x][c] * (1 - a) - row[x][c] * ax + col * (fx * a + f * ax);
              rgy[x][c] = rgy[x][c] * (1 - a) - row[x][c] * ay + col * (fy * a + f * ay);
            } else {
              rgx[x][c] += col * (fx * a + f * ax), rgy[x][c] += col * (fy * a + f * ay);
            }
          }
          row[x][c] = b.over ? row[x][c] * (1 - a) + col * f * a : row[x][c] + col * f * a;
        }
      }
    }
  }
  const std::vector<Blob> moved = moved_blobs(false);
  add_blobs(out, moved, 1.0);
  if (grad) {
    add_blobs(gx, moved, 1.0, 1);
    add_blobs(gy, moved, 1.0, 2);
    *ddx = gx, *ddy = gy;
  }
  return out;
}

Scene make_city(int W, int H, uint64_t seed, double light, int sources, double wmin, double wmax) {
  auto g = stream(seed, 101);
  Scene sc;
  sc.width = W, sc.height = H;
  const double sz = W / 1024.0;
  const double ground = H * uni(g, 0.70, 0.76);
  sc.horizon_y = ground;
  sc.sky_top = e(11, 12, 16, light);
  sc.sky_horizon = e(36, 28, 19, light);                                       // sodium light pollution
  sc.textures.push_back(make_texture(g, 14, 3.0, 40.0, 0.18, sc.edge_sigma));  // 0: facades
  sc.textures.push_back(make_texture(g, 20, 2.6, 30.0, 0.30, sc.edge_sigma));  // 1: asphalt
  sc.blobs.push_back({W * uni(g, 0.3, 0.7), ground - H * 0.25, 160 * sz, e(9, 7, 5, light), false, true});  // sky glow
  for (int i = 0; i < int(40 * sz * sz + 0.5); ++i)  // stars / aircraft: fine structure in the sky
    sc.blobs.push_back({uni(g, 0, W), uni(g, 0, ground * 0.5), 0.7, e(1, 1, 1, light * uni(g, 30, 400)), false, true});
  for (int layer = 0; layer < 2; ++layer) {  // far row, then near row of buildings
    for (double x = -30 * sz; x < W + 30 * sz;) {
      double bw = uni(g, 40, 170) * sz * (layer == 0 ? 0.8 : 1.0);
      double top = ground - H * uni(g, layer == 0 ? 0.30 : 0.12, layer == 0 ? 0.62 : 0.5);
      double lvl = uni(g, 10, 26);
      Box bld{x + bw / 2, (top + ground) / 2, bw / 2, (ground - top) / 2, 0, e(lvl, lvl * 0.95, lvl * 0.9, light)};
      bld.gv = 0.35, bld.texture = 0;  // lit from the street below
      sc.boxes.push_back(bld);
      const double ww = uni(g, 4, 13) * sz, wh = ww * uni(g, 1.0, 1.6), gapx = ww * uni(g, 0.5, 1.2),
                   gapy = wh * uni(g, 0.4, 1.0), p_lit = uni(g, 0.2, 0.5) * (layer == 0 ? 0.6 : 1.0);
      for (double wy = top + gapy + wh / 2; wy + wh / 2 < ground - 6 * sz; wy += wh + gapy)
        for (double wx = x + gapx + ww / 2; wx + ww / 2 < x + bw - gapx; wx += ww + gapx) {
          double roll = uni(g, 0, 1);
          if (roll < 0.25) {  // dark glass reflecting the street
            sc.boxes.push_back({wx, wy, ww / 2, wh / 2, 0, e(3, 3, 4, light), true, 0, uni(g, -0.4, 0.4)});
            continue;
          }
          if (roll > 0.25 + p_lit) continue;
          const double v = uni(g, wmin, wmax) * light;
          const int kind = int(uni(g, 0, 4));
          Rgb col = kind == 0   ? Rgb{1.0, 0.78, 0.50}
                    : kind == 1 ? Rgb{0.95, 0.92, 0.85}
                    : kind == 2 ? Rgb{0.55, 0.70, 1.00}
                                : Rgb{1.0, 0.62, 0.32};
          Box win{wx, wy, ww / 2, wh / 2, 0, {col[0] * v, col[1] * v, col[2] * v}};
          const double st = uni(g, 0, 1);
          if (st < 0.2) win.gu = uni(g, -0.6, 0.6);  // a curtain / lamp at one side
          if (st > 0.8) win.gv = uni(g, -0.5, 0.5);
          sc.windows.push_back(sc.boxes.size());
          sc.boxes.push_back(win);
          if (st > 0.45 && st < 0.8 && ww > 6 * sz) {  // a mullion cross / a transom in the facade colour
            const Rgb f = bld.rgb;
            sc.boxes.push_back({wx, wy, std::max(0.5, 0.06 * ww), wh / 2, 0, f});
            if (st < 0.6) sc.boxes.push_back({wx, wy - wh * 0.15, ww / 2, 0.6, 0, f});
          }
        }
      x += bw + (layer == 0 ? uni(g, -20, 5) : uni(g, 0, 25)) * sz;
    }
  }
  Box road{W / 2.0, (ground + H + 40) / 2, W / 2.0 + 40, (H + 40 - ground) / 2, 0, e(16, 15, 14, light)};
  road.texture = 1, road.gv = 0.4;
  sc.boxes.push_back(road);
  sc.boxes.push_back({W / 2.0, ground + 0.05 * H, W / 2.0 + 40, 1.6 * sz, 0, e(40, 38, 35, light)});  // kerb
  const double lane = ground + uni(g, 0.12, 0.17) * H, tilt = uni(g, -0.04, 0.04);
  for (double x = uni(g, 0, 40) * sz; x < W; x += 70 * sz)  // dashed markings, slightly oblique
    sc.boxes.push_back({x, lane + tilt * (x - W / 2.0), 18 * sz, 1.3 * sz, tilt, e(70, 66, 55, light)});
  std::vector<double> xs;
  for (int i = 0; i < sources; ++i) {
    double sx = 0, sy = ground - H * uni(g, 0.12, 0.32);
    for (int tries = 0; tries < 50; ++tries) {
      sx = uni(g, std::max(60.0, 0.08 * W), W - std::max(60.0, 0.08 * W));
      if (std::none_of(xs.begin(), xs.end(), [&](double o) { return std::abs(o - sx) < 0.6 * W / (sources + 1); }))
        break;
    }
    xs.push_back(sx);
    sc.boxes.push_back({sx, (sy + ground) / 2 + 2, 1.6 * sz, (ground - sy) / 2, 0, e(2, 2, 2, light)});  // pole
    const bool sodium = uni(g, 0, 1) < 0.5;
    double peak = uni(g, 300, 2500) * light;  // lamps outshine all windows together
    Rgb c = sodium ? Rgb{1.0, 0.62, 0.22} : Rgb{0.92, 0.97, 1.0};
    sc.blobs.push_back({sx, sy, 1.3 * sz, {c[0] * peak, c[1] * peak, c[2] * peak}, true});
    sc.blobs.push_back({sx, ground + 0.08 * H, 70 * sz, e(45 * c[0], 45 * c[1], 45 * c[2], light), false});  // pool
  }
  // List only the windows nothing painted later hides in part (near buildings over far windows, poles);
  // their own mullions and transoms lie inside them.
  auto extent = [&](const Box& b) { return cv::Rect2d(b.cx - b.hw, b.cy - b.hh, 2 * b.hw, 2 * b.hh); };
  std::vector<std::size_t> visible;
  for (std::size_t i : sc.windows) {
    const cv::Rect2d w = extent(sc.boxes[i]);
    bool hidden = false;
    for (std::size_t j = i + 1; j < sc.boxes.size() && !hidden; ++j) {
      const cv::Rect2d o = extent(sc.boxes[j]);
      const bool inside =
          o.x >= w.x - 1e-9 && o.y >= w.y - 1e-9 && o.br().x <= w.br().x + 1e-9 && o.br().y <= w.br().y + 1e-9;
      hidden = sc.boxes[j].over && (o & w).area() > 0 && !inside;
    }
    if (!hidden) visible.push_back(i);
  }
  sc.windows = visible;
  return sc;
}

}  // namespace flarerig::independent::detail
