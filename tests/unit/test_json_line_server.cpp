// The daemon socket under hostile conditions: a subscriber that stops reading, an exhausted fd limit,
// another uid on a socket someone made world-writable.
#include <fcntl.h>
#include <grp.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <poll.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <spdlog/sinks/ringbuffer_sink.h>
#include <spdlog/spdlog.h>

#include "daemon/api/json_line_server.h"

namespace flarerig {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

int connect_to(const std::string& path, int fd = -1) {
  if (fd < 0) fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::strncpy(a.sun_path, path.c_str(), sizeof a.sun_path - 1);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

bool send_all(int fd, const std::string& s) {
  return ::send(fd, s.data(), s.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(s.size());
}

// Reads one line (blocking, up to timeout_ms); empty on EOF or timeout.
std::string read_line(int fd, std::string& buf, int timeout_ms = 5000) {
  const auto until = Clock::now() + std::chrono::milliseconds(timeout_ms);
  for (;;) {
    if (auto nl = buf.find('\n'); nl != std::string::npos) {
      std::string line = buf.substr(0, nl);
      buf.erase(0, nl + 1);
      return line;
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now()).count();
    if (left <= 0) return {};
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(left)) <= 0) return {};
    char chunk[65536];
    const ssize_t n = ::recv(fd, chunk, sizeof chunk, 0);
    if (n <= 0) return {};
    buf.append(chunk, static_cast<size_t>(n));
  }
}

JsonLineServer::Handler ping_handler() {
  return [](const std::string& method, const nlohmann::json&, bool& subscribe,
            JsonLineServer::Respond) -> std::optional<Result<nlohmann::json>> {
    if (method == "subscribe") subscribe = true;
    return Result<nlohmann::json>(nlohmann::json{{"pong", method}});
  };
}

class JsonLineServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("flarerig-jls-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    fs::permissions(dir_, fs::perms::all);  // another uid must reach the socket file (the tests chmod it on purpose)
    socket_ = (dir_ / "s.sock").string();
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
  std::string socket_;
};

// The review's leftover: a subscriber that stops reading used to hold the socket thread up to 1 s per
// event. Now its events wait in its own buffer and `ping` from another client is answered meanwhile; it
// loses nothing while under the cap, and is dropped (with a logged reason) once above it.
TEST_F(JsonLineServerTest, ASubscriberThatStopsReadingDoesNotDelayOthers) {
  auto server = JsonLineServer::listen(socket_, ping_handler());
  ASSERT_TRUE(server) << server.error().message;
  std::atomic<bool> stop{false};
  std::thread serving([&] {
    while (!stop) server->poll_once(20);
  });

  const int sleepy = connect_to(socket_);
  ASSERT_GE(sleepy, 0);
  std::string sleepy_buf;
  ASSERT_TRUE(send_all(sleepy, R"({"id":1,"method":"subscribe"})"
                               "\n"));
  ASSERT_NE(read_line(sleepy, sleepy_buf), "");

  // 2.5 MB of events: far more than the socket buffer, less than the per-client cap.
  const std::string payload(64 * 1024, 'x');
  constexpr int kEvents = 40;
  for (int i = 0; i < kEvents; ++i) server->broadcast({{"event", "shot"}, {"n", i}, {"blob", payload}});

  const int other = connect_to(socket_);
  ASSERT_GE(other, 0);
  std::string other_buf;
  double worst_ms = 0;
  for (int i = 0; i < 20; ++i) {
    const auto t = Clock::now();
    ASSERT_TRUE(send_all(other, R"({"id":2,"method":"status"})"
                                "\n"));
    const auto reply = nlohmann::json::parse(read_line(other, other_buf), nullptr, false);
    ASSERT_TRUE(reply.is_object() && reply.value("ok", false)) << reply.dump();
    worst_ms = std::max(worst_ms, std::chrono::duration<double, std::milli>(Clock::now() - t).count());
  }
  EXPECT_LT(worst_ms, 300) << "status waited for the subscriber that does not read";

  // The slow subscriber, reading at last, gets every event, whole and in order.
  for (int i = 0; i < kEvents; ++i) {
    const auto e = nlohmann::json::parse(read_line(sleepy, sleepy_buf), nullptr, false);
    ASSERT_TRUE(e.is_object()) << "event " << i;
    EXPECT_EQ(e.value("n", -1), i);
    EXPECT_EQ(e.value("blob", "").size(), payload.size());
  }

  // Past the cap it is dropped; the other client is still served. Twice the cap: the kernel's socket
  // buffers take some of it first, and how much varies (a margin of 8 events was not always enough).
  const int events_past_cap = 2 * static_cast<int>(JsonLineServer::kMaxPendingOut / payload.size()) + 8;
  for (int i = 0; i < events_past_cap; ++i) server->broadcast({{"event", "shot"}, {"n", i}, {"blob", payload}});
  ASSERT_TRUE(send_all(other, R"({"id":3,"method":"status"})"
                              "\n"));
  EXPECT_NE(read_line(other, other_buf), "");
  int received = 0;
  while (!read_line(sleepy, sleepy_buf, 2000).empty()) ++received;
  EXPECT_LT(received, events_past_cap) << "the connection ends before the last event";
  stop = true;
  serving.join();
  EXPECT_EQ(server->dropped_slow_count(), 1u);
  ::close(sleepy);
  ::close(other);
}

// #16.14: with the fd limit exhausted, a pending connection keeps the listening socket readable; accept
// backs off instead of spinning on it, and serves the connection once an fd is free again. Run in a child
// process: it lowers its own RLIMIT_NOFILE.
TEST_F(JsonLineServerTest, AcceptBacksOffWhenTheFdLimitIsExhausted) {
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    auto fail_child = [](const std::string& why) {
      std::fprintf(stderr, "child: %s\n", why.c_str());
      std::fflush(stderr);
      ::_exit(1);
    };
    auto server = JsonLineServer::listen(socket_, ping_handler());
    if (!server) fail_child(server.error().message);
    const int client = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);  // made before the limit bites
    const int probe = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
    ::close(probe);
    rlimit lim{};
    ::getrlimit(RLIMIT_NOFILE, &lim);
    lim.rlim_cur = static_cast<rlim_t>(probe) + 4;
    if (::setrlimit(RLIMIT_NOFILE, &lim) != 0) fail_child("setrlimit");
    std::vector<int> hogs;
    for (int fd; (fd = ::open("/dev/null", O_RDONLY | O_CLOEXEC)) >= 0;) hogs.push_back(fd);
    if (errno != EMFILE) fail_child("expected EMFILE while filling the fd table");
    if (connect_to(socket_, client) < 0) fail_child("connect");

