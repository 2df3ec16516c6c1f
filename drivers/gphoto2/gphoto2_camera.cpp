// libgphoto2 calls and their traps: after every capture the event queue is drained (or the next call
// returns -110 busy); -53 means another process (gvfs) has claimed the USB interface.
#include "drivers/gphoto2/gphoto2_camera.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <functional>
#include <optional>
#include <thread>

#include <fmt/format.h>
#include <gphoto2/gphoto2.h>

#include "drivers/core/image_io.h"
#include "drivers/core/utf8.h"
#include "drivers/gphoto2/capture_sequence.h"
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
  ~WidgetGuard() {
    if (w) gp_widget_free(w);
  }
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
    out.push_back(
        {sanitize_utf8(name ? name : ""), sanitize_utf8(value ? value : "")});  // device strings: valid UTF-8 only
  }
  gp_list_free(list);
  gp_context_unref(ctx);
  if (n < 0) return std::unexpected(translate_gphoto2_error(n, "autodetect cameras"));
  return out;
}

// libgphoto2 asks the context's cancel function inside its long loops; past the deadline we say cancel.
struct GPhoto2CancelHook {
  static GPContextFeedback ask(GPContext*, void* data) {
    auto* self = static_cast<GPhoto2Camera*>(data);
    if (std::chrono::steady_clock::now() < self->deadline_) return GP_CONTEXT_FEEDBACK_OK;
    self->cancelled_ = true;
    return GP_CONTEXT_FEEDBACK_CANCEL;
  }
};

GPhoto2Camera::GPhoto2Camera(std::string where) : where_(std::move(where)) {}
GPhoto2Camera::~GPhoto2Camera() { close(); }

Status GPhoto2Camera::open_port(const std::string& model, const std::string& port) {
  context_ = gp_context_new();
  gp_context_set_cancel_func(context_, &GPhoto2CancelHook::ask, this);
  gp_camera_new(&camera_);
  CameraAbilitiesList* abilities = nullptr;
  GPPortInfoList* ports = nullptr;
  int r = gp_abilities_list_new(&abilities);
  if (r >= GP_OK) r = gp_abilities_list_load(abilities, context_);
  if (r >= GP_OK) {
    const int m = gp_abilities_list_lookup_model(abilities, model.c_str());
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
    Error e = translate_gphoto2_error(r, "open camera " + model + " on " + port);
    close();
    return std::unexpected(e);
  }
  model_ = sanitize_utf8(model);
  port_ = port;
  return {};
}

Status GPhoto2Camera::open() {
  if (camera_) return {};
  if (where_.rfind("disk:", 0) == 0) {
    if (auto s = open_port("Directory Browse", where_); !s) return s;
  } else {
    auto detected = detect_gphoto2_cameras();
    if (!detected) return std::unexpected(detected.error());
    if (where_.rfind("serial=", 0) == 0) {
      // Try every camera until one has this serial number.
      const std::string want = where_.substr(7);
      for (const auto& c : *detected) {
        if (!open_port(c.model, c.port)) continue;
        auto i = info();
        if (i && i->serial == want) break;
        close();
      }
      if (!camera_)
        return fail(ErrorCode::NotFound, "no connected camera has serial number " + want + " (see `flarerig devices`)");
    } else if (where_.rfind("ptpip:", 0) == 0) {
      if (auto s = open_port("PTP/IP Camera", where_); !s) return s;
    } else {
      auto it = std::find_if(detected->begin(), detected->end(),
                             [&](const DetectedCamera& c) { return where_.empty() || c.port == where_; });
      if (it == detected->end())
        return fail(ErrorCode::NotFound,
                    where_.empty()
                        ? "no camera found by libgphoto2 (is it on, in PTP mode, and the cable data-capable?)"
                        : "no camera on gphoto2 port " + where_ + " (see `flarerig devices`)");
      if (auto s = open_port(it->model, it->port); !s) return s;
    }
  }
  if (auto i = info(); i) serial_ = i->serial;
  // Set the capture target on every connect: a body remembers the last one, often "card".
  if (WidgetGuard g; gp_camera_get_single_config(camera_, "capturetarget", &g.w, context_) == GP_OK) {
    if (gp_widget_set_value(g.w, capture_target_.c_str()) >= GP_OK)
      (void)gp_camera_set_single_config(camera_, "capturetarget", g.w, context_);  // a body without one keeps its own
  }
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
    if (r == GP_ERROR_NOT_SUPPORTED) return {};  // a camera without events (Directory Browse) has none to drain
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
  return sanitize_utf8(value);  // model, serial, property values: whatever bytes the firmware sent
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
    return fail(ErrorCode::BadInput,
                fmt::format("{} {} is not offered by this camera (it offers: {})", name, shown, list));
  }
  r = gp_widget_set_value(g.w, chosen->c_str());
  if (r >= GP_OK) r = gp_camera_set_single_config(camera_, name, g.w, context_);
  // The value is one the body offers: "bad parameters" here is the body refusing for now (libgphoto2
  // reports a DeviceBusy during its property lookup this way), not a bad value.
  if (r == GP_ERROR_BAD_PARAMETERS)
    return fail(ErrorCode::Busy, fmt::format("set {} to {}: the camera refused for now (busy?)", name, *chosen), true);
  if (r < GP_OK) return std::unexpected(translate_gphoto2_error(r, fmt::format("set {} to {}", name, *chosen)));
  return {};
}

