#include "mocks/ptpip/ptpip_camera.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <vector>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>

#include "mocks/ptpip/ptp_codec.h"
#include "mocks/ptpip/ptp_properties.h"
#include "daemon/optics/lens_state.h"
#include "daemon/optics/night_scene.h"
#include "mocks/sim/sim_camera.h"

namespace flarerig::ptpip {
namespace {

using Clock = std::chrono::steady_clock;

enum Op : std::uint16_t {
  kGetDeviceInfo = 0x1001,
  kOpenSession = 0x1002,
  kCloseSession = 0x1003,
  kGetStorageIDs = 0x1004,
  kGetStorageInfo = 0x1005,
  kGetObjectHandles = 0x1007,
  kGetObjectInfo = 0x1008,
  kGetObject = 0x1009,
  kDeleteObject = 0x100B,
  kInitiateCapture = 0x100E,
  kGetDevicePropDesc = 0x1014,
  kGetDevicePropValue = 0x1015,
  kSetDevicePropValue = 0x1016,
};
enum Rc : std::uint16_t {
  kOk = 0x2001,
  kGeneralError = 0x2002,
  kSessionNotOpen = 0x2003,
  kOperationNotSupported = 0x2005,
  kInvalidObjectHandle = 0x2009,
  kInvalidStorageId = 0x2008,
  kDeviceBusy = 0x2019,
};
constexpr std::uint32_t kStorage = 0x00010001;
constexpr size_t kChunk = 256 * 1024;

struct Object {
  std::string name;
  Bytes data;
  std::uint16_t format = 0x380D;
  int width = 0, height = 0, depth = 48;
  std::string date;
};

struct Conn {
  int fd = -1;
  enum Kind { Unknown, Command, Event } kind = Unknown;
  Bytes rx;
  std::uint32_t session = 0;  // connection number
  // A data-out operation waiting for its data phase.
  bool pending = false;
  std::uint16_t pending_op = 0;
  std::uint32_t pending_tid = 0, pending_param = 0;
  Bytes pending_data;
};

struct QueuedEvent {
  Clock::time_point due;
  std::uint32_t session;
  std::uint16_t code;
  std::uint32_t tid, param;
  bool has_param;
};

bool write_all(int fd, const Bytes& b) {
  size_t at = 0;
  while (at < b.size()) {
    const ssize_t n = ::send(fd, b.data() + at, b.size() - at, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    at += static_cast<size_t>(n);
  }
  return true;
}

// The simulator's sockets live at high descriptor numbers. In-process, libgphoto2 2.5.30's PTP/IP close
// path can close a descriptor number twice; a low number reused by our listener or a connection would
// be closed under us (seen in the tests: accept() failing with EBADF after a reconnect).
int high_fd(int fd) {
  if (fd < 0) return fd;
  const int moved = ::fcntl(fd, F_DUPFD_CLOEXEC, 900);
  if (moved < 0) return fd;
  ::close(fd);
  return moved;
}

std::string utc_stamp() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y%m%dT%H%M%S", &tm);
  return buf;
}

}  // namespace

Result<PtpIpFaults> parse_ptpip_faults(const std::string& spec) {
  PtpIpFaults f;
  std::stringstream ss(spec);
  for (std::string item; std::getline(ss, item, ',');) {
    if (item.empty()) continue;
    int n = 0;
    char name[64] = {0};
    if (std::sscanf(item.c_str(), "busy=%d", &n) == 1 && n >= 0)
      f.busy_ops = n;
    else if (std::sscanf(item.c_str(), "drop-download@%d", &n) == 1 && n >= 1)
      f.drop_download_at = n;
    else if (std::sscanf(item.c_str(), "slow-ms=%d", &n) == 1 && n >= 0 && n < 2500)
      f.slow_chunk_ms = n;
    else if (std::sscanf(item.c_str(), "stall-capture@%d", &n) == 1 && n >= 1)
      f.stall_capture_at = n;
    else if (std::sscanf(item.c_str(), "stuck=%63s", name) == 1 && property_code(name) != 0)
      f.stuck_property = name;
    else
      return fail(ErrorCode::BadInput, "unknown PTP/IP fault '" + item +
                                           "' (busy=N, drop-download@N, slow-ms=MS (< 2500), stall-capture@N, "
                                           "stuck=iso|shutterspeed|f-number|whitebalance|focusmode|expprogram)");
  }
  return f;
}

struct PtpIpCamera::Impl {
  PtpIpCameraOptions options;
  const bool trace = std::getenv("FLARERIG_PTPIP_TRACE") != nullptr;  // every operation and reply on stderr
  int listen_fd = -1;
  std::atomic<bool> stop{false};
  mutable std::mutex mu;  // faults and stats (the server thread holds it while handling one packet)
  PtpIpFaults faults;
  PtpIpStats stats;
  std::vector<Conn> conns;
  std::uint32_t next_session = 1;
  std::map<std::uint32_t, bool> session_open;
  PropertySet props;
  std::map<std::uint32_t, Object> objects;
  std::uint32_t next_handle = 1;
  int image_counter = 0;
  std::vector<QueuedEvent> events;
  std::shared_ptr<optics::SimWorld> world;
  std::unique_ptr<sim::SimCamera> sensor;

