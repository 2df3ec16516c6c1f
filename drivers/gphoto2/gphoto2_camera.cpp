// libgphoto2 calls and their traps: after every capture the event queue is drained (or the next call
// returns -110 busy); -53 means another process (gvfs) has claimed the USB interface.
#include "drivers/gphoto2/gphoto2_camera.h"

#include <algorithm>
#include <cctype>
#include <optional>

#include <fmt/format.h>
#include <gphoto2/gphoto2.h>

#include "drivers/core/image_io.h"
#include "drivers/gphoto2/gphoto2_errors.h"
#include "drivers/gphoto2/gphoto2_values.h"

namespace flarerig {
namespace {

// Config names differ between bodies; the first that exists wins.
constexpr const char* kIso[] = {"iso", "isospeed"};
constexpr const char* kShutter[] = {"shutterspeed", "shutterspeed2", "eos-shutterspeed"};
constexpr const char* kAperture[] = {"aperture", "f-number", "eos-aperture"};
constexpr const char* kFocal[] = {"focallength", "eos-focallength"};
constexpr const char* kWb[] = {"whitebalance", "eos-whitebalance"};
constexpr const char* kSerial[] = {"serialnumber", "eosserialnumber"};

struct WidgetGuard {
  CameraWidget* w = nullptr;
  ~WidgetGuard() { if (w) gp_widget_free(w); }
};

template <size_t N>
const char* first_existing(::Camera* cam, ::GPContext* ctx, const char* const (&names)[N]) {
  for (const char* n : names) {
    WidgetGuard g;
    if (gp_camera_get_single_config(cam, n, &g.w, ctx) == GP_OK) return n;
  }
  return nullptr;
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

}  // namespace

Result<std::vector<DetectedCamera>> detect_gphoto2_cameras() {
  GPContext* ctx = gp_context_new();
  CameraList* list = nullptr;
  gp_list_new(&list);
  const int n = gp_camera_autodetect(list, ctx);
  std::vector<DetectedCamera> out;
  for (int i = 0; i < n; ++i) {
    const char* name = nullptr;
    const char* value = nullptr;
    gp_list_get_name(list, i, &name);
    gp_list_get_value(list, i, &value);
    out.push_back({name ? name : "", value ? value : ""});
  }
  gp_list_free(list);
  gp_context_unref(ctx);
  if (n < 0) return std::unexpected(translate_gphoto2_error(n, "autodetect cameras"));
  return out;
}

GPhoto2Camera::GPhoto2Camera(std::string port) : port_(std::move(port)) {}
GPhoto2Camera::~GPhoto2Camera() { close(); }

Status GPhoto2Camera::open() {
  if (camera_) return {};
  auto detected = detect_gphoto2_cameras();
  if (!detected) return std::unexpected(detected.error());
  auto it = std::find_if(detected->begin(), detected->end(), [&](const DetectedCamera& c) { return port_.empty() || c.port == port_; });
  if (it == detected->end() && port_.rfind("ptpip:", 0) != 0)
    return fail(ErrorCode::NotFound, port_.empty() ? "no camera found by libgphoto2 (is it on, in PTP mode, and the cable data-capable?)"
                                                   : "no camera on gphoto2 port " + port_ + " (see `flarerig devices`)");
  const std::string port = it != detected->end() ? it->port : port_;
  model_ = it != detected->end() ? it->model : "PTP/IP Camera";

  context_ = gp_context_new();
  gp_camera_new(&camera_);
  CameraAbilitiesList* abilities = nullptr;
  GPPortInfoList* ports = nullptr;
  int r = gp_abilities_list_new(&abilities);
  if (r >= GP_OK) r = gp_abilities_list_load(abilities, context_);
  if (r >= GP_OK) {
    const int m = gp_abilities_list_lookup_model(abilities, model_.c_str());
    if (m >= GP_OK) {
      CameraAbilities a;
      gp_abilities_list_get_abilities(abilities, m, &a);
      gp_camera_set_abilities(camera_, a);
    }
  }
  if (r >= GP_OK) r = gp_port_info_list_new(&ports);
  if (r >= GP_OK) r = gp_port_info_list_load(ports);
  if (r >= GP_OK) {
    const int p = gp_port_info_list_lookup_path(ports, port.c_str());
    if (p < GP_OK) {
      r = p;
    } else {
      GPPortInfo info;
      gp_port_info_list_get_info(ports, p, &info);
      r = gp_camera_set_port_info(camera_, info);
    }
  }
  if (r >= GP_OK) r = gp_camera_init(camera_, context_);
  if (ports) gp_port_info_list_free(ports);
  if (abilities) gp_abilities_list_free(abilities);
  if (r < GP_OK) {
    Error e = translate_gphoto2_error(r, "open camera " + model_ + " on " + port);
    close();
    return std::unexpected(e);
  }
  port_ = port;
  return drain_events(50);
}

void GPhoto2Camera::close() {
  if (camera_) {
    gp_camera_exit(camera_, context_);
    gp_camera_unref(camera_);
    camera_ = nullptr;
  }
  if (context_) {
    gp_context_unref(context_);
    context_ = nullptr;
  }
}

Status GPhoto2Camera::drain_events(int timeout_ms) {
  for (int i = 0; i < 100; ++i) {
    CameraEventType type;
    void* data = nullptr;
    const int r = gp_camera_wait_for_event(camera_, timeout_ms, &type, &data, context_);
    std::free(data);
    if (r < GP_OK) return std::unexpected(translate_gphoto2_error(r, "drain camera events"));
    if (type == GP_EVENT_TIMEOUT) return {};
  }
  return fail(ErrorCode::Busy, "the camera keeps sending events; it never became idle", true);
}

Result<std::string> GPhoto2Camera::read_text(const char* name) {
  WidgetGuard g;
  int r = gp_camera_get_single_config(camera_, name, &g.w, context_);
  if (r < GP_OK) return std::unexpected(translate_gphoto2_error(r, fmt::format("read config '{}'", name)));
  CameraWidgetType type;
  gp_widget_get_type(g.w, &type);
  if (type == GP_WIDGET_RANGE) {
    float v = 0;
    gp_widget_get_value(g.w, &v);
    return fmt::format("{:g}", v);
  }
  const char* value = nullptr;
  r = gp_widget_get_value(g.w, &value);
  if (r < GP_OK || !value) return std::unexpected(translate_gphoto2_error(r, fmt::format("read config '{}'", name)));
  return std::string(value);
}

Status GPhoto2Camera::write_choice(const char* name, double value, std::optional<double> (*parse)(const std::string&),
                                   const std::string& shown) {
  WidgetGuard g;
  int r = gp_camera_get_single_config(camera_, name, &g.w, context_);
  if (r < GP_OK) return std::unexpected(translate_gphoto2_error(r, fmt::format("read config '{}'", name)));
  std::vector<std::string> choices;
  for (int i = 0, n = gp_widget_count_choices(g.w); i < n; ++i) {
    const char* c = nullptr;
    if (gp_widget_get_choice(g.w, i, &c) == GP_OK && c) choices.emplace_back(c);
  }
  auto chosen = choose_value(choices, value, parse);
  if (!chosen) {
    std::string list;
    for (const auto& c : choices) list += (list.empty() ? "" : " ") + c;
    return fail(ErrorCode::BadInput, fmt::format("{} {} is not offered by this camera (it offers: {})", name, shown, list));
  }
  r = gp_widget_set_value(g.w, chosen->c_str());
  if (r >= GP_OK) r = gp_camera_set_single_config(camera_, name, g.w, context_);
  if (r < GP_OK) return std::unexpected(translate_gphoto2_error(r, fmt::format("set {} to {}", name, *chosen)));
  return {};
}

Result<CameraInfo> GPhoto2Camera::info() {
  if (!camera_) return fail(ErrorCode::Disconnected, "camera is not open");
  CameraInfo i{model_, "", port_};
  if (const char* n = first_existing(camera_, context_, kSerial)) {
    if (auto s = read_text(n)) i.serial = *s;
  }
  return i;
}

Result<ExposureSettings> GPhoto2Camera::settings() {
  if (!camera_) return fail(ErrorCode::Disconnected, "camera is not open");
  ExposureSettings s;
  auto number = [&](const char* name, std::optional<double> (*parse)(const std::string&)) -> std::optional<double> {
    if (!name) return std::nullopt;
    auto t = read_text(name);
    return t ? parse(*t) : std::nullopt;
  };
  if (auto v = number(first_existing(camera_, context_, kIso), parse_number_text)) s.iso = static_cast<int>(std::lround(*v));
  if (auto v = number(first_existing(camera_, context_, kShutter), parse_shutter_text)) s.shutter_s = *v;
  if (auto v = number(first_existing(camera_, context_, kAperture), parse_aperture_text)) s.aperture_f = *v;
  if (auto v = number(first_existing(camera_, context_, kFocal), parse_number_text)) s.focal_length_mm = *v;
  if (const char* n = first_existing(camera_, context_, kWb)) {
    if (auto t = read_text(n)) s.white_balance = lower(*t);
  }
  return s;
}

Status GPhoto2Camera::lock(const ExposureSettings& want) {
  if (!camera_) return fail(ErrorCode::Disconnected, "camera is not open");
  if (const char* n = first_existing(camera_, context_, kIso))
    if (auto s = write_choice(n, want.iso, parse_number_text, std::to_string(want.iso)); !s) return s;
  if (const char* n = first_existing(camera_, context_, kShutter))
    if (auto s = write_choice(n, want.shutter_s, parse_shutter_text, fmt::format("{:g}s", want.shutter_s)); !s) return s;
  if (const char* n = first_existing(camera_, context_, kAperture))
    if (auto s = write_choice(n, want.aperture_f, parse_aperture_text, fmt::format("f/{:g}", want.aperture_f)); !s) return s;
  if (auto d = drain_events(100); !d) return d;
  auto got = settings();
  if (!got) return std::unexpected(got.error());
  auto near = [](double a, double b) { return std::abs(a - b) <= 0.01 * std::max(a, b); };
  if (got->iso != want.iso || !near(got->shutter_s, want.shutter_s) || !near(got->aperture_f, want.aperture_f))
    return fail(ErrorCode::Protocol, fmt::format("the camera did not keep the settings: asked ISO {} {:g}s f/{:g}, reads back ISO {} {:g}s f/{:g} "
                                                 "(is the mode dial on M?)", want.iso, want.shutter_s, want.aperture_f, got->iso,
                                                 got->shutter_s, got->aperture_f));
  return {};
}

Result<Frame> GPhoto2Camera::capture(const std::filesystem::path& download_path) {
  if (!camera_) return fail(ErrorCode::Disconnected, "camera is not open");
  CameraFilePath path;
  int r = gp_camera_capture(camera_, GP_CAPTURE_IMAGE, &path, context_);
  if (r < GP_OK) {
    (void)drain_events(100);  // a busy body stays busy until its queue is empty
    return std::unexpected(translate_gphoto2_error(r, "capture"));
  }
  CameraFile* file = nullptr;
  gp_file_new(&file);
  r = gp_camera_file_get(camera_, path.folder, path.name, GP_FILE_TYPE_NORMAL, file, context_);
  if (r >= GP_OK) r = gp_file_save(file, download_path.c_str());
  gp_file_unref(file);
  if (auto d = drain_events(100); !d && r >= GP_OK) return std::unexpected(d.error());
  if (r < GP_OK) return std::unexpected(translate_gphoto2_error(r, fmt::format("download {}/{}", path.folder, path.name)));
  extension_ = lower(std::filesystem::path(path.name).extension().string());

  auto decoded = load_linear_image(download_path);
  if (!decoded) return std::unexpected(decoded.error());
  Frame f;
  f.path = download_path;
  f.linear = decoded->linear;
  auto s = settings();
  if (s) f.metadata.exposure = *s;
  auto i = info();
  if (i) {
    f.metadata.camera_model = i->model;
    f.metadata.camera_serial = i->serial;
  }
  return f;
}

}  // namespace flarerig