Result<CameraInfo> GPhoto2Camera::info() {
  if (!camera_) return fail(ErrorCode::Disconnected, "camera is not open");
  CameraInfo i{model_, serial_, port_};
  if (const char* n = first_existing(camera_, context_, kSerial)) {
    if (auto s = read_text(n)) i.serial = *s;
  }
  return i;
}

Result<ExposureSettings> GPhoto2Camera::settings() {
  if (!camera_) return fail(ErrorCode::Disconnected, "camera is not open");
  ExposureSettings s;
  int found = 0;
  auto number = [&](const char* name, std::optional<double> (*parse)(const std::string&)) -> std::optional<double> {
    if (!name) return std::nullopt;
    auto t = read_text(name);
    auto v = t ? parse(*t) : std::nullopt;
    if (v) ++found;
    return v;
  };
  if (auto v = number(first_existing(camera_, context_, kIso), parse_number_text))
    s.iso = static_cast<int>(std::lround(*v));
  if (auto v = number(first_existing(camera_, context_, kShutter), parse_shutter_text)) s.shutter_s = *v;
  if (auto v = number(first_existing(camera_, context_, kAperture), parse_aperture_text)) s.aperture_f = *v;
  if (auto v = number(first_existing(camera_, context_, kFocal), parse_number_text)) s.focal_length_mm = *v;
  if (const char* n = first_existing(camera_, context_, kWb)) {
    if (auto t = read_text(n)) s.white_balance = lower(*t);
  }
  // Defaults are not settings: a body that exposes none of them cannot have its exposure locked.
  if (found == 0)
    return fail(ErrorCode::Unsupported,
                model_ + " exposes no exposure settings (ISO, shutter, aperture) through libgphoto2");
  return s;
}

Status GPhoto2Camera::set_choice_matching(const char* name, const std::vector<std::string>& wanted_words,
                                          const std::string& what) {
  WidgetGuard g;
  if (gp_camera_get_single_config(camera_, name, &g.w, context_) != GP_OK) return {};  // the body does not expose it
  int readonly = 0;
  gp_widget_get_readonly(g.w, &readonly);
  const char* current = nullptr;
  gp_widget_get_value(g.w, &current);
  // Words of 3+ letters match inside a choice ("manual" in "Manual"); short ones only as a whole token
  // ("m" is "M", not the m of "Program").
  auto matches = [&](std::string choice) {
    choice = lower(choice);
    std::vector<std::string> tokens(1);
    for (char c : choice) {
      if (std::isalnum(static_cast<unsigned char>(c)))
        tokens.back() += c;
      else if (!tokens.back().empty())
        tokens.emplace_back();
    }
    for (const auto& w : wanted_words) {
      if (w.size() >= 3 && choice.find(w) != std::string::npos) return true;
      if (std::find(tokens.begin(), tokens.end(), w) != tokens.end()) return true;
    }
    return false;
  };
  if (current && matches(current)) return {};
  if (readonly)
    return fail(ErrorCode::BadInput,
                fmt::format("{} is '{}' and this body does not let software change it: set it on the camera ({})", name,
                            current ? current : "?", what));
  for (int i = 0, n = gp_widget_count_choices(g.w); i < n; ++i) {
    const char* c = nullptr;
    if (gp_widget_get_choice(g.w, i, &c) != GP_OK || !c || !matches(c)) continue;
    int r = gp_widget_set_value(g.w, c);
    if (r >= GP_OK) r = gp_camera_set_single_config(camera_, name, g.w, context_);
    if (r < GP_OK) return std::unexpected(translate_gphoto2_error(r, fmt::format("set {} to {}", name, c)));
    return {};
  }
  return fail(ErrorCode::BadInput, fmt::format("{} offers no choice for {}", name, what));
}

