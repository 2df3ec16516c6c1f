// `flarerig synth`: N pairs from backgrounds + flare templates into input/ gt/ flare/ mask/ meta/ and
// manifest.json; sharded (item k in shard k mod N), resumable, every random draw from (seed, k).
#pragma once
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "daemon/synth/synth_types.h"
#include "daemon/synth/templates.h"

namespace flarerig::synth {

struct SynthOptions {
  std::filesystem::path backgrounds,
      out;  // backgrounds: a folder of images or "catalog:ROOT" (the accepted pairs' GTs; backgrounds.h)
  std::string scattering,
      reflective;  // "sim", "catalog:ROOT" (scattering only) or a Flare7K-layout folder; reflective may be empty for base
  Variant variant = Variant::Base;
  bool keep_light_source = true;
  int count = 0, size = 512;
  std::uint64_t seed = 0;
  int shard_index = 0, shard_count = 1;
  std::optional<cv::Point2d> centre;  // optical centre; default the image centre
  bool png16 = false;                 // 16-bit linear PNG instead of 8-bit encoded
  bool srgb = false;                  // sRGB transfer instead of Flare7K's random gamma
  size_t cache_bytes = size_t{512} << 20;
  bool progress = true;                     // progress line with rate and ETA on stderr
  bool isp = false;                         // ISP-aware composition (compose.h)
  std::optional<double> share_radius_px;    // mrp: --share-radius (reference px)
  std::optional<std::int64_t> calibration;  // mrp: the radius from this calibration run of `root`
  std::filesystem::path root;               // dataset root for --calibration (default: a catalog:ROOT template source)
  const std::atomic<bool>* stop = nullptr;  // set (e.g. by SIGINT): stop after the pair being made, write no manifest
  bool allow_missing = false;  // a template folder's flares without a light source: left out (a warning), not an error
  bool keep_clipped = false;   // catalog:ROOT: keep the templates whose flare frame is clipped over them (marked)
};

struct SynthReport {
  int written = 0, already_complete = 0;
  std::vector<SkippedFile> skipped;
  std::vector<std::string> warnings;  // from opening the template sources (templates.h)
  double seconds = 0;
  double decode_seconds = 0, encode_seconds = 0, compose_seconds = 0;  // backgrounds in + outputs out = the I/O floor
  double template_seconds = 0;  // fetching templates (file decode + hash for folders and catalogues, rendering for sim)
  std::filesystem::path manifest;
  bool interrupted = false;  // stopped by options.stop: `complete` of `total` items are complete, no manifest written
  int complete = 0, total = 0;
};

// Errors (before any item is written): BadInput (empty folder, a catalogue without accepted pairs, size larger than the backgrounds, a
// variant needing reflective templates without them, bad shard), NotFound, Io.
Result<SynthReport> run_synth(const SynthOptions& options);

// One background with every variant side by side (input over flare layer), labelled, into one PNG.
Status write_preview(const SynthOptions& options, const std::filesystem::path& sheet);

}  // namespace flarerig::synth
