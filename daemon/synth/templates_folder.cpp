// Templates from a folder in Flare7K's layout: Scattering_Flare/{Compound_Flare,Light_Source}/NAME.png and
// Reflective_Flare/NAME.png. Only file names are listed up front; pixels are decoded when first drawn.
#include <algorithm>
#include <cmath>
#include <map>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "daemon/synth/templates.h"
#include "drivers/core/sha256.h"

namespace flarerig::synth {
namespace fs = std::filesystem;
namespace {

// Flare7K's loaders glob '*.png', '*.jpeg', '*.jpg', '*.bmp', '*.tif' (basicsr/data/flare7k*_dataset.py):
// those extensions exactly, lower case (glob is case-sensitive). A folder read here is the folder Flare7K reads.
bool is_flare7k_image_name(const fs::path& p) {
  const std::string ext = p.extension().string();
  return ext == ".png" || ext == ".jpeg" || ext == ".jpg" || ext == ".bmp" || ext == ".tif";
}

// An image Flare7K's glob would not see (.PNG, .tiff, .JPG...): left out, and said.
bool looks_like_other_image(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return !is_flare7k_image_name(p) &&
         (ext == ".png" || ext == ".jpeg" || ext == ".jpg" || ext == ".bmp" || ext == ".tif" || ext == ".tiff");
}

std::vector<fs::path> list_images(const fs::path& dir, std::vector<std::string>& warnings) {
  std::vector<fs::path> out, ignored;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (!e.is_regular_file(ec)) continue;
    if (is_flare7k_image_name(e.path()))
      out.push_back(e.path());
    else if (looks_like_other_image(e.path()))
      ignored.push_back(e.path());
  }
  std::sort(out.begin(), out.end());  // the index of a template must not depend on directory order
  std::sort(ignored.begin(), ignored.end());
  if (!ignored.empty()) {
    std::string names;
    for (size_t i = 0; i < ignored.size() && i < 5; ++i) names += (i ? ", " : "") + ignored[i].filename().string();
    warnings.push_back(std::to_string(ignored.size()) + " file(s) in " + dir.string() +
                       " left out, as Flare7K's loaders leave them out (they read " +
                       ".png .jpeg .jpg .bmp .tif, lower case): " + names + (ignored.size() > 5 ? ", ..." : ""));
  }
  return out;
}

// Compound_Flare/ with its Light_Source/: by name when every flare has a light source of the same name (stem),
// else by sorted index as Flare7K++ does (basicsr/data/flare7kpp_dataset.py) when the counts match, with a
// warning; otherwise the flares without a light source are an error naming them (or, allow_missing, left
// out with a warning: never drawn, so the other templates are not drawn more often in their place).
Result<std::vector<std::pair<fs::path, fs::path>>> pair_light_sources(const std::vector<fs::path>& compound,
                                                                      const fs::path& light_dir, bool allow_missing,
                                                                      std::vector<std::string>& warnings) {
  const std::vector<fs::path> light = list_images(light_dir, warnings);
  std::map<std::string, fs::path> by_stem;
  for (const auto& l : light) by_stem.emplace(l.stem().string(), l);
  std::vector<std::pair<fs::path, fs::path>> pairs;
  std::vector<fs::path> unmatched;
  for (const auto& c : compound) {
    if (auto it = by_stem.find(c.stem().string()); it != by_stem.end())
      pairs.emplace_back(c, it->second);
    else
      unmatched.push_back(c);
  }
  if (unmatched.empty()) return pairs;
  auto list = [](const std::vector<fs::path>& v) {
    std::string s;
    for (size_t i = 0; i < v.size() && i < 5; ++i) s += (i ? ", " : "") + v[i].filename().string();
    return s + (v.size() > 5 ? ", ..." : "");
  };
  if (light.size() == compound.size()) {
    pairs.clear();
    for (size_t i = 0; i < compound.size(); ++i) pairs.emplace_back(compound[i], light[i]);
    warnings.push_back(
        std::to_string(unmatched.size()) + " compound flare(s) have no light source of the same name (" +
        list(unmatched) + "): paired by sorted index, as Flare7K++'s loader pairs them (e.g. " +
        unmatched.front().filename().string() + " with " +
        pairs[static_cast<size_t>(std::find(compound.begin(), compound.end(), unmatched.front()) - compound.begin())]
            .second.filename()
            .string() +
        "); rename them to pair by name");
    return pairs;
  }
  const std::string what = std::to_string(unmatched.size()) + " compound flare(s) in " +
                           compound.front().parent_path().string() + " have no light source in " + light_dir.string() +
                           " (" + std::to_string(compound.size()) + " flares, " + std::to_string(light.size()) +
                           " light sources): " + list(unmatched);
  if (!allow_missing)
    return fail(ErrorCode::BadInput, what +
                                         "; Flare7K++'s loader asserts on this. Add the light sources, or "
                                         "--allow-missing to leave those flares out");
  warnings.push_back(what + "; left out (--allow-missing): the other templates are drawn uniformly");
  return pairs;
}

Result<cv::Mat> read_encoded(const fs::path& p) {
  cv::Mat img;
  try {
    img = cv::imread(p.string(), cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    return fail(ErrorCode::BadInput, "cannot decode " + p.string() + ": " + e.what());
  }
  if (img.empty()) return fail(ErrorCode::BadInput, "not an image OpenCV can read: " + p.string());
  if (img.channels() == 4) cv::cvtColor(img, img, cv::COLOR_BGRA2BGR);
  if (img.channels() == 1) cv::cvtColor(img, img, cv::COLOR_GRAY2BGR);
  if (img.depth() != CV_8U && img.depth() != CV_16U)
    return fail(ErrorCode::BadInput, "unsupported pixel depth in " + p.string());
  return img;
}

cv::Mat luminance_of(const cv::Mat& encoded) {
  cv::Mat f, y;
  encoded.convertTo(f, CV_32FC3);
  cv::transform(f, y, cv::Matx13f(0.0722f, 0.7152f, 0.2126f));
  return y;
}

class FolderSource final : public TemplateSource {
 public:
  FolderSource(fs::path root, std::vector<std::pair<fs::path, fs::path>> scattering, std::vector<fs::path> reflective,
               size_t budget, std::vector<std::string> warnings)
      : root_(std::move(root)),
        scattering_(std::move(scattering)),
        reflective_(std::move(reflective)),
        scattering_cache_(budget / 2),
        reflective_cache_(budget / 2),
        warnings_(std::move(warnings)) {}
  std::vector<std::string> warnings() const override { return warnings_; }

  std::string describe() const override { return root_.string(); }
  size_t scattering_count() const override { return scattering_.size(); }
  size_t reflective_count() const override { return reflective_.size(); }

  Result<ScatteringPtr> scattering(size_t i) override {
    const auto& [compound_path, light_path] = scattering_.at(i);
    if (auto hit = scattering_cache_.find(compound_path.string())) return hit;
    auto compound = read_encoded(compound_path);
    if (!compound) return std::unexpected(compound.error());
    auto light = read_encoded(light_path);
    if (!light)
      return fail(ErrorCode::BadInput,
                  "no readable light source for " + compound_path.string() + ": " + light.error().message);
    if (light->size() != compound->size() || light->depth() != compound->depth())
      return fail(ErrorCode::BadInput,
                  "light source " + light_path.string() + " differs in size or depth from its flare");
    auto t = std::make_shared<ScatteringTemplate>();
    t->id = "flare7k:" + compound_path.filename().string();
    auto h1 = sha256_file(compound_path), h2 = sha256_file(light_path);
    if (!h1 || !h2) return fail(ErrorCode::BadInput, "cannot hash " + compound_path.string());
    t->hash = *h1;
    t->light_source_hash = *h2;
    t->compound = *compound;
    t->light_source = *light;
    t->light_bounds = nonzero_bounds(*light);
    const cv::Mat y = luminance_of(*light);
    double peak = 0;
    cv::Point peak_at;
    cv::minMaxLoc(y, nullptr, &peak, nullptr, &peak_at);
    if (peak <= 0) return fail(ErrorCode::BadInput, "light source " + light_path.string() + " is black");
    const cv::Mat core = y > 0.5 * peak;
    const cv::Moments m = cv::moments(core, true);
    t->source_at = m.m00 > 0 ? cv::Point2d(m.m10 / m.m00, m.m01 / m.m00) : cv::Point2d(peak_at);
    t->source_radius = std::max(1.0, std::sqrt(m.m00 / CV_PI));
    scattering_cache_.insert(compound_path.string(), t, mat_bytes(t->compound) + mat_bytes(t->light_source));
    return t;
  }

  Result<ReflectivePtr> reflective(size_t i) override {
    const fs::path& path = reflective_.at(i);
    if (auto hit = reflective_cache_.find(path.string())) return hit;
    auto img = read_encoded(path);
    if (!img) return std::unexpected(img.error());
    auto t = std::make_shared<ReflectiveTemplate>();
    t->id = "flare7k:Reflective_Flare/" + path.filename().string();
    auto h = sha256_file(path);
    if (!h) return fail(ErrorCode::BadInput, "cannot hash " + path.string());
    t->hash = *h;
    t->image = *img;
    // The strip's symmetry axis: principal axis of the intensity distribution, through its centroid.
    const cv::Moments m = cv::moments(luminance_of(*img), false);
    if (m.m00 <= 0) return fail(ErrorCode::BadInput, "reflective template " + path.string() + " is black");
    t->anchor = {m.m10 / m.m00, m.m01 / m.m00};
    const double theta = 0.5 * std::atan2(2 * m.mu11, m.mu20 - m.mu02);
    t->axis = {std::cos(theta), std::sin(theta)};
    t->ghost_centres = {t->anchor};
    reflective_cache_.insert(path.string(), t, mat_bytes(t->image));
    return t;
  }

 private:
  fs::path root_;
  std::vector<std::pair<fs::path, fs::path>> scattering_;  // compound flare, its light source
  std::vector<fs::path> reflective_;
  TemplateCache<ScatteringTemplate> scattering_cache_;
  TemplateCache<ReflectiveTemplate> reflective_cache_;
  std::vector<std::string> warnings_;
};

}  // namespace

Result<std::unique_ptr<TemplateSource>> open_template_source(const std::string& spec, size_t cache_bytes,
                                                             bool need_scattering, bool need_reflective,
                                                             bool allow_missing, bool keep_clipped) {
  if (spec == "sim") return make_sim_template_source(cache_bytes);
  if (spec.starts_with("catalog:"))
    return open_catalog_template_source(spec.substr(8), cache_bytes, need_scattering, need_reflective, keep_clipped);
  const fs::path root(spec);
  std::error_code ec;
  if (!fs::is_directory(root, ec))
    return fail(ErrorCode::NotFound, "no template folder " + spec + " (give a folder in Flare7K's layout or sim)");
  std::vector<std::pair<fs::path, fs::path>> scattering;
  std::vector<fs::path> reflective;
  std::vector<std::string> warnings;
  if (need_scattering) {
    const fs::path dir = root / "Scattering_Flare" / "Compound_Flare";
    const auto compound = list_images(dir, warnings);
    if (compound.empty())
      return fail(ErrorCode::BadInput, "no scattering templates in " + spec + " (expected " + dir.string() +
                                           "/*.png with Light_Source/ of the same names)");
    auto paired = pair_light_sources(compound, root / "Scattering_Flare" / "Light_Source", allow_missing, warnings);
    if (!paired) return std::unexpected(paired.error());
    scattering = std::move(*paired);
    if (scattering.empty()) return fail(ErrorCode::BadInput, "no scattering template with a light source in " + spec);
  }
  if (need_reflective) {
    const fs::path dir = root / "Reflective_Flare";
    reflective = list_images(dir, warnings);
    if (reflective.empty())
      return fail(ErrorCode::BadInput, "no reflective templates in " + spec + " (expected " + dir.string() + "/*.png)");
  }
  return std::unique_ptr<TemplateSource>(std::make_unique<FolderSource>(
      root, std::move(scattering), std::move(reflective), cache_bytes, std::move(warnings)));
}

}  // namespace flarerig::synth
