#include "daemon/api/json_line_server.h"

#include <cerrno>
#include <cstring>
#include <vector>

#include <fcntl.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

namespace flarerig {
namespace {

bool someone_listening(const std::string& path) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return false;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, path.c_str(), sizeof addr.sun_path - 1);
  const bool ok = ::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0;
  ::close(fd);
  return ok;
}

nlohmann::json error_reply(const nlohmann::json& id, const std::string& code, const std::string& message) {
  return {{"id", id}, {"ok", false}, {"error", {{"code", code}, {"message", message}}}};
}

}  // namespace

Result<JsonLineServer> JsonLineServer::listen(const std::string& path, Handler handler) {
  sockaddr_un addr{};
  if (path.size() >= sizeof addr.sun_path) return fail(ErrorCode::BadInput, "socket path is too long (max 107 bytes): " + path);
  struct stat st{};
  if (::lstat(path.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode)) return fail(ErrorCode::BadInput, path + " exists and is not a socket");
    if (someone_listening(path)) return fail(ErrorCode::Claimed, "another flarerigd is already serving " + path);
    ::unlink(path.c_str());  // stale: its daemon died
  }
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd < 0) return fail(ErrorCode::Io, std::string("socket: ") + std::strerror(errno));
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, path.c_str(), sizeof addr.sun_path - 1);
  const mode_t old = ::umask(0177);  // the socket is created 0600: only this user drives the rig
  const int b = ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
  ::umask(old);
  if (b != 0 || ::listen(fd, 16) != 0) {
    const int e = errno;
    ::close(fd);
    return fail(ErrorCode::Io, "cannot listen on " + path + ": " + std::strerror(e));
  }
  return JsonLineServer(fd, path, std::move(handler));
}

JsonLineServer::JsonLineServer(int fd, std::string path, Handler handler)
    : listen_fd_(fd), path_(std::move(path)), handler_(std::move(handler)), outbox_(std::make_shared<Outbox>()) {
  int p[2];
  if (::pipe2(p, O_CLOEXEC | O_NONBLOCK) == 0) {
    wake_read_ = p[0];
    outbox_->wake_write = p[1];
  }
}

JsonLineServer::JsonLineServer(JsonLineServer&& o) noexcept
    : listen_fd_(o.listen_fd_), wake_read_(o.wake_read_), path_(std::move(o.path_)), handler_(std::move(o.handler_)),
      clients_(std::move(o.clients_)), next_client_(o.next_client_), outbox_(std::move(o.outbox_)) {
  o.listen_fd_ = -1;
  o.wake_read_ = -1;
  o.clients_.clear();
}

JsonLineServer::~JsonLineServer() {
  for (auto& [fd, _] : clients_) ::close(fd);
  if (listen_fd_ >= 0) {
    ::close(listen_fd_);
    ::unlink(path_.c_str());
  }
  if (outbox_) {
    std::lock_guard lock(outbox_->mutex);
    if (outbox_->wake_write >= 0) ::close(outbox_->wake_write);
    outbox_->wake_write = -1;  // a reply arriving after shutdown is dropped, never written to a closed pipe
  }
  if (wake_read_ >= 0) ::close(wake_read_);
}

void JsonLineServer::Outbox::push(Outgoing o) {
  std::lock_guard lock(mutex);
  if (wake_write < 0) return;
  lines.push_back(std::move(o));
  const char byte = 1;
  (void)!::write(wake_write, &byte, 1);  // a full pipe already means "wake up"
}

void JsonLineServer::flush_outbox() {
  char buf[256];
  while (::read(wake_read_, buf, sizeof buf) > 0) {}
  std::vector<Outgoing> lines;
  {
    std::lock_guard lock(outbox_->mutex);
    lines.swap(outbox_->lines);
  }
  for (const auto& o : lines) {
    for (auto it = clients_.begin(); it != clients_.end();) {
      const bool to_it = o.client == 0 ? it->second.subscribed : it->second.id == o.client;
      if (to_it && !send_line(it->first, o.line)) {
        ::close(it->first);
        it = clients_.erase(it);
      } else {
        ++it;
      }
    }
  }
}

