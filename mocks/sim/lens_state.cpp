// Lens-state presets, reproducible from a seed.
#include "mocks/sim/lens_state.h"

#include <cmath>
#include <numbers>
#include <random>

namespace flarerig::sim {

const std::vector<std::string>& lens_preset_names() {
  static const std::vector<std::string> names = {"clean", "oil", "dust", "fingerprint", "scratch", "heavy"};
  return names;
}

namespace {

void add_dust(LensState& s, std::mt19937_64& rng, int count, double rmin, double rmax) {
  std::uniform_real_distribution<double> pos(-1.0, 1.0), rad(rmin, rmax);
  while (count > 0) {
    double u = pos(rng), v = pos(rng);
    if (u * u + v * v > 1.0) continue;
    s.dust.push_back({u, v, rad(rng)});
    --count;
  }
}

void add_scratches(LensState& s, std::mt19937_64& rng, int count) {
  std::uniform_real_distribution<double> pos(-0.8, 0.8), ang(0, std::numbers::pi), len(0.5, 1.4);
  for (int i = 0; i < count; ++i) {
    double cu = pos(rng), cv = pos(rng), a = ang(rng), l = len(rng) / 2;
    s.scratches.push_back({cu - l * std::cos(a), cv - l * std::sin(a), cu + l * std::cos(a), cv + l * std::sin(a), 0.012});
  }
}

}  // namespace

Result<LensState> lens_preset(const std::string& name, std::uint64_t seed) {
  LensState s;
  s.name = name;
  s.seed = seed;
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + 7);
  if (name == "clean") return s;
  if (name == "oil") {
    // Thin film: Strehl ~ exp(-0.55^2) in the film; the scattered part is a ~20 px halo (glare).
    s.oil = {0.7, 0.55, 0.03, 0.95, 0};
  } else if (name == "dust") {
    add_dust(s, rng, 40, 0.01, 0.05);
  } else if (name == "fingerprint") {
    s.oil = {0.5, 0.35, 0.03, 0.93, 0.035};
  } else if (name == "scratch") {
    add_scratches(s, rng, 3);
  } else if (name == "heavy") {
    s.oil = {0.85, 0.8, 0.03, 0.9, 0};
    add_dust(s, rng, 60, 0.01, 0.06);
    add_scratches(s, rng, 2);
  } else {
    std::string known;
    for (const auto& n : lens_preset_names()) known += (known.empty() ? "" : ", ") + n;
    return fail(ErrorCode::BadInput, "unknown lens preset '" + name + "' (known: " + known + ")");
  }
  return s;
}

}  // namespace flarerig::sim