Status GPhoto2Camera::lock(const ExposureSettings& want) {
  // A busy body (DeviceBusy while it settles) gets three tries with back-off; everything else fails at once.
  Status s;
  for (int attempt = 0; attempt < 3; ++attempt) {
    s = lock_once(want);
    if (s || s.error().code != ErrorCode::Busy) return s;
    (void)drain_events(100);  // best effort between tries: the next lock_once reports what is still wrong
    std::this_thread::sleep_for(std::chrono::milliseconds(200 << attempt));
  }
  return s;
}

Status GPhoto2Camera::lock_once(const ExposureSettings& want) {
  if (!camera_) return fail(ErrorCode::Disconnected, "camera is not open");
  // Manual everything: a GT and its flare shots must differ in nothing but the glass.
  for (const char* mode : {"expprogram", "autoexposuremode", "exposuremode"})
    if (auto s = set_choice_matching(mode, {"manual", "m"}, "manual exposure (mode dial on M)"); !s) return s;
  for (const char* focus : {"focusmode", "focusmode2"})
    if (auto s = set_choice_matching(focus, {"manual", "mf"}, "manual focus (AF off)"); !s) return s;
  for (const char* format : {"imageformat", "imagequality"})
    if (auto s = set_choice_matching(format, {"raw", "nef", "cr2", "cr3", "arw"}, "a RAW image format"); !s) return s;
  // White balance is metadata for RAW: set it when the body has the name, never fail a session over it.
  if (const char* n = first_existing(camera_, context_, kWb))
    (void)set_choice_matching(n, {lower(want.white_balance)}, "white balance");  // metadata only, as above
  if (const char* n = first_existing(camera_, context_, kIso))
    if (auto s = write_choice(n, want.iso, parse_number_text, std::to_string(want.iso)); !s) return s;
  if (const char* n = first_existing(camera_, context_, kShutter))
    if (auto s = write_choice(n, want.shutter_s, parse_shutter_text, fmt::format("{:g}s", want.shutter_s)); !s)
      return s;
  if (const char* n = first_existing(camera_, context_, kAperture))
    if (auto s = write_choice(n, want.aperture_f, parse_aperture_text, fmt::format("f/{:g}", want.aperture_f)); !s)
      return s;
  if (auto d = drain_events(100); !d) return d;
  auto got = settings();
  if (!got) return std::unexpected(got.error());
  auto near = [](double a, double b) { return std::abs(a - b) <= 0.01 * std::max(a, b); };
  if (got->iso != want.iso || !near(got->shutter_s, want.shutter_s) || !near(got->aperture_f, want.aperture_f))
    return fail(
        ErrorCode::Protocol,
        fmt::format("the camera did not keep the settings: asked ISO {} {:g}s f/{:g}, reads back ISO {} {:g}s f/{:g} "
                    "(is the mode dial on M?)",
                    want.iso, want.shutter_s, want.aperture_f, got->iso, got->shutter_s, got->aperture_f));
  return {};
}