    int polls = 0;
    const auto until = Clock::now() + std::chrono::milliseconds(1500);
    while (Clock::now() < until) {
      server->poll_once(1000);
      ++polls;
    }
    // Spinning would be thousands of returns; backing off is two per kAcceptBackoffMs (the wait, then the
    // retry that meets EMFILE again).
    if (polls > 2 * (1500 / JsonLineServer::kAcceptBackoffMs) + 4)
      fail_child("poll_once returned " + std::to_string(polls) + " times in 1.5 s: accept spins");

    for (int fd : hogs) ::close(fd);
    if (!send_all(client, R"({"id":1,"method":"ping"})"
                          "\n"))
      fail_child("send");
    std::string buf;
    for (int i = 0; i < 40 && buf.find('\n') == std::string::npos; ++i) {
      server->poll_once(50);
      char chunk[4096];
      const ssize_t n = ::recv(client, chunk, sizeof chunk, MSG_DONTWAIT);
      if (n > 0) buf.append(chunk, static_cast<size_t>(n));
    }
    if (buf.find("\"pong\":\"ping\"") == std::string::npos)
      fail_child("the waiting client was not served once fds were free: '" + buf + "'");
    ::_exit(0);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "see the child's message above";
}

// #16.13: the socket's mode is not the only guard. With the socket made world-writable, another uid is
// refused by SO_PEERCRED with a message that says so; with allow_group(G) a member of G is served.
// Needs root (to become another uid), as in CI.
TEST_F(JsonLineServerTest, AnotherUidIsRefusedUnlessInTheAllowedGroup) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to connect as another uid (CI runs the tests as root)";
  constexpr uid_t kNobody = 65534;
  constexpr gid_t kLab = 64999;  // a group id nobody is in, given to the child as a supplementary group
  auto server = JsonLineServer::listen(socket_, ping_handler());
  ASSERT_TRUE(server) << server.error().message;
  ASSERT_EQ(::chmod(socket_.c_str(), 0777), 0);

  // A child becomes `uid` (with `groups`), sends a ping and writes the reply line to a pipe.
  auto reply_as = [&](uid_t uid, std::vector<gid_t> groups) -> std::string {
    int p[2];
    EXPECT_EQ(::pipe(p), 0);
    const pid_t pid = ::fork();
    if (pid == 0) {
      ::close(p[0]);
      if (::setgroups(groups.size(), groups.data()) != 0 || ::setgid(kNobody) != 0 || ::setuid(uid) != 0) ::_exit(2);
      const int fd = connect_to(socket_);
      if (fd < 0) ::_exit(3);
      std::string buf;
      (void)send_all(fd, R"({"id":1,"method":"ping"})"
                         "\n");
      const std::string line = read_line(fd, buf) + "\n";
      (void)!::write(p[1], line.data(), line.size());
      ::_exit(0);
    }
    ::close(p[1]);
    std::string out;
    const auto until = Clock::now() + std::chrono::seconds(10);
    while (Clock::now() < until) {
      server->poll_once(20);
      char chunk[4096];
      pollfd pf{p[0], POLLIN, 0};
      if (::poll(&pf, 1, 0) > 0) {
        const ssize_t n = ::read(p[0], chunk, sizeof chunk);
        if (n <= 0) break;
        out.append(chunk, static_cast<size_t>(n));
      }
    }
    ::close(p[0]);
    int status = 0;
    ::waitpid(pid, &status, 0);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "child status " << status;
    return out;
  };

  const auto refused = nlohmann::json::parse(reply_as(kNobody, {}), nullptr, false);
  ASSERT_TRUE(refused.is_object()) << refused.dump();
  EXPECT_FALSE(refused.value("ok", true));
  EXPECT_EQ(refused["error"].value("code", ""), JsonLineServer::kRefusedCode);
  EXPECT_NE(refused["error"].value("message", "").find("uid 65534 is refused"), std::string::npos) << refused.dump();
  EXPECT_NE(refused["error"].value("message", "").find("--allow-group"), std::string::npos) << refused.dump();
  EXPECT_EQ(server->refused_count(), 1u);

  ASSERT_TRUE(server->allow_group(kLab));
  struct stat st {};
  ASSERT_EQ(::stat(socket_.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0660u);
  EXPECT_EQ(st.st_gid, kLab);
  ASSERT_EQ(::chmod(socket_.c_str(), 0777), 0);  // nobody's primary group is not kLab: reach the peer check
  const auto served = nlohmann::json::parse(reply_as(kNobody, {kLab}), nullptr, false);
  EXPECT_TRUE(served.is_object() && served.value("ok", false)) << served.dump();
  const auto still_refused = nlohmann::json::parse(reply_as(kNobody, {}), nullptr, false);
  EXPECT_TRUE(still_refused.is_object() && !still_refused.value("ok", true)) << still_refused.dump();
}