  Conn* find_event_conn(std::uint32_t session) {
    for (auto& c : conns)
      if (c.kind == Conn::Event && c.session == session && c.fd >= 0) return &c;
    return nullptr;
  }

  void drop_session(std::uint32_t session) {
    for (auto& c : conns)
      if (c.session == session && c.fd >= 0) {
        ::close(c.fd);
        c.fd = -1;
      }
    ++stats.drops;
  }

  bool respond(Conn& c, std::uint16_t code, std::uint32_t tid, const std::vector<std::uint32_t>& params = {}) {
    if (trace) std::fprintf(stderr, "ptpip-sim: session %u tid %u -> 0x%04x\n", c.session, tid, code);
    Writer w;
    w.u16(code).u32(tid);
    for (auto p : params) w.u32(p);
    return write_all(c.fd, packet(kCommandResponse, w.data()));
  }

  // StartData, Data chunks, EndData (the last chunk). Returns false when the connection was dropped.
  bool send_data(Conn& c, std::uint32_t tid, const Bytes& data, int slow_ms, bool drop_half_way, double mb_s = 0) {
    Writer start;
    start.u32(tid).u64(data.size());
    if (!write_all(c.fd, packet(kStartData, start.data()))) return false;
    size_t at = 0;
    do {
      const size_t n = std::min(kChunk, data.size() - at);
      const bool last = at + n >= data.size();
      if (drop_half_way && at >= data.size() / 2) {
        drop_session(c.session);
        return false;
      }
      if (slow_ms > 0) std::this_thread::sleep_for(std::chrono::milliseconds(slow_ms));
      if (mb_s > 0) std::this_thread::sleep_for(std::chrono::duration<double>(static_cast<double>(n) / (mb_s * 1e6)));
      Writer w;
      w.u32(tid);
      Bytes chunk = w.take();
      chunk.insert(chunk.end(), data.begin() + static_cast<long>(at), data.begin() + static_cast<long>(at + n));
      if (!write_all(c.fd, packet(last ? kEndData : kData, chunk))) return false;
      at += n;
    } while (at < data.size());
    return true;
  }

  Bytes device_info() const {
    Writer w;
    w.u16(100).u32(0).u16(0).ptp_string("").u16(0);
    w.u16_array({kGetDeviceInfo, kOpenSession, kCloseSession, kGetStorageIDs, kGetStorageInfo, kGetObjectHandles,
                 kGetObjectInfo, kGetObject, kDeleteObject, kInitiateCapture, kGetDevicePropDesc, kGetDevicePropValue,
                 kSetDevicePropValue});
    w.u16_array({0x4002, 0x4003, 0x4006, 0x400D});  // ObjectAdded, ObjectRemoved, DevicePropChanged, CaptureComplete
    w.u16_array(props.codes());
    w.u16_array({options.format == "jpeg" ? std::uint16_t{0x3801} : std::uint16_t{0x380D}});
    w.u16_array({0x3801, 0x380D});
    w.ptp_string("flarerig").ptp_string("flarerig PTP/IP sim").ptp_string("1.0").ptp_string(options.serial);
    return w.take();
  }