namespace {

// "/folder/name" -> folder, name (the root folder is "/").
std::pair<std::string, std::string> split_camera_path(const std::string& camera_path) {
  const auto slash = camera_path.rfind('/');
  return {slash == 0 || slash == std::string::npos ? "/" : camera_path.substr(0, slash), camera_path.substr(slash + 1)};
}

int download_file(::Camera* cam, ::GPContext* ctx, const std::string& camera_path, const std::filesystem::path& to) {
  const auto [folder, name] = split_camera_path(camera_path);
  CameraFile* file = nullptr;
  gp_file_new(&file);
  int r = gp_camera_file_get(cam, folder.c_str(), name.c_str(), GP_FILE_TYPE_NORMAL, file, ctx);
  if (r >= GP_OK) r = gp_file_save(file, to.c_str());
  gp_file_unref(file);
  return r;
}

// The capture sequence's steps on the real library.
class LibCaptureIo final : public CaptureIo {
 public:
  LibCaptureIo(GPhoto2Camera& owner, ::Camera*& cam, ::GPContext*& ctx) : owner_(owner), cam_(cam), ctx_(ctx) {}
  // Event-driven: InitiateCapture returns at once and the file comes as a FileAdded event, so every wait
  // is bounded by us. (gp_camera_capture waits inside libgphoto2, and a generic PTP body that never sends
  // CaptureComplete — or answers the trigger with DeviceBusy — keeps it waiting for ever.) Bodies
  // without trigger_capture fall back to gp_camera_capture.
  int trigger(std::string& camera_path) override {
    camera_path.clear();
    const int r = gp_camera_trigger_capture(cam_, ctx_);
    if (r != GP_ERROR_NOT_SUPPORTED) return r;
    CameraFilePath p;
    const int c = gp_camera_capture(cam_, GP_CAPTURE_IMAGE, &p, ctx_);
    if (c >= GP_OK) camera_path = std::string(p.folder) + (std::string(p.folder) == "/" ? "" : "/") + p.name;
    return c;
  }
  int next_event(int timeout_ms, Event& event, std::string& camera_path) override {
    CameraEventType type;
    void* data = nullptr;
    const int r = gp_camera_wait_for_event(cam_, timeout_ms, &type, &data, ctx_);
    event = Event::Other;
    if (r == GP_ERROR_NOT_SUPPORTED)
      event = Event::Timeout;
    else if (r >= GP_OK && type == GP_EVENT_TIMEOUT)
      event = Event::Timeout;
    else if (r >= GP_OK && type == GP_EVENT_CAPTURE_COMPLETE)
      event = Event::CaptureComplete;
    else if (r >= GP_OK && type == GP_EVENT_FILE_ADDED && data) {
      auto* p = static_cast<CameraFilePath*>(data);
      camera_path = std::string(p->folder) + (std::string(p->folder) == "/" ? "" : "/") + p->name;
      event = Event::FileAdded;
    }
    std::free(data);
    return r == GP_ERROR_NOT_SUPPORTED ? GP_OK : r;
  }
  int download(const std::string& camera_path, const std::filesystem::path& to) override {
    return download_file(cam_, ctx_, camera_path, to);
  }
  int remove(const std::string& camera_path) override {
    const auto [folder, name] = split_camera_path(camera_path);
    return gp_camera_file_delete(cam_, folder.c_str(), name.c_str(), ctx_);
  }
  Status reconnect() override {
    owner_.close();
    return owner_.open();
  }

 private:
  GPhoto2Camera& owner_;
  ::Camera*& cam_;
  ::GPContext*& ctx_;
};

}  // namespace

Result<Frame> GPhoto2Camera::capture(const std::filesystem::path& download_path) {
  using Clock = std::chrono::steady_clock;
  if (!camera_) return fail(ErrorCode::Disconnected, "camera is not open");
  timings_ = {};
  // A reconnect finds a USB body again after a reset (it may come back on another bus address); network
  // and disk "cameras" keep their port.
  if (!serial_.empty() && port_.rfind("usb:", 0) == 0) where_ = "serial=" + serial_;
  LibCaptureIo io(*this, camera_, context_);
  CaptureSequenceOptions o;
  o.delete_from_card = delete_from_card_ && capture_target_ != "Internal RAM";
  o.capture_timeout_ms = static_cast<int>(capture_timeout_.count());
  o.interrupted = [this] { return interrupted(); };
  deadline_ = std::chrono::steady_clock::now() + capture_timeout_ +
              std::chrono::seconds(5);  // libgphoto2's own loops: a backstop
  cancelled_ = false;
  auto shot = run_capture_sequence(io, o, download_path);
  deadline_ = std::chrono::steady_clock::time_point::max();
  if (cancelled_) {
    // libgphoto2 gave up on our word: the camera never finished. Its session is in an unknown state.
    close();
    return fail(ErrorCode::Timeout,
                fmt::format("the camera did not finish the capture within {} s (no CaptureComplete); "
                            "closed the connection, open it again to retry",
                            static_cast<double>(capture_timeout_.count()) / 1000.0),
                true);
  }
  if (!shot) {
    // Interrupted after the trigger: the body still exposes and announces a file. Close the session so
    // no later capture can take that file for its own (the engine re-opens before the next step).
    if (shot.error().code == ErrorCode::Interrupted) close();
    return std::unexpected(shot.error());
  }
  timings_.capture_ms = shot->trigger_ms;
  timings_.events_ms = shot->events_ms;
  timings_.download_ms = shot->download_ms;
  timings_.busy_retries = shot->busy_retries;
  timings_.reconnected = shot->reconnected;
  extension_ = lower(std::filesystem::path(shot->primary).extension().string());
  Frame f;
  f.path = download_path;
  if (decode_) {
    const auto t = Clock::now();
    auto decoded = load_linear_image(download_path);
    timings_.decode_ms = std::chrono::duration<double, std::milli>(Clock::now() - t).count();
    if (!decoded) return std::unexpected(decoded.error());
    f.linear = decoded->linear;
  }
  if (auto s = settings(); s) f.metadata.exposure = *s;
  f.metadata.camera_model = model_;
  f.metadata.camera_serial = serial_;
  return f;
}

