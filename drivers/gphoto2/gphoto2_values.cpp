#include "drivers/gphoto2/gphoto2_values.h"

#include <cmath>
#include <cstdlib>

namespace flarerig {
namespace {

std::optional<double> leading_number(const std::string& s, size_t* used = nullptr) {
  const char* begin = s.c_str();
  char* end = nullptr;
  const double v = std::strtod(begin, &end);
  if (end == begin || !std::isfinite(v)) return std::nullopt;
  if (used) *used = static_cast<size_t>(end - begin);
  return v;
}

}  // namespace

std::optional<double> parse_number_text(const std::string& text) {
  auto v = leading_number(text);
  if (!v || *v <= 0) return std::nullopt;
  return v;
}

std::optional<double> parse_shutter_text(const std::string& text) {
  size_t used = 0;
  auto a = leading_number(text, &used);
  if (!a || *a <= 0) return std::nullopt;
  if (used < text.size() && text[used] == '/') {
    auto b = leading_number(text.substr(used + 1));
    if (!b || *b <= 0) return std::nullopt;
    return *a / *b;
  }
  return a;
}

std::optional<double> parse_aperture_text(const std::string& text) {
  std::string t = text;
  if (t.size() > 2 && (t[0] == 'f' || t[0] == 'F') && t[1] == '/')
    t = t.substr(2);
  else if (!t.empty() && (t[0] == 'f' || t[0] == 'F'))
    t = t.substr(1);
  return parse_number_text(t);
}

std::optional<std::string> choose_value(const std::vector<std::string>& choices, double value,
                                        std::optional<double> (*parse)(const std::string&)) {
  std::optional<std::string> best;
  double best_err = 0.01;
  for (const auto& c : choices) {
    auto v = parse(c);
    if (!v) continue;
    const double err = std::abs(*v - value) / value;
    if (err <= best_err) {
      best_err = err;
      best = c;
    }
  }
  return best;
}

}  // namespace flarerig
