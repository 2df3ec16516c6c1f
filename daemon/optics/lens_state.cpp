// Lens-state presets, reproducible from a seed.
#include "daemon/optics/lens_state.h"

#include <charconv>
#include <cmath>
#include <sstream>
#include <numbers>
#include <random>

namespace flarerig::optics {

const std::vector<std::string>& lens_preset_names() {
  static const std::vector<std::string> names = {"clean", "oil", "dust", "fingerprint", "scratch", "heavy"};
  return names;
}

namespace {

// `count` is per aperture area; the specks cover the glass (extent e, in aperture radii) at that density.
void add_dust(LensState& s, std::mt19937_64& rng, int count, double rmin, double rmax) {
  const double e = s.glass.extent();
  count = static_cast<int>(std::lround(count * e * e));
  std::uniform_real_distribution<double> pos(-e, e), rad(rmin, rmax);
  while (count > 0) {
    double u = pos(rng), v = pos(rng);
    if (u * u + v * v > e * e) continue;
    s.dust.push_back({u, v, rad(rng)});
    --count;
  }
}

void add_scratches(LensState& s, std::mt19937_64& rng, int count) {
  const double e = s.glass.extent();
  count = static_cast<int>(std::lround(count * e * e));
  std::uniform_real_distribution<double> pos(-0.8 * e, 0.8 * e), ang(0, std::numbers::pi), len(0.5, 1.4);
  for (int i = 0; i < count; ++i) {
    double cu = pos(rng), cv = pos(rng), a = ang(rng), l = len(rng) / 2;
    s.scratches.push_back(
        {cu - l * std::cos(a), cv - l * std::sin(a), cu + l * std::cos(a), cv + l * std::sin(a), 0.012});
  }
}

}  // namespace

Result<LensState> lens_preset(const std::string& name, std::uint64_t seed, const GlassGeometry& glass) {
  LensState s;
  s.name = name;
  s.seed = seed;
  s.glass = glass;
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

Result<LensState> lens_from_spec(const std::string& spec, std::uint64_t seed) {
  std::vector<std::string> parts;
  std::stringstream ss(spec);
  for (std::string item; std::getline(ss, item, ':');) parts.push_back(item);
  if (parts.empty()) return fail(ErrorCode::BadInput, "an empty lens state (e.g. oil, or oil:d=12)");
  GlassGeometry glass;
  for (size_t i = 1; i < parts.size(); ++i) {
    const auto eq = parts[i].find('=');
    const std::string key = parts[i].substr(0, eq), text = eq == std::string::npos ? "" : parts[i].substr(eq + 1);
    double v = 0;
    auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
    if (eq == std::string::npos || ec != std::errc() || p != text.data() + text.size() || !(v >= 0) || v > 1000)
      return fail(ErrorCode::BadInput,
                  "lens state '" + spec + "': '" + parts[i] + "' must be d=MM or glass=MM (a number of mm, 0..1000)");
    if (key == "d")
      glass.distance_mm = v;
    else if (key == "glass")
      glass.radius_mm = v;
    else
      return fail(ErrorCode::BadInput,
                  "lens state '" + spec + "': unknown option '" + key +
                      "' (known: d=MM, the contamination's distance from the stop; glass=MM, the glass radius)");
  }
  if (glass.radius_mm < glass.footprint_radius_mm)
    return fail(ErrorCode::BadInput, "lens state '" + spec +
                                         "': the glass radius must be at least the beam footprint's (" +
                                         std::to_string(glass.footprint_radius_mm) + " mm)");
  auto lens = lens_preset(parts[0], seed, glass);
  if (lens) lens->name = spec;
  return lens;
}

}  // namespace flarerig::optics
