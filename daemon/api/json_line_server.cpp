#include "daemon/api/json_line_server.h"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <vector>

#include <fcntl.h>
#include <grp.h>
#include <poll.h>
#include <pwd.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <spdlog/spdlog.h>

#include "daemon/api/request_line.h"

namespace flarerig {
namespace {

std::int64_t now_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// Whether the peer on `fd` (uid, primary gid from SO_PEERCRED) is in group `gid`: its primary group, or a
// supplementary group of the connecting process (SO_PEERGROUPS), else of its user (the group database).
bool peer_in_group(int fd, uid_t uid, gid_t primary, gid_t gid) {
  if (primary == gid) return true;
  std::vector<gid_t> groups(64);
  socklen_t len = static_cast<socklen_t>(groups.size() * sizeof(gid_t));
  int r = ::getsockopt(fd, SOL_SOCKET, SO_PEERGROUPS, groups.data(), &len);
  if (r != 0 && errno == ERANGE) {
    groups.resize(len / sizeof(gid_t) + 1);
    len = static_cast<socklen_t>(groups.size() * sizeof(gid_t));
    r = ::getsockopt(fd, SOL_SOCKET, SO_PEERGROUPS, groups.data(), &len);
  }
  if (r == 0) {
    groups.resize(len / sizeof(gid_t));
    return std::find(groups.begin(), groups.end(), gid) != groups.end();
  }
  std::vector<char> buf(16384);
  passwd pw{};
  passwd* found = nullptr;
  if (::getpwuid_r(uid, &pw, buf.data(), buf.size(), &found) != 0 || !found) return false;
  groups.assign(64, 0);
  int n = static_cast<int>(groups.size());
  if (::getgrouplist(pw.pw_name, pw.pw_gid, groups.data(), &n) < 0) {
    groups.resize(static_cast<size_t>(n));
    if (::getgrouplist(pw.pw_name, pw.pw_gid, groups.data(), &n) < 0) return false;
  }
  groups.resize(static_cast<size_t>(n));
  return std::find(groups.begin(), groups.end(), gid) != groups.end();
}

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

}  // namespace

Result<JsonLineServer> JsonLineServer::listen(const std::string& path, Handler handler) {
  sockaddr_un addr{};
  if (path.size() >= sizeof addr.sun_path)
    return fail(ErrorCode::BadInput, "socket path is too long (max 107 bytes): " + path);
  struct stat st {};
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
    : listen_fd_(o.listen_fd_),
      wake_read_(o.wake_read_),
      path_(std::move(o.path_)),
      handler_(std::move(o.handler_)),
      clients_(std::move(o.clients_)),
      next_client_(o.next_client_),
      outbox_(std::move(o.outbox_)),
      allowed_gid_(o.allowed_gid_),
      accept_paused_until_ms_(o.accept_paused_until_ms_),
      refused_(o.refused_),
      dropped_slow_(o.dropped_slow_),
      refusal_log_quiet_until_ms_(o.refusal_log_quiet_until_ms_),
      refused_unlogged_(o.refused_unlogged_) {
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

Status JsonLineServer::allow_group(gid_t gid) {
  if (::chown(path_.c_str(), static_cast<uid_t>(-1), gid) != 0)
    return fail(ErrorCode::Io,
                "cannot give " + path_ + " to group " + std::to_string(gid) + ": " + std::strerror(errno));
  if (::chmod(path_.c_str(), 0660) != 0)
    return fail(ErrorCode::Io, "cannot chmod 0660 " + path_ + ": " + std::strerror(errno));
  allowed_gid_ = gid;
  return {};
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
      if (to_it && !queue_line(it->first, it->second, o.line)) {
        drop(it++);
      } else {
        ++it;
      }
    }
  }
}

bool JsonLineServer::queue_line(int fd, Client& c, const std::string& line) {
  c.out.append(line).push_back('\n');
  if (!write_pending(fd, c)) return false;
  if (c.out.size() > kMaxPendingOut) {
    spdlog::warn(
        "socket client {} (pid {}) dropped: it stopped reading and {} bytes of replies and events wait for it (limit "
        "{})",
        c.id, c.pid, c.out.size(), kMaxPendingOut);
    ++dropped_slow_;
    return false;
  }
  return true;
}

bool JsonLineServer::write_pending(int fd, Client& c) {
  size_t done = 0;
  while (done < c.out.size()) {
    const ssize_t n = ::send(fd, c.out.data() + done, c.out.size() - done, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) {
      done += static_cast<size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;  // the rest goes when poll reports POLLOUT
    return false;
  }
  c.out.erase(0, done);
  return true;
}

void JsonLineServer::send_last_line(int fd, const std::string& line) {
  const std::string out = line + "\n";
  (void)!::send(fd, out.data(), out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
}

void JsonLineServer::drop(std::map<int, Client>::iterator it) {
  ::close(it->first);
  clients_.erase(it);
}

bool JsonLineServer::peer_allowed(int fd, Client& c, std::string& why) const {
  ucred cred{};
  socklen_t len = sizeof cred;
  if (::getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cred, &len) != 0) {
    why = std::string("flarerigd cannot tell who is connecting (SO_PEERCRED: ") + std::strerror(errno) + ")";
    return false;
  }
  c.uid = cred.uid;
  c.pid = cred.pid;
  const uid_t owner = ::geteuid();
  if (cred.uid == owner || cred.uid == 0) return true;
  if (allowed_gid_ && peer_in_group(fd, cred.uid, cred.gid, *allowed_gid_)) return true;
  why = "flarerigd on " + path_ + " serves uid " + std::to_string(owner) +
        (allowed_gid_ ? " and group " + std::to_string(*allowed_gid_) : "") + " only; uid " + std::to_string(cred.uid) +
        " is refused. Run flarerig as that user" +
        (allowed_gid_ ? ", or join the group" : ", or start flarerigd with --allow-group GROUP and join GROUP");
  return false;
}

void JsonLineServer::accept_clients() {
  for (;;) {
    const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC | SOCK_NONBLOCK);
    if (fd < 0) {
      if (errno == EINTR || errno == ECONNABORTED) continue;
      if (errno == EMFILE || errno == ENFILE || errno == ENOBUFS || errno == ENOMEM) {
        // The pending connection stays in the backlog and keeps the socket readable: stop polling it for a
        // while instead of spinning on it.
        if (accept_paused_until_ms_ == 0)  // once per episode, until an accept succeeds again
          spdlog::warn(
              "cannot accept a connection on {}: {}; accepting again in {} ms (clients are kept waiting, not refused)",
              path_, std::strerror(errno), kAcceptBackoffMs);
        accept_paused_until_ms_ = now_ms() + kAcceptBackoffMs;
      }
      return;
    }
    accept_paused_until_ms_ = 0;
    Client c;
    std::string why;
    if (!peer_allowed(fd, c, why)) {
      if (const std::int64_t now = now_ms(); now >= refusal_log_quiet_until_ms_) {
        spdlog::warn("refused a connection from uid {} (pid {}): not the socket's owner{}{}", c.uid, c.pid,
                     allowed_gid_ ? " nor in the allowed group" : "",
                     refused_unlogged_
                         ? fmt::format(" ({} more refused since the last such warning)", refused_unlogged_)
                         : std::string());
        refused_unlogged_ = 0;
        refusal_log_quiet_until_ms_ = now + kRefusalLogEveryMs;
      } else {
        ++refused_unlogged_;
      }
      send_last_line(fd, error_reply(nullptr, kRefusedCode, why).dump());
      ::close(fd);
      ++refused_;
      continue;
    }
    c.id = next_client_++;
    clients_[fd] = std::move(c);
  }
}

std::optional<nlohmann::json> JsonLineServer::handle_line(const std::string& line, Client& c) {
  auto req = parse_request_line(line);
  if (!req)
    return error_reply(req.error().id, std::string(to_string(req.error().error.code)), req.error().error.message);
  bool subscribe = false;
  std::weak_ptr<Outbox> outbox = outbox_;
  Respond later = [outbox, client = c.id, id = req->id](Result<nlohmann::json> r) {
    if (auto o = outbox.lock()) o->push({client, reply_to(id, r).dump()});
  };
  auto result = handler_(req->method, req->params, subscribe, std::move(later));
  if (subscribe) c.subscribed = true;
  if (!result) return std::nullopt;  // answered later
  return reply_to(req->id, *result);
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
      send_last_line(
          fd,
          error_reply(nullptr, std::string(to_string(ErrorCode::BadInput)), "request line longer than 64 KiB").dump());
      return false;
    }
  }
  for (size_t nl; (nl = c.in.find('\n')) != std::string::npos;) {
    std::string line = c.in.substr(0, nl);
    c.in.erase(0, nl + 1);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    if (line.size() > kMaxLine) {
      send_last_line(
          fd,
          error_reply(nullptr, std::string(to_string(ErrorCode::BadInput)), "request line longer than 64 KiB").dump());
      return false;
    }
    if (auto reply = handle_line(line, c); reply && !queue_line(fd, c, reply->dump())) return false;
  }
  return true;
}