  Bytes storage_info() const {
    std::uint64_t used = 0;
    for (const auto& [_, o] : objects) used += o.data.size();
    const std::uint64_t capacity = 32ull << 30;
    Writer w;
    w.u16(0x0004)
        .u16(0x0002)
        .u16(0x0000)
        .u64(capacity)
        .u64(capacity - used)
        .u32(0xFFFFFFFF)
        .ptp_string("Sim RAM")
        .ptp_string("FLARERIG");
    return w.take();
  }

  Bytes object_info(const Object& o) const {
    Writer w;
    w.u32(kStorage).u16(o.format).u16(0).u32(static_cast<std::uint32_t>(o.data.size())).u16(0).u32(0).u32(0).u32(0);
    w.u32(static_cast<std::uint32_t>(o.width))
        .u32(static_cast<std::uint32_t>(o.height))
        .u32(static_cast<std::uint32_t>(o.depth));
    w.u32(0).u16(0).u32(0).u32(0).ptp_string(o.name).ptp_string(o.date).ptp_string(o.date).ptp_string("");
    return w.take();
  }

  std::optional<Object> fixed;  // options.fixed_frame: the one frame every capture returns

  // Renders a frame with the current properties and stores it as a new object.
  Result<std::uint32_t> capture_object() {
    if (fixed) {
      Object o = *fixed;
      ++image_counter;
      o.name = fmt::format("IMG_{:04d}{}", image_counter, options.format == "jpeg" ? ".JPG" : ".TIF");
      o.date = utc_stamp();
      const std::uint32_t h = next_handle++;
      objects[h] = std::move(o);
      return h;
    }
    ExposureSettings e = props.exposure();
    e.white_balance = "daylight";
    if (auto s = sensor->lock(e); !s) return std::unexpected(s.error());
    const auto tmp =
        std::filesystem::temp_directory_path() / fmt::format("flarerig-ptpip-{}-{}.png", ::getpid(), image_counter);
    auto frame = sensor->capture(tmp);
    std::error_code ec;
    if (!frame) {
      std::filesystem::remove(tmp, ec);
      return std::unexpected(frame.error());
    }
    cv::Mat img = cv::imread(tmp.string(), cv::IMREAD_UNCHANGED);
    std::filesystem::remove(tmp, ec);
    if (img.empty()) return fail(ErrorCode::Io, "the sim sensor wrote no image");
    Object o;
    o.width = img.cols;
    o.height = img.rows;
    o.date = utc_stamp();
    ++image_counter;
    std::vector<std::uint8_t> bytes;
    if (options.format == "jpeg") {
      cv::Mat lin, srgb;
      img.convertTo(lin, CV_32F, 1.0 / 65535.0);
      srgb = lin.clone();
      srgb.forEach<cv::Vec3f>([](cv::Vec3f& p, const int*) {
        for (int k = 0; k < 3; ++k) {
          const float v = std::clamp(p[k], 0.0f, 1.0f);
          p[k] = 255.0f * (v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f);
        }
      });
      cv::Mat u8;
      srgb.convertTo(u8, CV_8U);
      cv::imencode(".jpg", u8, bytes, {cv::IMWRITE_JPEG_QUALITY, 95});
      o.format = 0x3801;
      o.depth = 24;
      o.name = fmt::format("IMG_{:04d}.JPG", image_counter);
    } else {
      cv::imencode(".tiff", img, bytes);
      o.name = fmt::format("IMG_{:04d}.TIF", image_counter);
    }
    o.data.assign(bytes.begin(), bytes.end());
    if (!options.root.empty()) {
      std::filesystem::create_directories(options.root, ec);
      std::ofstream(options.root / o.name, std::ios::binary)
          .write(reinterpret_cast<const char*>(o.data.data()), static_cast<long>(o.data.size()));
    }
    const std::uint32_t h = next_handle++;
    objects[h] = std::move(o);
    return h;
  }

