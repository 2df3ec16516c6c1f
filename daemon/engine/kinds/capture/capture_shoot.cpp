// The capture kind's shooting steps: the shot is durable on disk before its step exists, and its row,
// pair, event and the advanced cursor commit in one transaction (a crash leaves the step to be shot again).
#include <cmath>
#include <algorithm>
#include <future>

#include <fmt/format.h>

#include "daemon/capture/shot_recorder.h"
#include "daemon/catalog/progress.h"
#include "daemon/engine/kinds/capture/capture_kind.h"
#include "daemon/analysis/static_check_input.h"
#include "drivers/core/image_io.h"

namespace flarerig {
namespace {

std::string take_suffix(int take) { return take > 1 ? fmt::format("-t{}", take) : ""; }

bool is_jpeg(const std::filesystem::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext == ".jpg" || ext == ".jpeg";
}

}  // namespace

// What the static check reads of a shot, the same way for the GT and every flare shot of a camera: a JPEG
// file decoded as luma only (load_for_static_check: 2.8x faster than a colour decode at 24 MP), anything
// else as the luminance of its linear pixels (in memory when the camera rendered them, else decoded).
Result<cv::Mat> CaptureKind::check_input(const std::filesystem::path& file, const cv::Mat& in_memory) {
  if (!in_memory.empty() && !is_jpeg(file)) return to_luminance(in_memory);
  auto img = load_for_static_check(file);
  if (!img) return std::unexpected(img.error());
  return img->linear;
}

std::string CaptureKind::scene_dir(const Cursor& c) const {
  return fmt::format("sessions/s{:04d}/scene-{:02d}", session_id_, c.scene + 1);
}

Result<Step> CaptureKind::work() {
  switch (cursor_.phase) {
    case Phase::Gt:
      return shoot_gt();
    case Phase::Shoot:
      return shoot_flare();
    case Phase::ClosingGt:
      return shoot_closing_gt();
    default:
      return fail(ErrorCode::Internal, "the capture session has nothing to shoot in phase " + to_string(cursor_.phase));
  }
}

Result<Step> CaptureKind::shoot_gt() {
  if (!settings_checked_)
    if (auto s = prepare_devices(); !s) return std::unexpected(s.error());  // lock + read back before every GT series
  const Cursor c = cursor_;
  const std::string stem =
      fmt::format("{}/gt-{:02d}{}", scene_dir(c), c.gt_shot + 1, c.gt_take > 1 ? fmt::format("-v{}", c.gt_take) : "");
  auto taken = take_durable_shot(camera_, catalog_.root(), stem);
  if (!taken) return std::unexpected(taken.error());
  auto shot = std::make_shared<DurableShot>(std::move(*taken));
  auto sources = detect_light_sources(to_luminance(shot->frame.linear));
  cv::Mat reference;  // the first GT of a series is what every check of the series reads
  if (c.gt_shot == 0) {
    auto in = check_input(shot->frame.path, shot->frame.linear);
    if (!in) return std::unexpected(in.error());
    reference = *in;
  }
  auto shown = std::make_shared<nlohmann::json>();
  Step s;
  s.shot = true;
  s.write = [this, c, shot, sources, shown](Catalog& cat, Step& st) -> Status {
    CaptureRow row;
    row.scene_id = c.scene_id;
    row.kind = "gt";
    row.seq = c.gt_shot;
    row.take = std::max(1, c.gt_take);
    auto id = insert_shot_rows(cat, *shot, row, sources);
    if (!id) return std::unexpected(id.error());
    const Cursor next = after_gt_shot(plan_, c, *id);
    st.cursor = next;
    st.activity = activity_of(next);
    st.boundary = next.phase != Phase::Gt;
    *shown = {{"kind", "gt"}, {"path", shot->relative_path}, {"capture_id", *id}, {"light_sources", sources.size()}};
    st.log.emplace_back("shot", nlohmann::json{{"capture_id", *id}, {"kind", "gt"}, {"path", shot->relative_path}});
    st.announce.push_back({{"event", "shot"}, {"shot", *shown}, {"progress", progress_of(next)}});
    return {};
  };
  s.adopt = [this, c, shot, shown, reference](const DurableCursor& committed) {
    cursor_ = committed.as<Cursor>();
    if (c.gt_shot == 0) {
      gt_linear_ = reference;
      gt_exposure_ = shot->frame.metadata.exposure;
    }
    last_shot_ = *shown;
  };
  return s;
}

// Pipelined: the pending shot (captured by the previous step) is decoded, its light sources found and
// it is checked on its own thread while this step captures the next one, which the camera hands over
// undecoded (the capture loop never waits for a decode). Both results commit together, in shot order: the
// new shot's row, the pending shot's pair and light sources. A rejected pending shot sends the cursor back
// to it, and the shot captured meanwhile is kept as rejected (never paired, shot again).
Result<Step> CaptureKind::shoot_flare() {
  const Cursor c = cursor_;
  const bool checking = c.pending_capture_id != 0;
  const bool capturing = c.shot < plan_.shots;
  std::string pending_path;
  std::optional<std::future<Result<PendingCheck>>> check;
  if (checking) {
    auto stored = load_capture(catalog_, c.pending_capture_id);
    if (!stored) return std::unexpected(stored.error());
    pending_path = stored->path;
    // In memory when the camera rendered it (the sim); otherwise decoded from disk on the check's thread
    // (also after a restart). The task reads only the GT and its arguments, which nothing changes until
    // this step has committed.
    cv::Mat in_memory = pending_cached_id_ == c.pending_capture_id ? pending_linear_ : cv::Mat();
    check = std::async(std::launch::async,
                       [this, file = catalog_.root() / stored->path, in_memory, exposure = stored->exposure] {
                         return check_pending(file, in_memory, exposure);
                       });
  }
  std::shared_ptr<DurableShot> shot;
  if (capturing) {
    const std::string stem = fmt::format("{}/flare-d{:02d}-{}-{:02d}{}", scene_dir(c), c.degradation + 1,
                                         c.degradation_kind, c.shot + 1, take_suffix(c.take));
    camera_.set_decode(false);
    auto taken = take_durable_shot(camera_, catalog_.root(), stem);
    camera_.set_decode(true);
    if (!taken) return std::unexpected(taken.error());  // the check's thread is joined by the future
    shot = std::make_shared<DurableShot>(std::move(*taken));
  }
  std::optional<ShotVerdict> verdict;
  StaticCheckResult checked;
  std::vector<LightSource> pending_sources;
  if (check) {
    auto done = check->get();
    if (!done) return std::unexpected(done.error());  // the pending file cannot be read: nothing commits
    checked = std::move(done->result);
    pending_sources = std::move(done->sources);
    const bool undetermined = checked.verdict == StaticVerdict::Undetermined;
    verdict =
        ShotVerdict{checked.is_static, undetermined, undetermined ? "undetermined: " + checked.reason : checked.reason,
                    checked.advice,    checked.dx,   checked.dy};
  }
  auto shown = std::make_shared<std::vector<nlohmann::json>>();
  Step s;
  s.shot = capturing;
  s.write = [this, c, shot, pending_sources, verdict, checked, pending_path, shown](Catalog& cat, Step& st) -> Status {
    RowId captured = 0;
    if (shot) {
      CaptureRow row;
      row.scene_id = c.scene_id;
      row.degradation_id = c.degradation_id;
      row.kind = "flare";
      row.seq = c.shot;
      row.take = c.take;
      // No pair and no light sources yet: both come with its check, during the next capture.
      auto id = insert_shot_rows(cat, *shot, row, {});
      if (!id) return std::unexpected(id.error());
      captured = *id;
    }
    if (verdict) {
      const auto& r = checked;
      if (auto ls = cat.insert_light_sources(c.pending_capture_id, to_rows(pending_sources)); !ls) return ls;
      PairRow pair{c.gt_capture_id,
                   c.pending_capture_id,
                   r.dx,
                   r.dy,
                   r.rotation_deg,
                   std::clamp(r.confidence, 0.0, 1.0),
                   r.scene_change,
                   r.settings_match,
                   verdict->accepted ? "accepted" : "rejected",
                   verdict->reason,
                   ""};
      auto p = cat.insert_pair(pair);
      if (!p) return std::unexpected(p.error());
      if (!verdict->accepted)
        if (auto u = set_capture_status(cat, c.pending_capture_id, "rejected"); !u) return u;
      const Cursor next_for_count = after_flare_step(plan_, c, verdict, captured);
      shown->push_back({{"kind", "flare"},
                        {"path", pending_path},
                        {"capture_id", c.pending_capture_id},
                        {"pair_id", *p},
                        {"degradation", c.degradation_kind},
                        {"accepted", verdict->accepted},
                        {"dx", r.dx},
                        {"dy", r.dy},
                        {"rotation_deg", r.rotation_deg},
                        {"confidence", r.confidence},
                        {"scene_change", r.scene_change},
                        {"reason", verdict->reason},
                        {"same_motion_again", next_for_count.same_motion_rejects > 1},
                        {"verdict", to_string(r.verdict)},
                        {"sigma_px", r.sigma_px},
                        {"advice", r.advice},
                        {"crb_px", std::isfinite(r.crb_px) ? nlohmann::json(r.crb_px) : nlohmann::json(nullptr)},
                        {"light_sources", pending_sources.size()}});
      st.log.emplace_back("shot", nlohmann::json{{"capture_id", c.pending_capture_id},
                                                 {"pair_id", *p},
                                                 {"kind", "flare"},
                                                 {"verdict", pair.verdict},
                                                 {"reason", pair.reason}});
      if (!verdict->accepted && captured) {
        if (auto u = set_capture_status(cat, captured, "rejected"); !u) return u;
        const std::string why =
            fmt::format("taken while shot {} was checked; that shot was rejected, so this one is shot again after it",
                        c.pending_shot + 1);
        shown->push_back({{"kind", "flare"},
                          {"path", shot->relative_path},
                          {"capture_id", captured},
                          {"degradation", c.degradation_kind},
                          {"accepted", false},
                          {"reason", why},
                          {"invalidated", true}});
        st.log.emplace_back("shot_invalidated", nlohmann::json{{"capture_id", captured}, {"reason", why}});
      }
    }
    const Cursor next = after_flare_step(plan_, c, verdict, captured);
    st.cursor = next;
    st.activity = activity_of(next);
    st.boundary = next.phase != Phase::Shoot;
    for (const auto& e : *shown)
      st.announce.push_back({{"event", "shot"}, {"shot", e}, {"progress", progress_of(next)}});
    return {};
  };
  s.adopt = [this, shot, shown](const DurableCursor& committed) {
    cursor_ = committed.as<Cursor>();
    // The frame just captured is the next one to check: kept only if the camera handed its pixels over.
    pending_cached_id_ =
        shot && cursor_.pending_capture_id != 0 && !shot->frame.linear.empty() ? cursor_.pending_capture_id : 0;
    pending_linear_ = pending_cached_id_ != 0 ? shot->frame.linear : cv::Mat();
    if (!shown->empty()) last_shot_ = shown->front();
  };
  return s;
}

Result<CaptureKind::PendingCheck> CaptureKind::check_pending(const std::filesystem::path& file, cv::Mat frame,
                                                             const ExposureSettings& exposure) const {
  auto in = check_input(file, frame);
  if (!in) return std::unexpected(in.error());
  frame = *in;
  PendingCheck out;
  out.sources = detect_light_sources(to_luminance(frame));
  auto check = check_static(gt_linear_, frame, check_options(), &gt_exposure_, &exposure);
  if (check) {
    out.result = std::move(*check);
    return out;
  }
  // No measurement (no common structure under heavy flare, an all-dark frame): the check cannot tell,
  // which is not the same as "moved". The frame is kept, never paired as good, and the operator asked.
  out.result.is_static = false;
  out.result.verdict = StaticVerdict::Undetermined;
  out.result.reason = "no measurement: " + check.error().message;
  out.result.advice = "retake; if it happens again, frame more texture (facades, windows) or expose longer";
  return out;
}

Result<Step> CaptureKind::shoot_closing_gt() {
  const Cursor c = cursor_;
  auto taken =
      take_durable_shot(camera_, catalog_.root(), fmt::format("{}/gt-closing{}", scene_dir(c), take_suffix(c.take)));
  if (!taken) return std::unexpected(taken.error());
  auto shot = std::make_shared<DurableShot>(std::move(*taken));
  auto closing = check_input(shot->frame.path, shot->frame.linear);
  if (!closing) return std::unexpected(closing.error());
  auto check = check_static(gt_linear_, *closing, check_options(), &gt_exposure_, &shot->frame.metadata.exposure);
  const bool same = check && check->is_static;
  auto sources = detect_light_sources(to_luminance(shot->frame.linear));
  auto verdict =
      std::make_shared<nlohmann::json>(nlohmann::json{{"kind", "closing_gt"},
                                                      {"path", shot->relative_path},
                                                      {"scene_unchanged", same},
                                                      {"reason", check ? check->reason : check.error().message}});
  if (check) {
    (*verdict)["dx"] = check->dx;
    (*verdict)["dy"] = check->dy;
    (*verdict)["scene_change"] = check->scene_change;
  }
  Step s;
  s.shot = true;
  s.boundary = true;
  const Cursor next = after_closing_gt(plan_, c);
  s.cursor = next;
  s.activity = activity_of(next);
  s.write = [this, c, shot, sources, same, verdict, next](Catalog& cat, Step& st) -> Status {
    CaptureRow row;
    row.scene_id = c.scene_id;
    row.kind = "gt";
    row.seq = plan_.gt_shots;  // after the opening series
    row.take = c.take;
    row.status = same ? "ok" : "rejected";
    auto id = insert_shot_rows(cat, *shot, row, sources);
    if (!id) return std::unexpected(id.error());
    (*verdict)["capture_id"] = *id;
    st.log.emplace_back("closing_gt", *verdict);
    st.announce.push_back({{"event", "shot"}, {"shot", *verdict}, {"progress", progress_of(next)}});
    return {};
  };
  s.adopt = [this, verdict](const DurableCursor& committed) {
    cursor_ = committed.as<Cursor>();
    last_shot_ = *verdict;
  };
  return s;
}

}  // namespace flarerig
