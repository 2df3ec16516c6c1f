// Rough XY motion of a stepper stage: accelerate, cruise, decelerate onto the target.
#pragma once
#include <algorithm>
#include <cmath>

namespace flarerig::sim {

struct StageMotion {
  double x = 0, y = 0, tx = 0, ty = 0, v = 0;
  double max_speed = 40.0;  // mm/s
  double accel = 200.0;     // mm/s^2

  bool moving() const { return std::hypot(tx - x, ty - y) > 1e-6; }
  void set_target(double nx, double ny) {
    tx = nx;
    ty = ny;
  }
  void stop_here() {
    tx = x;
    ty = y;
    v = 0;
  }
  void advance(double dt) {
    const double dx = tx - x, dy = ty - y, d = std::hypot(dx, dy);
    if (d <= 1e-6) {
      x = tx;
      y = ty;
      v = 0;
      return;
    }
    const double v_brake = std::sqrt(2 * accel * d);
    v = std::min({max_speed, v + accel * dt, v_brake});
    const double step = std::min(d, std::max(v, 0.5) * dt);  // never creep below 0.5 mm/s
    x += dx / d * step;
    y += dy / d * step;
    if (step >= d) {
      x = tx;
      y = ty;
      v = 0;
    }
  }
};

}  // namespace flarerig::sim