  void handle_command(Conn& c, std::uint16_t op, std::uint32_t tid, const std::vector<std::uint32_t>& p,
                      const Bytes& data_out) {
    ++stats.operations;
    if (trace)
      std::fprintf(stderr, "ptpip-sim: session %u op 0x%04x tid %u p0 0x%x\n", c.session, op, tid,
                   p.empty() ? 0u : p[0]);
    auto param = [&](size_t i) { return i < p.size() ? p[i] : 0u; };
    const bool needs_session = op != kGetDeviceInfo && op != kOpenSession;
    if (needs_session && !session_open[c.session]) {
      respond(c, kSessionNotOpen, tid);
      return;
    }
    if (faults.busy_ops > 0 && op != kOpenSession && op != kCloseSession && op != kGetDeviceInfo) {
      --faults.busy_ops;
      ++stats.busy_replies;
      respond(c, kDeviceBusy, tid);
      return;
    }
    switch (op) {
      case kGetDeviceInfo:
        if (send_data(c, tid, device_info(), 0, false)) respond(c, kOk, tid);
        return;
      case kOpenSession:
        session_open[c.session] = true;
        ++stats.sessions;
        respond(c, kOk, tid);
        return;
      case kCloseSession:
        session_open[c.session] = false;
        respond(c, kOk, tid);
        return;
      case kGetStorageIDs: {
        Writer w;
        w.u32_array({kStorage});
        if (send_data(c, tid, w.data(), 0, false)) respond(c, kOk, tid);
        return;
      }
      case kGetStorageInfo:
        if (param(0) != kStorage) {
          respond(c, kInvalidStorageId, tid);
          return;
        }
        if (send_data(c, tid, storage_info(), 0, false)) respond(c, kOk, tid);
        return;
      case kGetObjectHandles: {
        std::vector<std::uint32_t> hs;
        if (param(0) == kStorage || param(0) == 0xFFFFFFFF)
          for (const auto& [h, _] : objects) hs.push_back(h);
        Writer w;
        w.u32_array(hs);
        if (send_data(c, tid, w.data(), 0, false)) respond(c, kOk, tid);
        return;
      }
      case kGetObjectInfo: {
        const auto it = objects.find(param(0));
        if (it == objects.end()) {
          respond(c, kInvalidObjectHandle, tid);
          return;
        }
        if (send_data(c, tid, object_info(it->second), 0, false)) respond(c, kOk, tid);
        return;
      }
      case kGetObject: {
        const auto it = objects.find(param(0));
        if (it == objects.end()) {
          respond(c, kInvalidObjectHandle, tid);
          return;
        }
        bool drop = false;
        if (faults.drop_download_at > 0 && --faults.drop_download_at == 0) drop = true;
        if (send_data(c, tid, it->second.data, faults.slow_chunk_ms, drop, options.download_mb_s)) {
          ++stats.downloads;
          respond(c, kOk, tid);
        }
        return;
      }
      case kDeleteObject:
        if (objects.erase(param(0)) == 0) {
          respond(c, kInvalidObjectHandle, tid);
          return;
        }
        respond(c, kOk, tid);
        return;
      case kInitiateCapture: {
        auto h = capture_object();
        if (!h) {
          respond(c, kGeneralError, tid);
          return;
        }
        ++stats.captures;
        respond(c, kOk, tid);
        const bool stall = faults.stall_capture_at > 0 && --faults.stall_capture_at == 0;
        if (!stall) {
          // A body announces the new object and then the end of the capture, ~100 ms later.
          const auto due = Clock::now() + std::chrono::milliseconds(options.object_added_ms);
          events.push_back({due, c.session, 0x4002, tid, *h, true});
          events.push_back({due + std::chrono::milliseconds(20), c.session, 0x400D, tid, 0, false});
        }
        return;
      }
      case kGetDevicePropDesc: {
        if (!props.find(static_cast<std::uint16_t>(param(0)))) {
          respond(c, 0x200A, tid);
          return;
        }
        if (send_data(c, tid, props.describe(static_cast<std::uint16_t>(param(0))), 0, false)) respond(c, kOk, tid);
        return;
      }
      case kGetDevicePropValue: {
        if (!props.find(static_cast<std::uint16_t>(param(0)))) {
          respond(c, 0x200A, tid);
          return;
        }
        if (send_data(c, tid, props.value(static_cast<std::uint16_t>(param(0))), 0, false)) respond(c, kOk, tid);
        return;
      }
      case kSetDevicePropValue: {
        const auto code = static_cast<std::uint16_t>(param(0));
        const bool ignore = !faults.stuck_property.empty() && property_code(faults.stuck_property) == code;
        const std::uint16_t rc = props.set(code, data_out, ignore);
        if (rc == 0x201C) ++stats.refused_values;
        respond(c, rc, tid);
        return;
      }
      default:
        respond(c, kOperationNotSupported, tid);
    }
  }

