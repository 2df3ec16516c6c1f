// The sensor kind: start, restore, the operator's two confirms, one frame per step, the analysis.
#include "daemon/engine/kinds/sensor/sensor_kind.h"

#include <array>

#include <fmt/format.h>

#include "daemon/capture/shot_recorder.h"
#include "daemon/engine/camera_lock.h"
#include "daemon/engine/kinds/sensor/sensor_store.h"
#include "drivers/core/image_io.h"

namespace flarerig {
namespace {

int flat_frames(const SensorPlan& p) { return 2 * static_cast<int>(p.ladder.size()); }

// The cursor after the frame `c` points at was committed.
SensorCursor after_frame(const SensorPlan& p, SensorCursor c) {
  ++c.frame;
  if (c.phase == SensorPhase::Darks && c.frame >= p.darks) c = {SensorPhase::LightPanel, 0};
  if (c.phase == SensorPhase::Flats && c.frame >= flat_frames(p)) c = {SensorPhase::Analyse, 0};
  return c;
}

}  // namespace

SensorKind::~SensorKind() {
  if (lens_session_) lens_.session_ended();  // a start that never committed, or a restored run shut down
}

std::string SensorKind::frames_dir() const { return fmt::format("calibrations/s{:04d}/frames", id_); }

Activity SensorKind::activity_of(const SensorCursor& c) {
  switch (c.phase) {
    case SensorPhase::CapLens:
    case SensorPhase::LightPanel:
      return Activity::Operator;
    case SensorPhase::Done:
      return Activity::Finished;
    default:
      return Activity::Work;
  }
}

Result<std::pair<std::unique_ptr<SensorKind>, Step>> SensorKind::begin(Catalog& catalog, Camera& camera,
                                                                       LensOperator& lens, const SensorPlan& plan) {
  if (auto s = camera.open(); !s) return std::unexpected(s.error());
  auto current = camera.settings();
  if (!current) return std::unexpected(current.error());
  auto info = camera.info();
  if (!info) return std::unexpected(info.error());
  std::unique_ptr<SensorKind> kind(new SensorKind(catalog, camera, lens, plan));
  kind->plan_.locked = apply_request(plan.requested, *current);  // the night's settings
  if (auto s = kind->prepare_devices(); !s) return std::unexpected(s.error());
  auto camera_id = catalog.ensure_camera(info->model, info->serial);
  if (!camera_id) return std::unexpected(camera_id.error());
  lens.session_began(kind->name(), "");
  kind->lens_session_ = true;
  SensorKind* k = kind.get();
  const nlohmann::json plan_json = sensor_plan_to_json(k->plan_);
  Step first;
  first.cursor = SensorCursor{};
  first.activity = Activity::Operator;
  first.write = [k, plan_json, id = *camera_id](Catalog& c, Step&) -> Status {
    auto session =
        c.create_session(k->plan_.operator_name, k->plan_.notes.empty() ? "sensor calibration" : k->plan_.notes,
                         plan_json.dump(), id, std::nullopt);
    if (!session) return std::unexpected(session.error());
    auto row = create_sensor_calibration(c, *session, id, *k->plan_.locked, plan_json.dump());
    if (!row) return std::unexpected(row.error());
    k->session_id_ = *session;  // the kind is dropped if the start does not commit
    k->id_ = *row;
    return {};
  };
  first.log.emplace_back("sensor_started", plan_json);
  first.adopt = [k](const DurableCursor& c) { k->cursor_ = c.as<SensorCursor>(); };
  return std::pair{std::move(kind), std::move(first)};
}

Result<std::unique_ptr<SensorKind>> SensorKind::restore(Catalog& catalog, Camera& camera, LensOperator& lens, RowId id,
                                                        RowId session_id, const SensorPlan& plan,
                                                        const SensorCursor& cursor) {
  std::unique_ptr<SensorKind> kind(new SensorKind(catalog, camera, lens, plan));
  kind->cursor_ = cursor;
  kind->id_ = id;
  kind->session_id_ = session_id;
  if (!kind->plan_.locked) kind->plan_.locked = apply_request(plan.requested, ExposureSettings{});
  lens.session_began(kind->name(), "");
  kind->lens_session_ = true;
  kind->cover_for(cursor);  // what the operator had put on the lens
  return kind;
}

Status SensorKind::persist(Catalog& catalog, const std::string& state, const nlohmann::json& cursor) {
  return save_sensor_state(catalog, id_, state, cursor.dump());
}

Status SensorKind::prepare_devices() { return open_and_lock(camera_, *plan_.locked); }

void SensorKind::cover_for(const SensorCursor& c) {
  switch (c.phase) {
    case SensorPhase::Darks:
    case SensorPhase::LightPanel:  // still capped until the operator confirms the panel
      lens_.cover_lens(LensCover::Cap);
      break;
    case SensorPhase::Flats:
    case SensorPhase::Analyse:
      lens_.cover_lens(LensCover::LightPanel);
      break;
    default:
      lens_.cover_lens(LensCover::None);
  }
}

Result<Step> SensorKind::answer(const std::string& method, const nlohmann::json&) {
  if (method != "confirm")
    return fail(ErrorCode::BadInput, "a sensor calibration answers confirm, not '" + method + "'");
  SensorCursor next = cursor_;
  if (cursor_.phase == SensorPhase::CapLens) {
    next = {SensorPhase::Darks, 0};
  } else if (cursor_.phase == SensorPhase::LightPanel) {
    next = {SensorPhase::Flats, 0};
  } else {
    return fail(ErrorCode::BadInput, "nothing to confirm: the sensor calibration is shooting");
  }
  Step s;
  s.cursor = next;
  s.activity = activity_of(next);
  s.log.emplace_back("confirmed", nlohmann::json{{"phase", next.to_json()["phase"]}});
  s.adopt = [this](const DurableCursor& c) {
    cursor_ = c.as<SensorCursor>();
    cover_for(cursor_);  // the operator's hands, for the sim
  };
  return s;
}

Result<Step> SensorKind::work() {
  if (cursor_.phase == SensorPhase::Analyse) return analyse();
  return shoot();
}

Result<Step> SensorKind::shoot() {
  const SensorCursor c = cursor_;
  const bool dark = c.phase == SensorPhase::Darks;
  ExposureSettings e = *plan_.locked;
  if (!dark) e.shutter_s *= plan_.ladder[static_cast<size_t>(c.frame / 2)];
  if (auto s = camera_.lock(e); !s) return std::unexpected(s.error());
  const std::string stem = dark ? fmt::format("{}/dark-{:03d}", frames_dir(), c.frame)
                                : fmt::format("{}/flat-e{:02d}-{}", frames_dir(), c.frame / 2, c.frame % 2);
  // A frame shot before a crash but never committed was quarantined by reconcile: the name is free.
  auto taken = take_durable_shot(camera_, catalog_.root(), stem);
  if (!taken) return std::unexpected(taken.error());
  auto shot = std::make_shared<DurableShot>(std::move(*taken));
  const SensorCursor next = after_frame(plan_, c);
  auto shown = std::make_shared<nlohmann::json>();
  Step s;
  s.shot = true;
  s.boundary = next.phase != c.phase || (!dark && next.frame % 2 == 0);  // a pause lands between pairs
  s.cursor = next;
  s.activity = activity_of(next);
  s.write = [this, c, shot, dark, e, shown, next](Catalog& cat, Step& st) -> Status {
    CaptureRow row;
    row.kind = dark ? "dark" : "flat";
    row.seq = c.frame;
    auto id = insert_shot_rows(cat, *shot, row, {});
    if (!id) return std::unexpected(id.error());
    if (auto l = link_sensor_frame(cat, *id, id_, row.kind, c.frame); !l) return l;
    *shown = {{"capture_id", *id}, {"path", shot->relative_path}, {"kind", row.kind}, {"exposure_s", e.shutter_s}};
    st.announce.push_back({{"event", "sensor_frame"}, {"frame", *shown}, {"progress", progress_of(next)}});
    return {};
  };
  s.adopt = [this, shown](const DurableCursor& committed) {
    cursor_ = committed.as<SensorCursor>();
    if (cursor_.phase != SensorPhase::Flats && cursor_.phase != SensorPhase::Darks) cover_for(cursor_);
    last_frame_ = *shown;
  };
  return s;
}

Result<Step> SensorKind::analyse() {
  auto frames = sensor_frames(catalog_, id_);
  if (!frames) return std::unexpected(frames.error());
  // The frames are read as the analysis needs them (two at a time), never all at once: 26 colour frames of
  // 24 MP would be 7.5 GB. A frame that cannot be read (lost, or marked missing by reconcile) ends the run
  // with that reason below, like any failed analysis: resuming could never get past it.
  std::vector<std::string> dark_paths;
  std::vector<std::array<std::string, 2>> flat_paths(plan_.ladder.size());
  SensorFrames in;
  for (const auto& f : *frames) {
    if (f.kind == "dark") {
      dark_paths.push_back(f.path);
    } else if (f.idx / 2 < static_cast<int>(flat_paths.size())) {
      flat_paths[static_cast<size_t>(f.idx / 2)][static_cast<size_t>(f.idx % 2)] = f.path;
    }
  }
  in.darks = static_cast<int>(dark_paths.size());
  for (size_t j = 0; j < flat_paths.size(); ++j)
    if (!flat_paths[j][0].empty() && !flat_paths[j][1].empty())
      in.flat_shutter_s.push_back(plan_.locked->shutter_s * plan_.ladder[j]);
  std::erase_if(flat_paths, [](const auto& p) { return p[0].empty() || p[1].empty(); });
  SensorAnalysisOptions options;
  options.hot_sigma = plan_.hot_sigma;
  auto load = [this, &options](const std::string& path) -> Result<cv::Mat> {
    auto img = load_linear_image(catalog_.root() / path);
    if (!img) return fail(img.error().code, path + ": " + img.error().message);
    if (img->source_bit_depth > 0) options.bit_depth = img->source_bit_depth;
    return std::move(img->linear);
  };
  in.dark = [&](int i) { return load(dark_paths[static_cast<size_t>(i)]); };
  in.flat = [&](int rung, int which) {
    return load(flat_paths[static_cast<size_t>(rung)][static_cast<size_t>(which)]);
  };
  // load() records the frames' bit depth in `options` as it reads them; the analysis uses it last (e_per_dn).
  auto outcome = analyse_sensor_frames(in, options);
  auto result = std::make_shared<nlohmann::json>();
  // The frames are safe and catalogued either way; a failed analysis ends the run with its reason.
  *result = outcome ? outcome->to_json() : nlohmann::json{{"error", outcome.error().message}};
  Step s;
  s.boundary = true;
  s.cursor = SensorCursor{SensorPhase::Done, 0};
  s.activity = Activity::Finished;
  s.log.emplace_back(outcome ? "sensor_done" : "sensor_analysis_failed", *result);
  if (outcome) s.write = [this, o = *outcome](Catalog& cat, Step&) { return store_sensor_result(cat, id_, o); };
  s.announce.push_back({{"event", "sensor_done"}, {"result", *result}});
  s.adopt = [this, result](const DurableCursor& committed) {
    cursor_ = committed.as<SensorCursor>();
    result_ = *result;
  };
  return s;
}

void SensorKind::on_end() {
  if (!lens_session_) return;
  lens_.cover_lens(LensCover::None);
  lens_.session_ended();
  lens_session_ = false;
}

nlohmann::json SensorKind::progress_of(const SensorCursor& c) const {
  const int total = plan_.darks + flat_frames(plan_);
  int done = 0;
  if (c.phase == SensorPhase::Darks) done = c.frame;
  if (c.phase == SensorPhase::LightPanel) done = plan_.darks;
  if (c.phase == SensorPhase::Flats) done = plan_.darks + c.frame;
  if (c.phase == SensorPhase::Analyse || c.phase == SensorPhase::Done) done = total;
  return {{"phase", c.to_json()["phase"]},
          {"frames_done", done},
          {"frames", total},
          {"darks", plan_.darks},
          {"flat_exposures", plan_.ladder.size()}};
}

nlohmann::json SensorKind::prompt(EngineState state, const std::string& fault) const {
  if (state == EngineState::Suspended)
    return {{"kind", "fault"},
            {"text", "Device problem: " + fault + ". Fix it (cable, power), then resume."},
            {"options", {"resume", "abort"}}};
  if (state == EngineState::Paused)
    return {{"kind", "paused"},
            {"text", "Sensor calibration paused. Resume when ready."},
            {"options", {"resume", "abort"}}};
  if (cursor_.phase == SensorPhase::CapLens)
    return {{"kind", "cap_lens"},
            {"text", fmt::format("Cap the lens: no light may reach the sensor for {} dark frames. Confirm when capped.",
                                 plan_.darks)},
            {"options", {"confirm"}}};
  if (cursor_.phase == SensorPhase::LightPanel)
    return {{"kind", "light_panel"},
            {"text",
             "Take the cap off and put the light panel / diffuser on, evenly lit and filling the frame. "
             "Confirm when it is on."},
            {"options", {"confirm"}}};
  return nullptr;
}

nlohmann::json SensorKind::status() const {
  return {{"last_frame", last_frame_},
          {"result", result_},
          {"plan", sensor_plan_to_json(plan_)},
          {"cursor", cursor_.to_json()}};
}

}  // namespace flarerig
