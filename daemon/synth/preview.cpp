// The preview sheet: one background, every variant side by side (input above, flare layer below), labelled.
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "daemon/synth/synth_context.h"

namespace flarerig::synth {

Status write_preview(const SynthOptions& options, const std::filesystem::path& sheet) {
  SynthOptions o = options;
  std::vector<Variant> variants = {Variant::Base};
  if (!o.reflective.empty()) variants = {Variant::Base, Variant::R, Variant::Rp, Variant::Mr, Variant::Mrp};
  o.variant = variants.back();
  o.count = 1;
  auto ctx = SynthContext::open(o);
  if (!ctx) return std::unexpected(ctx.error());
  constexpr int kTile = 320, kLabel = 34;
  const int cols = static_cast<int>(variants.size());
  cv::Mat out(kLabel + 2 * kTile + 4, cols * (kTile + 4), CV_8UC3, cv::Scalar(40, 40, 40));
  SynthReport report;
  for (int i = 0; i < cols; ++i) {
    // The same item number: the same background crop, gamma and augmentation draws for every variant.
    auto made = (*ctx)->make_pair(0, variants[static_cast<size_t>(i)], report);
    if (!made) return std::unexpected(made.error());
    const int x = i * (kTile + 4) + 2;
    int row = 0;
    for (const cv::Mat& layer : {made->composed.input, made->composed.flare}) {
      cv::Mat tile;
      cv::resize(encode_8bit(layer, made->transfer), tile, cv::Size(kTile, kTile), 0, 0, cv::INTER_AREA);
      tile.copyTo(out(cv::Rect(x, kLabel + row * (kTile + 4), kTile, kTile)));
      ++row;
    }
    // The optical centre and the source -> ghost lines of the centrosymmetric variants.
    const double f = double(kTile) / o.size;
    const auto& meta = made->meta;
    const cv::Point2d c(meta["optical_centre"][0].get<double>() * f + x,
                        meta["optical_centre"][1].get<double>() * f + kLabel);
    cv::drawMarker(out, c, cv::Scalar(0, 255, 255), cv::MARKER_CROSS, 12, 1);
    std::string label = to_string(variants[static_cast<size_t>(i)]) + "  (" +
                        std::to_string(meta["light_sources"].size()) + " src, " +
                        std::to_string(meta["ghosts"].size()) + " ghosts)";
    cv::putText(out, label, {x + 6, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  }
  cv::putText(out, "flare", {6, kLabel + kTile + 22}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(200, 200, 200), 1,
              cv::LINE_AA);
  try {
    if (!cv::imwrite(sheet.string(), out)) return fail(ErrorCode::Io, "cannot write " + sheet.string());
  } catch (const cv::Exception& e) {
    return fail(ErrorCode::Io, "cannot write " + sheet.string() + ": " + e.what());
  }
  return {};
}

}  // namespace flarerig::synth