  // One complete packet from a connection.
  void on_packet(Conn& c, std::uint32_t type, const Bytes& body) {
    Reader r(body);
    switch (type) {
      case kInitCommandRequest: {
        c.kind = Conn::Command;
        c.session = next_session++;
        Writer w;
        w.u32(c.session);
        for (int i = 0; i < 16; ++i) w.u8(static_cast<std::uint8_t>(0xF0 + i));  // the camera's GUID
        w.utf16z("flarerig sim");
        write_all(c.fd, packet(kInitCommandAck, w.data()));
        return;
      }
      case kInitEventRequest: {
        const auto n = r.u32();
        c.kind = Conn::Event;
        c.session = n.value_or(0);
        write_all(c.fd, packet(kInitEventAck, {}));
        return;
      }
      case kProbeRequest:
        write_all(c.fd, packet(kProbeResponse, {}));
        return;
      case kCommandRequest: {
        const auto req = decode_command_request(body);
        if (!req) return;
        if (req->phase == 2) {  // data-out: the data phase follows
          c.pending = true;
          c.pending_op = req->op;
          c.pending_tid = req->tid;
          c.pending_param = req->params.empty() ? 0 : req->params[0];
          c.pending_data.clear();
          return;
        }
        handle_command(c, req->op, req->tid, req->params, {});
        return;
      }
      case kStartData:
        c.pending_data.clear();
        return;
      case kData:
      case kEndData:
        if (auto chunk = decode_data_chunk(body))
          c.pending_data.insert(c.pending_data.end(), chunk->data.begin(), chunk->data.end());
        if (type == kEndData && c.pending) {
          c.pending = false;
          handle_command(c, c.pending_op, c.pending_tid, {c.pending_param}, c.pending_data);
        }
        return;
      default:
        return;  // Cancel and anything else: nothing to do for a simulated body
    }
  }

  void on_readable(Conn& c) {
    std::uint8_t buf[65536];
    const ssize_t n = ::recv(c.fd, buf, sizeof buf, 0);
    if (n <= 0) {
      ::close(c.fd);
      c.fd = -1;
      return;
    }
    c.rx.insert(c.rx.end(), buf, buf + n);
    while (c.fd >= 0) {
      auto p = take_packet(c.rx);
      if (!p) {
        ::close(c.fd);
        c.fd = -1;
        return;
      }
      if (!*p) break;  // the rest has not arrived yet
      std::lock_guard lock(mu);
      on_packet(c, (*p)->type, (*p)->payload);
    }
  }

  void send_due_events() {
    std::lock_guard lock(mu);
    const auto now = Clock::now();
    for (auto it = events.begin(); it != events.end();) {
      if (it->due > now) {
        ++it;
        continue;
      }
      if (trace)
        std::fprintf(stderr, "ptpip-sim: session %u event 0x%04x%s\n", it->session, it->code,
                     find_event_conn(it->session) ? "" : " (no event connection)");
      if (Conn* e = find_event_conn(it->session)) {
        Writer w;
        w.u16(it->code).u32(it->tid);
        if (it->has_param) w.u32(it->param);
        write_all(e->fd, packet(kEvent, w.data()));
      }
      it = events.erase(it);
    }
  }