Result<std::vector<std::string>> GPhoto2Camera::list_files() {
  if (!camera_) return fail(ErrorCode::Disconnected, "camera is not open");
  std::vector<std::string> out, folders{"/"};
  CameraList* list = nullptr;
  gp_list_new(&list);
  for (size_t i = 0; i < folders.size() && i < 10000; ++i) {
    const std::string folder = folders[i];
    gp_list_reset(list);
    if (int r = gp_camera_folder_list_files(camera_, folder.c_str(), list, context_); r < GP_OK) {
      gp_list_free(list);
      return std::unexpected(translate_gphoto2_error(r, "list files in " + folder));
    }
    for (int k = 0; k < gp_list_count(list); ++k) {
      const char* name = nullptr;
      gp_list_get_name(list, k, &name);
      out.push_back((folder == "/" ? "" : folder) + "/" + name);
    }
    gp_list_reset(list);
    if (int r = gp_camera_folder_list_folders(camera_, folder.c_str(), list, context_); r < GP_OK) continue;
    for (int k = 0; k < gp_list_count(list); ++k) {
      const char* name = nullptr;
      gp_list_get_name(list, k, &name);
      folders.push_back((folder == "/" ? "" : folder) + "/" + name);
    }
  }
  gp_list_free(list);
  return out;
}

Status GPhoto2Camera::download(const std::string& camera_path, const std::filesystem::path& local_path) {
  if (!camera_) return fail(ErrorCode::Disconnected, "camera is not open");
  if (int r = download_file(camera_, context_, camera_path, local_path); r < GP_OK)
    return std::unexpected(translate_gphoto2_error(r, "download " + camera_path));
  return {};
}

Result<std::vector<std::string>> GPhoto2Camera::config_lines() {
  if (!camera_) return fail(ErrorCode::Disconnected, "camera is not open");
  CameraWidget* root = nullptr;
  if (int r = gp_camera_get_config(camera_, &root, context_); r < GP_OK)
    return std::unexpected(translate_gphoto2_error(r, "read the config tree"));
  std::vector<std::string> out;
  std::function<void(CameraWidget*)> walk = [&](CameraWidget* w) {
    CameraWidgetType type;
    gp_widget_get_type(w, &type);
    const char* name = nullptr;
    gp_widget_get_name(w, &name);
    if (type == GP_WIDGET_WINDOW || type == GP_WIDGET_SECTION) {
      const char* label = nullptr;
      gp_widget_get_label(w, &label);
      if (type == GP_WIDGET_SECTION) out.push_back(std::string("[") + (label ? label : name) + "]");
      for (int i = 0, n = gp_widget_count_children(w); i < n; ++i) {
        CameraWidget* child = nullptr;
        if (gp_widget_get_child(w, i, &child) == GP_OK) walk(child);
      }
      return;
    }
    std::string value;
    if (type == GP_WIDGET_TEXT || type == GP_WIDGET_RADIO || type == GP_WIDGET_MENU) {
      const char* v = nullptr;
      if (gp_widget_get_value(w, &v) == GP_OK && v) value = v;
    } else if (type == GP_WIDGET_RANGE) {
      float v = 0;
      if (gp_widget_get_value(w, &v) == GP_OK) value = fmt::format("{:g}", v);
    } else if (type == GP_WIDGET_TOGGLE || type == GP_WIDGET_DATE) {
      int v = 0;
      if (gp_widget_get_value(w, &v) == GP_OK) value = std::to_string(v);
    }
    out.push_back(sanitize_utf8(std::string(name ? name : "?") + " = " + value));
  };
  walk(root);
  gp_widget_free(root);
  return out;
}

}  // namespace flarerig