// #30.7: 3,000 refused connections logged 3,000 warnings. Now one warning per 10 s, counting the rest.
TEST_F(JsonLineServerTest, RefusalsAreLoggedAtARate) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to connect as another uid";
  auto server = JsonLineServer::listen(socket_, ping_handler());
  ASSERT_TRUE(server) << server.error().message;
  ASSERT_EQ(::chmod(socket_.c_str(), 0777), 0);
  auto sink = std::make_shared<spdlog::sinks::ringbuffer_sink_mt>(1000);
  auto old = spdlog::default_logger();
  spdlog::set_default_logger(std::make_shared<spdlog::logger>("refusals", sink));
  constexpr int kConnects = 300;
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (::setgid(65534) != 0 || ::setuid(65534) != 0) ::_exit(2);
    for (int i = 0; i < kConnects; ++i) {
      const int fd = connect_to(socket_);
      if (fd < 0) ::_exit(3);
      std::string buf;
      (void)read_line(fd, buf);
      ::close(fd);
    }
    ::_exit(0);
  }
  const auto until = Clock::now() + std::chrono::seconds(20);
  int status = 0;
  while (Clock::now() < until && ::waitpid(pid, &status, WNOHANG) == 0) server->poll_once(5);
  server->poll_once(0);
  spdlog::set_default_logger(old);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "child status " << status;
  EXPECT_EQ(server->refused_count(), static_cast<std::uint64_t>(kConnects));
  int warnings = 0;
  for (const auto& line : sink->last_formatted())
    if (line.find("refused a connection from uid 65534") != std::string::npos) ++warnings;
  EXPECT_GE(warnings, 1);
  EXPECT_LE(warnings, 3) << "one warning per 10 s, not one per connection";
}

}  // namespace
}  // namespace flarerig