bool JsonLineServer::poll_once(int timeout_ms) {
  std::vector<pollfd> fds{{wake_read_, POLLIN, 0}};
  const std::int64_t now = now_ms();
  const bool accepting =
      now >= accept_paused_until_ms_;  // 0: never paused; kept until an accept succeeds (one warning)
  if (accepting) {
    fds.push_back({listen_fd_, POLLIN, 0});
  } else {
    const auto wait = static_cast<int>(accept_paused_until_ms_ - now);
    timeout_ms = timeout_ms < 0 ? wait : std::min(timeout_ms, wait);
  }
  const size_t first_client = fds.size();
  for (const auto& [fd, c] : clients_)
    fds.push_back({fd, static_cast<short>(POLLIN | (c.out.empty() ? 0 : POLLOUT)), 0});
  const int r = ::poll(fds.data(), fds.size(), timeout_ms);
  if (r < 0) return errno != EINTR;
  if (accepting && (fds[1].revents & POLLIN)) accept_clients();
  for (size_t i = first_client; i < fds.size(); ++i) {
    if (!fds[i].revents) continue;
    auto it = clients_.find(fds[i].fd);
    if (it == clients_.end()) continue;
    bool ok = true;
    if (fds[i].revents & POLLOUT) ok = write_pending(it->first, it->second);
    if (ok && (fds[i].revents & (POLLIN | POLLHUP | POLLERR))) ok = serve(it->first, it->second);
    if (!ok) drop(it);
  }
  flush_outbox();  // replies answered later and events, whether or not the pipe woke us
  return true;
}

void JsonLineServer::broadcast(const nlohmann::json& event) { outbox_->push({0, event.dump()}); }

}  // namespace flarerig
