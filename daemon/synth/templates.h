// Flare templates and where they come from: a folder in Flare7K's layout, the project's physics sim, or
// real flare layers extracted from a catalogue's accepted pairs (catalog:ROOT: scattering around every
// light source, reflective from the pairs' stored ghost analyses).
// Templates are decoded on demand and kept in an LRU cache bounded in bytes (a folder is never loaded whole).
#pragma once
#include <cstddef>
#include <filesystem>
#include <list>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "drivers/core/error.h"

namespace flarerig::synth {

// A scattering flare: the compound image (flare + its light source) and the light source alone.
struct ScatteringTemplate {
  std::string id, hash;            // id: "flare7k:NAME.png" or "sim:scattering:LENS:SEED"; hash: SHA-256
  std::string light_source_hash;   // SHA-256 of the light-source file (folder) or of its pixels (sim)
  cv::Mat compound, light_source;  // encoded (8U/16U, gamma applies) or CV_32FC3 linear (sim)
  bool linear = false;
  cv::Point2d source_at;     // light-source centroid in template pixels (where the flare is anchored)
  double source_radius = 1;  // equivalent radius of the light source (pixels above half its peak)
  cv::Rect light_bounds;     // the light source's non-zero pixels (empty: unknown, the whole template)
  nlohmann::json origin;     // catalog:ROOT: pair id, light source, both files with their SHA-256 (null otherwise)
};

// One ghost of a reflective template, known when the template comes from the ghost model.
struct GhostSprite {
  double k = 0;   // ratio: ghost = c + k (c - s)
  cv::Mat patch;  // CV_32FC3 linear, ghost centred in the patch
};

// A reflective flare: a strip of ghosts along `axis` through `anchor`.
struct ReflectiveTemplate {
  std::string id, hash;
  cv::Mat image;  // encoded or linear, as above
  bool linear = false;
  cv::Point2d anchor;               // folder: intensity centroid; sim: the template's optical centre
  cv::Point2d axis{1, 0};           // unit vector: principal axis (folder) / centre-to-ghost direction (sim)
  std::vector<GhostSprite> ghosts;  // sim and catalog: placed one by one at c + k (c - s) by the centrosymmetric rule
  std::vector<cv::Point2d> ghost_centres;  // template pixels of each ghost (sim, catalog), or {anchor} (folder)
  nlohmann::json
      origin;  // catalog:ROOT: pair id, source, centre, ghosts, both files with their SHA-256 (null otherwise)
};

using ScatteringPtr = std::shared_ptr<const ScatteringTemplate>;
using ReflectivePtr = std::shared_ptr<const ReflectiveTemplate>;

// A file a source could not read: skipped and listed in the manifest.
struct SkippedFile {
  std::string file, reason;
};

class TemplateSource {
 public:
  virtual ~TemplateSource() = default;
  virtual std::string describe() const = 0;
  virtual size_t scattering_count() const = 0;
  virtual size_t reflective_count() const = 0;
  // Errors: BadInput (unreadable file; the caller skips it).
  virtual Result<ScatteringPtr> scattering(size_t index) = 0;
  virtual Result<ReflectivePtr> reflective(size_t index) = 0;
  // What opening the source left out or guessed (a folder: files Flare7K would not read, pairing by index).
  virtual std::vector<std::string> warnings() const { return {}; }
};

// "sim", "catalog:ROOT" or a Flare7K-layout folder; `cache_bytes` bounds the decoded templates kept in memory.
// `need_scattering` / `need_reflective`: which half of the folder must exist. A folder follows Flare7K's
// loaders: the extensions they glob (.png .jpeg .jpg .bmp .tif, lower case), each compound flare with the light
// source of the same name, else by sorted index when the counts match (a warning); a flare without a light
// source is BadInput naming it, unless `allow_missing` (left out, a warning). Errors: BadInput, NotFound.
Result<std::unique_ptr<TemplateSource>> open_template_source(const std::string& spec, size_t cache_bytes,
                                                             bool need_scattering, bool need_reflective,
                                                             bool allow_missing = false, bool keep_clipped = false);

std::unique_ptr<TemplateSource> make_sim_template_source(size_t cache_bytes);
// Errors: BadInput (no accepted pair with a light source when scattering templates are needed; no stored
// ghost analysis of an accepted pair when reflective ones are), NotFound. A template whose flare frame is
// clipped over it (template_extraction.h) is BadInput when drawn (skipped, named) unless `keep_clipped`.
Result<std::unique_ptr<TemplateSource>> open_catalog_template_source(const std::string& root, size_t cache_bytes,
                                                                     bool need_scattering, bool need_reflective,
                                                                     bool keep_clipped = false);

// Least-recently-used cache of decoded templates, bounded by their pixel bytes.
template <typename T>
class TemplateCache {
 public:
  explicit TemplateCache(size_t budget_bytes) : budget_(budget_bytes) {}
  std::shared_ptr<const T> find(const std::string& key) {
    auto it = index_.find(key);
    if (it == index_.end()) return nullptr;
    order_.splice(order_.begin(), order_, it->second);
    return it->second->value;
  }
  void insert(const std::string& key, std::shared_ptr<const T> value, size_t bytes) {
    order_.push_front({key, std::move(value), bytes});
    index_[key] = order_.begin();
    used_ += bytes;
    while (used_ > budget_ && order_.size() > 1) {  // the newest always stays
      used_ -= order_.back().bytes;
      index_.erase(order_.back().key);
      order_.pop_back();
    }
  }
  size_t used_bytes() const { return used_; }
  size_t entries() const { return order_.size(); }

 private:
  struct Entry {
    std::string key;
    std::shared_ptr<const T> value;
    size_t bytes;
  };
  size_t budget_, used_ = 0;
  std::list<Entry> order_;
  std::unordered_map<std::string, typename std::list<Entry>::iterator> index_;
};

inline size_t mat_bytes(const cv::Mat& m) { return m.total() * m.elemSize(); }

// Bounding box of the non-zero pixels of any image (empty when it is black).
inline cv::Rect nonzero_bounds(const cv::Mat& image) {
  const cv::Mat m = image.isContinuous() ? image : image.clone();
  cv::Mat flat = m.channels() == 1 ? m : m.reshape(1, m.rows * m.cols);
  cv::Mat any;
  if (m.channels() == 1)
    any = m != 0;
  else
    cv::reduce(cv::Mat(flat != 0), any, 1, cv::REDUCE_MAX);
  return cv::boundingRect(any.reshape(1, m.rows));
}

}  // namespace flarerig::synth
