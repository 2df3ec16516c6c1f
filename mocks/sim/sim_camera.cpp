// SimCamera: settings, fault schedule, render -> expose -> write a 16-bit PNG like a download would.
#include "mocks/sim/sim_camera.h"

#include <chrono>
#include <fstream>
#include <optional>
#include <thread>

#include <charconv>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "drivers/core/image_io.h"

namespace flarerig::sim {
namespace {

Result<double> parse_number(const std::string& text) {
  double v = 0;
  auto [p, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || p != text.data() + text.size())
    return fail(ErrorCode::BadInput, "not a number: '" + text + "'");
  return v;
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, sep);) out.push_back(item);
  return out;
}

}  // namespace

Result<std::vector<ScheduledFault>> parse_faults(const std::string& spec) {
  std::vector<ScheduledFault> out;
  if (spec.empty()) return out;
  for (const auto& item : split(spec, ',')) {
    auto at = item.find('@');
    if (at == std::string::npos) return fail(ErrorCode::BadInput, "fault '" + item + "' needs @SHOT, e.g. bump@3");
    std::string name = item.substr(0, at);
    auto fields = split(item.substr(at + 1), ':');
    if (fields.empty()) return fail(ErrorCode::BadInput, "fault '" + item + "' needs a shot number");
    auto shot = parse_number(fields[0]);
    if (!shot || *shot < 1) return fail(ErrorCode::BadInput, "fault '" + item + "': shot must be a number >= 1");
    ScheduledFault f{ScheduledFault::Kind::Bump, static_cast<int>(*shot), {2.5, -1.5, 0.05}, 0.6};
    if (name == "bump") {
      double* targets[] = {&f.bump.dx, &f.bump.dy, &f.bump.rotation_deg};
      for (size_t i = 1; i < fields.size() && i <= 3; ++i) {
        auto v = parse_number(fields[i]);
        if (!v) return fail(ErrorCode::BadInput, "fault '" + item + "': " + v.error().message);
        *targets[i - 1] = *v;
      }
    } else if (name == "object") {
      f.kind = ScheduledFault::Kind::MovingObject;
    } else if (name == "flicker") {
      f.kind = ScheduledFault::Kind::Flicker;
    } else if (name == "blur") {
      f.kind = ScheduledFault::Kind::Blur;
      if (fields.size() > 1) {
        auto v = parse_number(fields[1]);
        if (!v || *v <= 0)
          return fail(ErrorCode::BadInput, "fault '" + item + "': the blur sigma must be a number > 0");
        f.blur_px = *v;
      }
    } else if (name == "drop") {
      f.kind = ScheduledFault::Kind::DroppedFrame;
    } else if (name == "disconnect") {
      f.kind = ScheduledFault::Kind::Disconnect;
    } else {
      return fail(ErrorCode::BadInput,
                  "unknown fault '" + name + "' (known: bump, object, flicker, drop, disconnect, blur)");
    }
    out.push_back(f);
  }
  return out;
}

SimCamera::SimCamera(std::shared_ptr<optics::SimWorld> world, SimCameraOptions options)
    : world_(std::move(world)), options_(std::move(options)) {
  settings_.iso = 400;
  settings_.shutter_s = 0.25;
  settings_.aperture_f = 8.0;
  settings_.focal_length_mm = 35.0;
  settings_.white_balance = "daylight";
  load_state();
}

// One line, "flarerig-sim-camera 1 SHOTS DX DY ROT": a missing or unreadable file is a fresh camera.
void SimCamera::load_state() {
  if (options_.state_file.empty()) return;
  std::ifstream in(options_.state_file);
  std::string magic;
  int version = 0, shots = 0;
  optics::Pose pose;
  if (in >> magic >> version >> shots >> pose.dx >> pose.dy >> pose.rotation_deg && magic == "flarerig-sim-camera" &&
      version == 1 && shots >= 0) {
    shots_ = shots;
    pose_ = pose;
  }
}

// Written (temp + rename) when a shot number is taken, before the shot can fail or the process die: a
// fault that fired stays fired.
void SimCamera::save_state() const {
  if (options_.state_file.empty()) return;
  std::error_code ec;
  std::filesystem::create_directories(options_.state_file.parent_path(), ec);
  const auto tmp = std::filesystem::path(options_.state_file.string() + ".tmp");
  {
    std::ofstream out(tmp, std::ios::trunc);
    out.precision(17);
    out << "flarerig-sim-camera 1 " << shots_ << ' ' << pose_.dx << ' ' << pose_.dy << ' ' << pose_.rotation_deg
        << '\n';
    if (!out) return;
  }
  std::filesystem::rename(tmp, options_.state_file, ec);
}

Status SimCamera::open() {
  disconnected_ = false;  // a disconnect fault is transient: the operator has plugged the cable back in
  open_ = true;
  return {};
}

Result<CameraInfo> SimCamera::info() {
  if (!open_) return fail(ErrorCode::Disconnected, "sim camera is not open", true);
  return CameraInfo{"flarerig SimCam", options_.serial, "sim"};
}

Result<ExposureSettings> SimCamera::settings() {
  if (!open_) return fail(ErrorCode::Disconnected, "sim camera is not open", true);
  return settings_;
}

Status SimCamera::lock(const ExposureSettings& s) {
  if (!open_) return fail(ErrorCode::Disconnected, "sim camera is not open", true);
  if (s.iso < 50 || s.iso > 102400) return fail(ErrorCode::BadInput, "ISO out of range");
  if (s.shutter_s <= 0 || s.shutter_s > 60) return fail(ErrorCode::BadInput, "shutter out of range");
  if (s.aperture_f < 1 || s.aperture_f > 32) return fail(ErrorCode::BadInput, "aperture out of range");
  settings_ = s;
  return {};
}

