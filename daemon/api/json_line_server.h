// JSON lines over a Unix domain socket: one request object per line, one reply per request, and an
// event stream for clients that subscribed. Malformed input gets an error reply, never a crash; a line
// longer than the cap gets an error and the connection is closed (the daemon keeps serving others).
// A handler may answer later, from any thread (a request the engine's worker handles): the reply and
// broadcast events are queued and a wake-up pipe makes poll_once() send them, so the thread that serves
// the socket never waits for a device.
//
// Who may connect: the socket's owner (and root). Every accepted connection's peer is checked with
// SO_PEERCRED; another uid gets one error line saying why, and the connection is closed. allow_group()
// opens it to the members of one group (a shared lab machine): the socket is then mode 0660 in that group.
//
// Output never blocks the socket thread: each client has its own output buffer, written as the socket
// takes it (POLLOUT). A client that stops reading is kept until kMaxPendingOut bytes wait for it, then
// dropped with a logged reason; the other clients are served meanwhile.
//
// With the fd limit exhausted (EMFILE) accept() backs off for kAcceptBackoffMs instead of spinning.
#pragma once
#include <functional>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <vector>
#include <string>

#include <sys/types.h>

#include <nlohmann/json.hpp>

#include "drivers/core/error.h"

namespace flarerig {

class JsonLineServer {
 public:
  static constexpr size_t kMaxLine = 64 * 1024;
  static constexpr size_t kMaxPendingOut = 4 * 1024 * 1024;  // bytes queued for one client before it is dropped
  static constexpr int kAcceptBackoffMs = 250;
  // The wire code of the reply a refused peer gets (cli/client.cpp reads it as "cannot connect").
  static constexpr const char* kRefusedCode = "permission-denied";
  // Sends the reply to a request answered later; callable once, from any thread.
  using Respond = std::function<void(Result<nlohmann::json>)>;
  // Returns the `result` of a reply or an error, or nothing when `later` will be called with it;
  // `subscribe` marks the client as an event subscriber.
  using Handler = std::function<std::optional<Result<nlohmann::json>>(
      const std::string& method, const nlohmann::json& params, bool& subscribe, Respond later)>;

  // Binds `path` with mode 0600; a stale socket file (nobody listening) is replaced, a live one is an error.
  static Result<JsonLineServer> listen(const std::string& path, Handler handler);
  JsonLineServer(JsonLineServer&&) noexcept;
  JsonLineServer& operator=(JsonLineServer&&) = delete;
  ~JsonLineServer();

  // Waits up to timeout_ms for activity and serves it. Returns false if interrupted by a signal.
  bool poll_once(int timeout_ms);
  void broadcast(const nlohmann::json& event);  // any thread
  // Lets the members of group `gid` (primary or supplementary) connect too; chgrp + chmod 0660 the socket.
  Status allow_group(gid_t gid);
  // Connections closed so far because their peer was refused / because they stopped reading.
  std::uint64_t refused_count() const { return refused_; }
  std::uint64_t dropped_slow_count() const { return dropped_slow_; }
  const std::string& path() const { return path_; }

 private:
  JsonLineServer(int fd, std::string path, Handler handler);
  struct Client {
    std::uint64_t id = 0;  // fds are reused; a late reply must not reach the next client on the same fd
    std::string in;
    std::string out;  // bytes not yet taken by the socket
    bool subscribed = false;
    uid_t uid = 0;
    pid_t pid = 0;
  };
  struct Outgoing {
    std::uint64_t client = 0;  // 0: a broadcast to the subscribers
    std::string line;
  };
  // Queued replies and events, shared with the threads that answer later.
  struct Outbox {
    std::mutex mutex;
    std::vector<Outgoing> lines;
    int wake_write = -1;
    void push(Outgoing o);
  };
  void accept_clients();
  bool peer_allowed(int fd, Client& c, std::string& why) const;
  bool serve(int fd, Client& c);  // false: close the connection
  std::optional<nlohmann::json> handle_line(const std::string& line, Client& c);
  void flush_outbox();
  // Queues a line for the client and writes what the socket takes now; false: drop the client.
  bool queue_line(int fd, Client& c, const std::string& line);
  bool write_pending(int fd, Client& c);                        // false: the connection is broken
  static void send_last_line(int fd, const std::string& line);  // best effort, just before a close
  void drop(std::map<int, Client>::iterator it);

  int listen_fd_ = -1;
  int wake_read_ = -1;
  std::string path_;
  Handler handler_;
  std::map<int, Client> clients_;
  std::uint64_t next_client_ = 1;
  std::shared_ptr<Outbox> outbox_;
  std::optional<gid_t> allowed_gid_;
  std::int64_t accept_paused_until_ms_ = 0;  // steady clock; 0: accepting
  std::uint64_t refused_ = 0, dropped_slow_ = 0;
  // Refusals are logged once per kRefusalLogEveryMs, with a count of those not logged (#30.7: 3,000
  // refused connects logged 3,000 warnings).
  static constexpr std::int64_t kRefusalLogEveryMs = 10000;
  std::int64_t refusal_log_quiet_until_ms_ = 0;
  std::uint64_t refused_unlogged_ = 0;
};

}  // namespace flarerig