bool JsonLineServer::send_line(int fd, const std::string& line) {
  std::string out = line + "\n";
  size_t done = 0;
  while (done < out.size()) {
    const ssize_t n = ::send(fd, out.data() + done, out.size() - done, MSG_NOSIGNAL);
    if (n > 0) { done += static_cast<size_t>(n); continue; }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno == EAGAIN) {
      pollfd p{fd, POLLOUT, 0};
      if (::poll(&p, 1, 1000) <= 0) return false;  // a client that stops reading is dropped
      continue;
    }
    return false;
  }
  return true;
}

void JsonLineServer::accept_clients() {
  for (;;) {
    const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC | SOCK_NONBLOCK);
    if (fd < 0) return;
    Client c;
    c.id = next_client_++;
    clients_[fd] = std::move(c);
  }
}

std::optional<nlohmann::json> JsonLineServer::handle_line(const std::string& line, Client& c) {
  const nlohmann::json req = nlohmann::json::parse(line, nullptr, false);
  if (req.is_discarded()) return error_reply(nullptr, std::string(to_string(ErrorCode::BadInput)), "invalid JSON");
  if (!req.is_object()) return error_reply(nullptr, std::string(to_string(ErrorCode::BadInput)), "a request is a JSON object");
  const nlohmann::json id = req.contains("id") ? req["id"] : nlohmann::json(nullptr);
  if (!req.contains("method") || !req["method"].is_string()) return error_reply(id, std::string(to_string(ErrorCode::BadInput)), "the request needs a string 'method'");
  const nlohmann::json params = req.value("params", nlohmann::json::object());
  if (!params.is_object()) return error_reply(id, std::string(to_string(ErrorCode::BadInput)), "'params' must be an object");
  bool subscribe = false;
  auto reply_line = [id](const Result<nlohmann::json>& r) -> nlohmann::json {
    if (!r) return error_reply(id, std::string(to_string(r.error().code)), r.error().message);
    return {{"id", id}, {"ok", true}, {"result", *r}};
  };
  std::weak_ptr<Outbox> outbox = outbox_;
  Respond later = [outbox, client = c.id, reply_line](Result<nlohmann::json> r) {
    if (auto o = outbox.lock()) o->push({client, reply_line(r).dump()});
  };
  auto result = handler_(req["method"].get<std::string>(), params, subscribe, std::move(later));
  if (subscribe) c.subscribed = true;
  if (!result) return std::nullopt;  // answered later
  return reply_line(*result);
}

bool JsonLineServer::serve(int fd, Client& c) {
  char buf[8192];
  for (;;) {
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n == 0) return false;
    if (n < 0) {
      if (errno == EAGAIN || errno == EINTR) break;
      return false;
    }
    c.in.append(buf, static_cast<size_t>(n));
    if (c.in.size() > kMaxLine && c.in.find('\n') == std::string::npos) {
      send_line(fd, error_reply(nullptr, std::string(to_string(ErrorCode::BadInput)), "request line longer than 64 KiB").dump());
      return false;
    }
  }
  for (size_t nl; (nl = c.in.find('\n')) != std::string::npos;) {
    std::string line = c.in.substr(0, nl);
    c.in.erase(0, nl + 1);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    if (line.size() > kMaxLine) {
      send_line(fd, error_reply(nullptr, std::string(to_string(ErrorCode::BadInput)), "request line longer than 64 KiB").dump());
      return false;
    }
    if (auto reply = handle_line(line, c); reply && !send_line(fd, reply->dump())) return false;
  }
  return true;
}

bool JsonLineServer::poll_once(int timeout_ms) {
  std::vector<pollfd> fds{{listen_fd_, POLLIN, 0}, {wake_read_, POLLIN, 0}};
  for (const auto& [fd, _] : clients_) fds.push_back({fd, POLLIN, 0});
  const int r = ::poll(fds.data(), fds.size(), timeout_ms);
  if (r < 0) return errno != EINTR;
  if (fds[0].revents & POLLIN) accept_clients();
  for (size_t i = 2; i < fds.size(); ++i) {
    if (!fds[i].revents) continue;
    auto it = clients_.find(fds[i].fd);
    if (it == clients_.end()) continue;
    if (!serve(it->first, it->second)) {
      ::close(it->first);
      clients_.erase(it);
    }
  }
  flush_outbox();  // replies answered later and events, whether or not the pipe woke us
  return true;
}

void JsonLineServer::broadcast(const nlohmann::json& event) { outbox_->push({0, event.dump()}); }

}  // namespace flarerig