std::string SimCamera::psf_key() const {
  const optics::LensState& lens = world_->lens;
  std::ostringstream key;
  key << lens.name << '/' << lens.seed << '/' << settings_.aperture_f << '/' << lens.dust.size() << '/'
      << lens.oil.coverage << '/' << lens.glass.distance_mm << '/' << lens.glass.radius_mm;
  return key.str();
}

const optics::PsfSet& SimCamera::current_psf() {
  const std::string key = psf_key();
  auto it = psf_cache_.find(key);
  if (it != psf_cache_.end()) return it->second;
  if (world_->lens.glass.field_dependent())
    return psf_cache_.emplace(key, current_field_psf().at_shift({0, 0})).first->second;
  optics::PupilGrid grid = options_.grid;
  grid.oversampling = options_.grid.oversampling * settings_.aperture_f / 8.0;  // diffraction grows with N
  return psf_cache_.emplace(key, optics::make_psf_set(world_->lens, grid)).first->second;
}

optics::FieldPsf& SimCamera::current_field_psf() {
  const std::string key = psf_key();
  auto it = field_cache_.find(key);
  if (it != field_cache_.end()) return *it->second;
  optics::PupilGrid grid = options_.grid;
  grid.oversampling = options_.grid.oversampling * settings_.aperture_f / 8.0;
  // The beam's footprint on the glass is the entrance pupil at the locked aperture, f / N across: a source's
  // footprint shift d tan(theta) is a larger part of it at f/16 than at f/4.
  optics::LensState lens = world_->lens;
  lens.glass.footprint_radius_mm = optics::FieldOptics{}.focal_length_mm / (2 * settings_.aperture_f);
  if (lens.glass.radius_mm < lens.glass.footprint_radius_mm) lens.glass.radius_mm = lens.glass.footprint_radius_mm;
  return *field_cache_.emplace(key, std::make_unique<optics::FieldPsf>(lens, grid)).first->second;
}

Result<Frame> SimCamera::capture(const std::filesystem::path& download_path) {
  if (disconnected_ || !open_) return fail(ErrorCode::Disconnected, "sim camera is not connected", true);
  for (auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(options_.capture_ms);
       std::chrono::steady_clock::now() < end;) {
    if (interrupted())
      return fail(ErrorCode::Interrupted, "the capture was interrupted before the camera delivered its file");
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const int shot = ++shots_;
  optics::SceneFaults faults;
  std::optional<Error> failed;
  for (const auto& f : options_.faults) {
    if (f.at_shot != shot || failed) continue;
    switch (f.kind) {
      case ScheduledFault::Kind::Bump:
        pose_ = f.bump;
        break;
      case ScheduledFault::Kind::MovingObject:
        faults.moving_object = true;
        break;
      case ScheduledFault::Kind::Flicker:
        faults.source_flicker = f.flicker;
        break;
      case ScheduledFault::Kind::DroppedFrame:
        failed = Error{ErrorCode::Io, "sim camera dropped frame " + std::to_string(shot), true};
        break;
      case ScheduledFault::Kind::Disconnect:
        disconnected_ = true;
        open_ = false;
        failed = Error{ErrorCode::Disconnected, "sim camera disconnected during shot " + std::to_string(shot), true};
        break;
      case ScheduledFault::Kind::Blur:
        break;  // applied to the rendered image below
    }
  }
  save_state();
  if (failed) return std::unexpected(*failed);
  faults.pose = pose_;
  double blur_px = 0;
  for (const auto& f : options_.faults)
    if (f.at_shot == shot && f.kind == ScheduledFault::Kind::Blur) blur_px = f.blur_px;
  cv::Mat irradiance;
  const optics::SimWorld* scene = world_.get();
  optics::SimWorld with_extra;
  if (options_.extra_sources) {
    with_extra = *world_;  // shares the background pixels; only the source list differs
    for (const auto& s : options_.extra_sources()) with_extra.sources.push_back(s);
    scene = &with_extra;
  }
  if (world_->lens.glass.field_dependent()) {
    optics::FieldPsf& field = current_field_psf();
    const cv::Size size = scene->size();
    const optics::SourcePsf at = [&field, size](cv::Point2d p) -> const optics::PsfSet& {
      return field.at_pixel(p, size);
    };
    irradiance = optics::render_splat(*scene, current_psf(), at, faults, options_.render);
  } else {
    irradiance = optics::render_splat(*scene, current_psf(), faults, options_.render);
  }
  if (blur_px > 0) cv::GaussianBlur(irradiance, irradiance, cv::Size(), blur_px, blur_px, cv::BORDER_REFLECT);
  Frame frame;
  const std::uint64_t base = options_.noise_seed ? options_.noise_seed : world_->seed * 7919;
  frame.linear =
      optics::expose(irradiance, settings_, options_.sensor, base * 1000003 + static_cast<std::uint64_t>(shot));
  frame.path = download_path;
  frame.metadata.exposure = settings_;
  frame.metadata.camera_model = "flarerig SimCam";
  frame.metadata.camera_serial = options_.serial;
  frame.metadata.lens_model = "SimLens 35mm";
  if (auto s = write_png16(download_path, frame.linear); !s) return std::unexpected(s.error());
  return frame;
}

}  // namespace flarerig::sim
