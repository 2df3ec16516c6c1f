// The multiview kind: start, restore, one take per step (slider move, settings read back, sharpness,
// ghost analysis), the operator's confirm between views when nobody motorised the camera.
#include "daemon/engine/kinds/multiview/multiview_kind.h"

#include <algorithm>

#include <fmt/format.h>

#include "daemon/analysis/ghost_analysis.h"
#include "daemon/analysis/sharpness.h"
#include "daemon/capture/shot_recorder.h"
#include "daemon/catalog/ghost_store.h"
#include "daemon/catalog/view_store.h"
#include "daemon/engine/camera_lock.h"
#include "drivers/core/image_io.h"

namespace flarerig {

Result<std::pair<std::unique_ptr<MultiviewKind>, Step>> MultiviewKind::begin(Catalog& catalog, Camera& camera,
                                                                             Plate* slider,
                                                                             std::unique_ptr<Plate> owned_slider,
                                                                             const MultiviewPlan& plan) {
  if (auto s = camera.open(); !s) return std::unexpected(s.error());
  auto current = camera.settings();
  if (!current) return std::unexpected(current.error());
  auto info = camera.info();
  if (!info) return std::unexpected(info.error());
  std::unique_ptr<MultiviewKind> kind(new MultiviewKind(catalog, camera, slider, std::move(owned_slider), plan));
  kind->plan_.locked = apply_request(plan.requested, *current);
  if (auto s = kind->prepare_devices(); !s) return std::unexpected(s.error());
  auto camera_id = catalog.ensure_camera(info->model, info->serial);
  if (!camera_id) return std::unexpected(camera_id.error());
  MultiviewKind* k = kind.get();
  const nlohmann::json plan_json = multiview_plan_to_json(k->plan_);
  Step first;
  first.cursor = MultiviewCursor{};
  first.activity = Activity::Operator;
  first.write = [k, plan_json, id = *camera_id](Catalog& c, Step&) -> Status {
    const auto& p = k->plan_;
    auto session = c.create_session(p.operator_name, p.notes.empty() ? "multi-view sequence" : p.notes,
                                    plan_json.dump(), id, std::nullopt);
    if (!session) return std::unexpected(session.error());
    auto scene =
        c.add_scene(*session, 0, fmt::format("multi-view sequence, {} views, {} mm apart", p.views, p.step_mm));
    if (!scene) return std::unexpected(scene.error());
    auto seq = create_view_sequence(c, *session, *scene, p.views, p.step_mm, p.slider, plan_json.dump());
    if (!seq) return std::unexpected(seq.error());
    k->session_id_ = *session;  // the kind is dropped if the start does not commit
    k->scene_id_ = *scene;
    k->sequence_id_ = *seq;
    return {};
  };
  first.log.emplace_back("multiview_started", plan_json);
  first.adopt = [k](const DurableCursor& c) { k->cursor_ = c.as<MultiviewCursor>(); };
  return std::pair{std::move(kind), std::move(first)};
}

Result<std::unique_ptr<MultiviewKind>> MultiviewKind::restore(Catalog& catalog, Camera& camera, Plate* slider,
                                                              std::unique_ptr<Plate> owned_slider,
                                                              const MultiviewPlan& plan, RowId sequence_id,
                                                              RowId session_id, RowId scene_id,
                                                              const nlohmann::json& cursor) {
  auto c = MultiviewCursor::from_json(cursor);
  if (!c) return fail(c.error().code, "view sequence " + std::to_string(sequence_id) + ": " + c.error().message);
  std::unique_ptr<MultiviewKind> kind(new MultiviewKind(catalog, camera, slider, std::move(owned_slider), plan));
  kind->cursor_ = *c;
  kind->sequence_id_ = sequence_id;
  kind->session_id_ = session_id;
  kind->scene_id_ = scene_id;
  if (!kind->plan_.locked) kind->plan_.locked = apply_request(plan.requested, ExposureSettings{});
  return kind;
}

Status MultiviewKind::persist(Catalog& catalog, const std::string& state, const nlohmann::json& cursor) {
  return save_view_sequence_state(catalog, sequence_id_, state, cursor.dump());
}

Activity MultiviewKind::activity_of(const MultiviewCursor& c) const {
  if (c.view >= plan_.views) return Activity::Finished;
  return c.in_place ? Activity::Work : Activity::Operator;
}

Status MultiviewKind::prepare_devices() {
  if (auto s = open_and_lock(camera_, *plan_.locked); !s) return s;
  slider_at_view_ = -1;
  if (!slider_) return {};
  if (auto s = slider_->open(); !s) return s;
  return slider_->home();
}

void MultiviewKind::release_devices() {
  camera_.close();
  if (slider_) slider_->close();
  slider_at_view_ = -1;
}

void MultiviewKind::watch(const Interrupt* interrupt) {
  camera_.watch(interrupt);
  if (slider_) slider_->watch(interrupt);
}

Result<Step> MultiviewKind::work() {
  if (cursor_.view >= plan_.views) return fail(ErrorCode::Internal, "the sequence has no view left to shoot");
  return shoot_view();
}

Result<Step> MultiviewKind::shoot_view() {
  const MultiviewCursor c = cursor_;
  std::optional<double> slider_mm;
  if (slider_) {
    slider_mm = slider_position_mm(plan_, c.view);
    if (slider_at_view_ != c.view) {
      if (auto s = slider_->move_to(*slider_mm, 0); !s)
        return std::unexpected(s.error());  // returns once the axis reports idle there
      slider_at_view_ = c.view;
    }
  }
  // The lock, read back before every view: a body that lost it (a dial turned, a power cycle) suspends
  // the sequence, and resume locks it again.
  auto got = camera_.settings();
  if (!got) return std::unexpected(got.error());
  if (const std::string m = lock_mismatch(*plan_.locked, *got); !m.empty())
    return fail(ErrorCode::Protocol,
                "the camera's settings changed since the lock (" + m + "): resume locks them again", true);
  const std::string stem = fmt::format("sessions/s{:04d}/views/view-{:02d}-t{}", session_id_, c.view + 1, c.take + 1);
  // A take shot before a crash but never committed was quarantined by reconcile: the name is free.
  auto taken = take_durable_shot(camera_, catalog_.root(), stem);
  if (!taken) return std::unexpected(taken.error());
  auto shot = std::make_shared<DurableShot>(std::move(*taken));
  cv::Mat linear = shot->frame.linear;
  if (linear.empty()) {
    auto img = load_linear_image(catalog_.root() / shot->relative_path);
    if (!img) return std::unexpected(img.error());
    linear = img->linear;
  }
  const double sharpness = laplacian_sharpness(linear);
  const bool accepted = c.view == 0 || sharpness >= plan_.sharpness_ratio * c.reference_sharpness;
  auto ghosts = std::make_shared<Result<GhostAnalysis>>(fail(ErrorCode::BadInput, "blurred take: not analysed"));
  if (accepted) *ghosts = analyze_ghosts_image(linear);

  MultiviewCursor next = c;
  if (accepted) {
    if (c.view == 0) next.reference_sharpness = sharpness;
    ++next.view;
    next.take = 0;
    next.in_place = slider_ != nullptr;  // a slider moves on its own; an operator is asked
  } else {
    ++next.take;
    next.in_place = next.take % plan_.max_takes != 0;  // after max_takes blurred takes, ask the operator
  }
  nlohmann::json shown = {{"view", c.view + 1},
                          {"take", c.take + 1},
                          {"path", shot->relative_path},
                          {"sharpness", sharpness},
                          {"reference_sharpness", c.view == 0 ? sharpness : c.reference_sharpness},
                          {"accepted", accepted}};
  if (slider_mm) shown["slider_mm"] = *slider_mm;
  if (accepted && *ghosts) {
    const GhostAnalysis& g = **ghosts;
    shown["light_sources"] = g.sources.size();
    shown["ghosts"] = g.fit.ghosts.size();
    shown["centre_constraint"] = to_string(g.fit.constraint);
    if (g.sources.empty())
      shown["message"] = fmt::format(
          "view {} has no light source: it is kept, but it has no ghosts to analyse (frame a lamp for the next views)",
          c.view + 1);
  } else if (accepted) {
    shown["message"] =
        fmt::format("view {}: the ghost analysis failed ({}); the view is kept", c.view + 1, ghosts->error().message);
  } else {
    shown["message"] = fmt::format(
        "view {} take {} is blurred (sharpness {:.3g}, below {:.0f} % of the first view's {:.3g}): kept as rejected, "
        "shooting it again",
        c.view + 1, c.take + 1, sharpness, plan_.sharpness_ratio * 100, c.reference_sharpness);
  }
  auto committed_view = std::make_shared<nlohmann::json>(shown);
  Step s;
  s.shot = true;
  s.boundary = accepted;  // a deferred pause lands between views
  s.cursor = next;
  s.activity = activity_of(next);
  if (!accepted) s.log.emplace_back("view_blurred", shown);
  s.write = [this, c, shot, accepted, sharpness, slider_mm, ghosts, committed_view, next](Catalog& cat,
                                                                                          Step& st) -> Status {
    CaptureRow row;
    row.kind = "view";
    row.scene_id = scene_id_;
    row.seq = c.view;
    row.take = c.take + 1;
    row.status = accepted ? "ok" : "rejected";
    std::vector<LightSource> sources;
    if (accepted && *ghosts) sources = (*ghosts)->sources;
    auto id = insert_shot_rows(cat, *shot, row, sources);
    if (!id) return std::unexpected(id.error());
    if (auto t = insert_view_take(cat, {*id, sequence_id_, c.view, c.take, slider_mm, sharpness, accepted}); !t)
      return t;
    if (accepted && *ghosts) {
      if (auto g = write_ghost_analysis(cat, *id, std::nullopt, **ghosts); !g) return g;
    }
    (*committed_view)["capture_id"] = *id;
    st.announce.push_back(
        {{"event", accepted ? "view" : "view_blurred"}, {"view", *committed_view}, {"progress", progress_of(next)}});
    return {};
  };
  s.adopt = [this, committed_view](const DurableCursor& committed) {
    cursor_ = committed.as<MultiviewCursor>();
    last_view_ = *committed_view;
  };
  return s;
}

Result<Step> MultiviewKind::answer(const std::string& method, const nlohmann::json&) {
  if (activity() != Activity::Operator)
    return fail(ErrorCode::BadInput, "the multiview sequence is not waiting for you: '" + method +
                                         "' has nothing to answer (pause, resume or abort it)");
  MultiviewCursor next = cursor_;
  if (method == "confirm" || method == "retake") {
    if (method == "retake" && cursor_.take == 0)
      return fail(ErrorCode::BadInput, "nothing to retake: confirm once the camera is in place");
    next.in_place = true;
  } else if (method == "skip") {
    if (cursor_.take == 0)
      return fail(ErrorCode::BadInput, "skip is for a view that stays blurred; confirm once the camera is in place");
    ++next.view;  // its blurred takes stay catalogued as rejected
    next.take = 0;
    next.in_place = slider_ != nullptr;
  } else {
    return fail(ErrorCode::BadInput, "a multiview sequence answers confirm, retake or skip, not '" + method + "'");
  }
  Step s;
  s.cursor = next;
  s.activity = activity_of(next);
  s.log.emplace_back(method == "skip" ? "view_skipped" : "operator_confirmed",
                     nlohmann::json{{"view", cursor_.view + 1}});
  s.adopt = [this](const DurableCursor& committed) { cursor_ = committed.as<MultiviewCursor>(); };
  return s;
}

nlohmann::json MultiviewKind::progress_of(const MultiviewCursor& c) const {
  nlohmann::json p = {{"view", std::min(c.view + 1, plan_.views)},
                      {"views", plan_.views},
                      {"take", c.take + 1},
                      {"views_done", std::min(c.view, plan_.views)}};
  std::string line = c.view >= plan_.views ? fmt::format("{} views shot", plan_.views)
                                           : fmt::format("view {}/{} · take {}", c.view + 1, plan_.views, c.take + 1);
  if (slider_ && c.view < plan_.views) {
    p["slider_mm"] = slider_position_mm(plan_, c.view);
    line += fmt::format(" · slider {} mm", slider_position_mm(plan_, c.view));
  }
  p["line"] = line;
  return p;
}

nlohmann::json MultiviewKind::prompt(EngineState state, const std::string& fault) const {
  if (state == EngineState::Suspended)
    return {
        {"kind", "fault"},
        {"text", "Device problem: " + fault + ". Fix it (cable, power, slider), then resume: the view is shot again."},
        {"options", {"resume", "abort"}}};
  if (state == EngineState::Paused)
    return {{"kind", "paused"},
            {"text", "Multiview sequence paused. Resume when ready."},
            {"options", {"resume", "abort"}}};
  if (state != EngineState::AwaitingOperator) return nullptr;
  const int view = cursor_.view + 1;
  if (cursor_.take > 0)
    return {{"kind", "blurred"},
            {"text", fmt::format("View {} stayed blurred in {} takes (camera shake, wind, focus?). Check the tripod "
                                 "and the focus, then retake — or skip the view.",
                                 view, cursor_.take)},
            {"options", {"retake", "skip", "abort"}}};
  if (cursor_.view == 0)
    return {{"kind", "position"},
            {"text",
             "Frame a static night scene with at least one light source, lock the tripod (and the slider at its "
             "start), then confirm. "
             "Exposure and focus stay locked for every view."},
            {"options", {"confirm", "abort"}}};
  return {{"kind", "move"},
          {"text", fmt::format("Move the camera {} mm along the same line, in the same direction (view {} of {}, {} mm "
                               "from the first view), "
                               "keep it level, do not touch zoom or focus; then confirm.",
                               plan_.step_mm, view, plan_.views, slider_position_mm(plan_, cursor_.view))},
          {"options", {"confirm", "abort"}}};
}

nlohmann::json MultiviewKind::status() const {
  return {{"last_view", last_view_},
          {"view_sequence_id", sequence_id_},
          {"plan", multiview_plan_to_json(plan_)},
          {"cursor", cursor_.to_json()}};
}

}  // namespace flarerig
