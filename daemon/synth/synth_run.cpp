// The synth run: checks everything it can before the first item, then plans, composes and writes items.
#include "daemon/synth/synth_run.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <set>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "daemon/synth/synth_context.h"

namespace flarerig::synth {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

std::string item_name(size_t k) {
  char b[16];
  std::snprintf(b, sizeof b, "%06zu", k);
  return b;
}

Status write_bytes(const fs::path& path, const std::vector<uchar>& bytes) {
  const fs::path part = path.string() + ".part";
  {
    std::ofstream f(part, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    if (!f) return fail(ErrorCode::Io, "cannot write " + part.string() + " (disk full?)");
  }
  std::error_code ec;
  fs::rename(part, path, ec);
  if (ec) return fail(ErrorCode::Io, "cannot rename " + part.string() + ": " + ec.message());
  return {};
}

Status encode_png(const cv::Mat& img, std::vector<uchar>& bytes) {
  try {
    if (cv::imencode(".png", img, bytes, {cv::IMWRITE_PNG_COMPRESSION, 1})) return {};
  } catch (const cv::Exception& e) {
    return fail(ErrorCode::Internal, std::string("PNG encoding failed: ") + e.what());
  }
  return fail(ErrorCode::Internal, "PNG encoding failed");
}

void print_progress(int done, int total, double seconds, bool final) {
  const double rate = seconds > 0 ? done / seconds : 0;
  const double eta = rate > 0 ? (total - done) / rate : 0;
  std::fprintf(stderr, "\rsynth: %d/%d pairs, %.1f pairs/s, ETA %.0f s   %s", done, total, rate, eta,
               final ? "\n" : "");
  std::fflush(stderr);
}

}  // namespace

Result<SynthReport> run_synth(const SynthOptions& o) {
  auto context = SynthContext::open(o);  // every check that can fail before any work
  if (!context) return std::unexpected(context.error());
  SynthContext& ctx = **context;
  for (const char* dir : {"input", "gt", "flare", "mask", "meta"}) {
    std::error_code ec;
    fs::create_directories(o.out / dir, ec);
    if (ec) return fail(ErrorCode::Io, "cannot create " + (o.out / dir).string() + ": " + ec.message());
  }
  SynthReport report;
  const auto start = Clock::now();
  auto last_print = start;
  std::vector<size_t> mine;
  for (size_t k = static_cast<size_t>(o.shard_index); k < static_cast<size_t>(o.count);
       k += static_cast<size_t>(o.shard_count))
    mine.push_back(k);
  nlohmann::json items = nlohmann::json::array();
  const int total = static_cast<int>(mine.size());
  report.total = total;
  for (size_t i = 0; i < mine.size(); ++i) {
    const size_t k = mine[i];
    const std::string name = item_name(k);
    const fs::path meta_path = o.out / "meta" / (name + ".json");
    if (o.stop && o.stop->load()) {  // interrupted: count what is complete (a re-run resumes there), no manifest
      report.interrupted = true;
      report.complete = report.written + report.already_complete;
      for (size_t j = i; j < mine.size(); ++j)
        report.complete += fs::exists(o.out / "meta" / (item_name(mine[j]) + ".json")) ? 1 : 0;
      if (o.progress) std::fprintf(stderr, "\n");
      report.seconds = since(start);
      return report;
    }
    items.push_back(name);
    if (fs::exists(meta_path)) {  // meta is written last: an item with its meta is complete
      ++report.already_complete;
      continue;
    }
    auto pair = ctx.make_pair(k, report);
    if (!pair) return std::unexpected(pair.error());
    const auto encode_start = Clock::now();
    std::vector<uchar> bytes;
    auto out_image = [&](const cv::Mat& m) {
      return o.png16 ? encode_16bit_linear(m) : encode_8bit(m, pair->transfer);
    };
    const std::pair<const char*, cv::Mat> files[] = {{"input", out_image(pair->composed.input)},
                                                     {"gt", out_image(pair->composed.gt)},
                                                     {"flare", out_image(pair->composed.flare)},
                                                     {"mask", pair->composed.mask}};
    for (const auto& [dir, img] : files) {
      if (auto s = encode_png(img, bytes); !s) return std::unexpected(s.error());
      if (auto s = write_bytes(o.out / dir / (name + ".png"), bytes); !s) return std::unexpected(s.error());
    }
    const std::string meta = pair->meta.dump(2) + "\n";
    if (auto s = write_bytes(meta_path, std::vector<uchar>(meta.begin(), meta.end())); !s)
      return std::unexpected(s.error());
    report.encode_seconds += since(encode_start);
    ++report.written;
    if (o.progress && since(last_print) > 0.5) {
      print_progress(report.written + report.already_complete, total, since(start), false);
      last_print = Clock::now();
    }
  }
  report.complete = total;
  report.seconds = since(start);
  report.warnings = ctx.warnings();
  report.decode_seconds = ctx.decode_seconds();
  report.compose_seconds = ctx.compose_seconds();
  report.template_seconds = ctx.template_seconds();
  if (o.progress) print_progress(report.written + report.already_complete, total, report.seconds, true);

  nlohmann::json skipped = nlohmann::json::array();
  for (const auto& s : report.skipped) skipped.push_back({{"file", s.file}, {"reason", s.reason}});
  nlohmann::json manifest = ctx.describe_run();
  manifest["items"] = items;
  manifest["skipped"] = skipped;
  report.manifest = o.out / (o.shard_count > 1 ? "manifest-shard-" + std::to_string(o.shard_index) + "-of-" +
                                                     std::to_string(o.shard_count) + ".json"
                                               : std::string("manifest.json"));
  const std::string text = manifest.dump(2) + "\n";
  if (auto s = write_bytes(report.manifest, std::vector<uchar>(text.begin(), text.end())); !s)
    return std::unexpected(s.error());
  return report;
}

}  // namespace flarerig::synth