  void loop() {
    while (!stop) {
      std::vector<pollfd> fds{{listen_fd, POLLIN, 0}};
      for (auto& c : conns) fds.push_back({c.fd, POLLIN, 0});
      int timeout = 100;
      {
        std::lock_guard lock(mu);
        for (const auto& e : events)
          timeout = std::min<int>(
              timeout,
              std::max<int>(0,
                            static_cast<int>(
                                std::chrono::duration_cast<std::chrono::milliseconds>(e.due - Clock::now()).count())));
      }
      if (::poll(fds.data(), fds.size(), timeout) < 0 && errno != EINTR) break;
      if (fds[0].revents & POLLIN) {
        const int fd = high_fd(::accept(listen_fd, nullptr, nullptr));
        if (trace) std::fprintf(stderr, "ptpip-sim: accepted fd %d\n", fd);
        if (fd >= 0) {
          const int one = 1;
          ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
          Conn c;
          c.fd = fd;
          conns.push_back(std::move(c));
          std::lock_guard lock(mu);
          ++stats.connections;
        }
      }
      for (size_t i = 1; i < fds.size(); ++i)
        if (fds[i].revents & (POLLIN | POLLHUP | POLLERR)) {
          for (auto& c : conns)
            if (c.fd == fds[i].fd) {
              on_readable(c);
              break;
            }
        }
      std::erase_if(conns, [](const Conn& c) { return c.fd < 0; });
      send_due_events();
    }
    for (auto& c : conns)
      if (c.fd >= 0) ::close(c.fd);
    conns.clear();
  }
};

Result<std::unique_ptr<PtpIpCamera>> PtpIpCamera::start(const PtpIpCameraOptions& options) {
  if (options.format != "tiff" && options.format != "jpeg")
    return fail(ErrorCode::BadInput, "image format must be tiff or jpeg");
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->faults = options.faults;
  optics::SceneOptions scene;
  scene.size = options.size;
  scene.seed = options.seed;
  scene.source_flux = options.source_flux;
  impl->world = std::make_shared<optics::SimWorld>(optics::make_night_scene(scene));
  auto lens = optics::lens_preset(options.lens, options.seed);
  if (!lens) return std::unexpected(lens.error());
  impl->world->lens = *lens;
  sim::SimCameraOptions so;
  so.serial = options.serial;
  so.sensor = options.sensor;
  impl->sensor = std::make_unique<sim::SimCamera>(impl->world, so);
  if (auto s = impl->sensor->open(); !s) return std::unexpected(s.error());
  if (options.fixed_frame) {
    auto h = impl->capture_object();
    if (!h) return std::unexpected(h.error());
    impl->fixed = impl->objects[*h];
    impl->objects.clear();
    impl->image_counter = 0;
  }

  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return fail(ErrorCode::Io, std::string("socket: ") + std::strerror(errno));
  const int one = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(options.port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0 || ::listen(fd, 8) < 0) {
    const std::string why = std::strerror(errno);
    ::close(fd);
    return fail(errno == EADDRINUSE ? ErrorCode::Claimed : ErrorCode::Io,
                fmt::format("cannot listen on 127.0.0.1:{}: {}", options.port, why));
  }
  socklen_t len = sizeof addr;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
  impl->listen_fd = high_fd(fd);
  std::unique_ptr<PtpIpCamera> cam(new PtpIpCamera(std::move(impl)));
  cam->port_ = ntohs(addr.sin_port);
  cam->thread_ = std::thread([p = cam->impl_.get()] { p->loop(); });
  return cam;
}

PtpIpCamera::PtpIpCamera(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
PtpIpCamera::~PtpIpCamera() { stop(); }

void PtpIpCamera::stop() {
  if (!impl_) return;
  impl_->stop = true;
  if (thread_.joinable()) thread_.join();
  if (impl_->listen_fd >= 0) {
    ::close(impl_->listen_fd);
    impl_->listen_fd = -1;
  }
}

void PtpIpCamera::set_faults(const PtpIpFaults& f) {
  std::lock_guard lock(impl_->mu);
  impl_->faults = f;
}

PtpIpStats PtpIpCamera::stats() const {
  std::lock_guard lock(impl_->mu);
  return impl_->stats;
}

std::shared_ptr<optics::SimWorld> PtpIpCamera::world() const { return impl_->world; }

}  // namespace flarerig::ptpip
