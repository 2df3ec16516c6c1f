// The CLI's side of the daemon socket: finding it, requests and replies, event lines.
#include "cli/client.h"

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <optional>
#include <vector>

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

namespace flarerig::cli {
namespace {

ErrorCode code_from_string(const std::string& s) {
  for (ErrorCode c :
       {ErrorCode::Timeout, ErrorCode::Disconnected, ErrorCode::Busy, ErrorCode::Claimed, ErrorCode::Protocol,
        ErrorCode::Alarm, ErrorCode::NotFound, ErrorCode::Io, ErrorCode::BadInput, ErrorCode::Unsupported})
    if (s == to_string(c)) return c;
  return ErrorCode::Internal;
}

// A reply without an id is about the connection, not a request: the daemon refused this user (exit 3,
// "cannot connect", like no daemon at all) or a line it could not read.
std::optional<Error> connection_error(const nlohmann::json& reply) {
  if (!reply.is_object() || reply.contains("event") || !reply.contains("id") || !reply["id"].is_null() ||
      reply.value("ok", true))
    return std::nullopt;
  const auto& e = reply.value("error", nlohmann::json::object());
  const std::string code = e.is_object() ? e.value("code", "") : "";
  const std::string message = e.is_object() ? e.value("message", "error") : "error";
  if (code == "permission-denied") return Error{ErrorCode::NotFound, message, false};
  return Error{code_from_string(code), message, false};
}

}  // namespace

std::string resolve_socket(const DaemonAddress& where) {
  if (!where.socket.empty()) return where.socket;
  std::vector<std::string> candidates;  // in flarerigd's order (default_socket_path)
  if (const char* xdg = std::getenv("XDG_RUNTIME_DIR"); xdg && *xdg)
    candidates.push_back(std::string(xdg) + "/flarerigd.sock");
  if (!where.root.empty()) candidates.push_back(where.root + "/flarerigd.sock");
  for (const auto& c : candidates)
    if (std::error_code ec; std::filesystem::exists(c, ec)) return c;
  return candidates.empty() ? std::string() : candidates.front();
}

Result<DaemonClient> DaemonClient::connect(const DaemonAddress& where) {
  const std::string path = resolve_socket(where);
  if (path.empty())
    return fail(ErrorCode::BadInput,
                "which flarerigd? XDG_RUNTIME_DIR is not set, so pass --socket PATH (or set FLARERIG_SOCKET), "
                "or --root DIR (or set FLARERIG_ROOT) for the DIR/flarerigd.sock that `flarerigd --root DIR` serves");
  return connect(path);
}

Result<DaemonClient> DaemonClient::connect(const std::string& path) {
  const std::string hint =
      " — is flarerigd running? Start it with `flarerigd --root DIR --sim` (or --camera gphoto2), "
      "and pass the socket it prints with --socket.";
  if (path.empty()) return fail(ErrorCode::BadInput, "no daemon socket: pass --socket PATH" + hint);
  sockaddr_un addr{};
  if (path.size() >= sizeof addr.sun_path) return fail(ErrorCode::BadInput, "socket path too long: " + path);
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return fail(ErrorCode::Io, std::string("socket: ") + std::strerror(errno));
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, path.c_str(), sizeof addr.sun_path - 1);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    const int e = errno;
    ::close(fd);
    // Every way of not getting through is "cannot connect" (exit 3, docs/daemon.md).
    if (e == EACCES || e == EPERM)
      return fail(ErrorCode::NotFound,
                  "cannot reach flarerigd at " + path + ": " + std::strerror(e) +
                      " — the socket belongs to another user; flarerigd serves its owner only, unless started with "
                      "--allow-group GROUP (then join GROUP)");
    return fail(ErrorCode::NotFound, "cannot reach flarerigd at " + path + ": " + std::strerror(e) + hint);
  }
  return DaemonClient(fd);
}

DaemonClient::~DaemonClient() {
  if (fd_ >= 0) ::close(fd_);
}

Result<nlohmann::json> DaemonClient::read_line(int timeout_ms) {
  for (;;) {
    if (auto nl = buffer_.find('\n'); nl != std::string::npos) {
      std::string line = buffer_.substr(0, nl);
      buffer_.erase(0, nl + 1);
      auto j = nlohmann::json::parse(line, nullptr, false);
      if (j.is_discarded()) return fail(ErrorCode::Protocol, "the daemon sent something that is not JSON");
      return j;
    }
    pollfd p{fd_, POLLIN, 0};
    const int r = ::poll(&p, 1, timeout_ms);
    if (r < 0 && errno == EINTR) return fail(ErrorCode::Timeout, "interrupted", true);
    if (r == 0) return fail(ErrorCode::Timeout, "no answer from flarerigd", true);
    char buf[8192];
    const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
    if (n <= 0) return fail(ErrorCode::Disconnected, "flarerigd closed the connection", true);
    buffer_.append(buf, static_cast<size_t>(n));
  }
}

Result<nlohmann::json> DaemonClient::call(const std::string& method, const nlohmann::json& params) {
  const int id = next_id_++;
  const nlohmann::json p = params.is_null() ? nlohmann::json::object() : params;
  const std::string line = nlohmann::json{{"id", id}, {"method", method}, {"params", p}}.dump() + "\n";
  if (::send(fd_, line.data(), line.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(line.size())) {
    // The daemon may have closed after saying why (a refused user): that line is still readable.
    auto last = read_line(1000);
    if (last)
      if (auto e = connection_error(*last)) return std::unexpected(*e);
    return fail(ErrorCode::Disconnected, "flarerigd closed the connection", true);
  }
  for (;;) {
    auto reply = read_line(120000);  // a request can wait for the shot in progress
    if (!reply) return reply;
    if (auto e = connection_error(*reply)) return std::unexpected(*e);
    if (!reply->is_object() || reply->contains("event")) continue;  // events of an earlier subscribe
    if (const auto rid = reply->find("id"); rid == reply->end() || !rid->is_number_integer() || rid->get<int>() != id)
      continue;
    if (reply->value("ok", false)) return (*reply)["result"];
    const auto& e = (*reply)["error"];
    return fail(code_from_string(e.value("code", "")), e.value("message", "error"));
  }
}

Result<nlohmann::json> DaemonClient::raw(const std::string& line) {
  const std::string out = line + "\n";
  size_t done = 0;
  while (done < out.size()) {
    const ssize_t n = ::send(fd_, out.data() + done, out.size() - done, MSG_NOSIGNAL);
    if (n <= 0) break;  // the daemon may close on an oversize line; its reply is still readable
    done += static_cast<size_t>(n);
  }
  return read_line(10000);
}

Result<nlohmann::json> DaemonClient::next_event(int timeout_ms) {
  for (;;) {
    auto j = read_line(timeout_ms);
    if (!j || j->contains("event")) return j;
    if (auto e = connection_error(*j)) return std::unexpected(*e);
  }
}

}  // namespace flarerig::cli
