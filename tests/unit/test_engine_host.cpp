// The engine's worker and the socket: status answers at once while a capture or a plate move is in
// progress, and pause --now / abort cut those waits short without half a shot in the catalogue.
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <thread>

#include <gtest/gtest.h>

#include "daemon/api/engine_api.h"
#include "daemon/api/json_line_server.h"
#include "compose/backends.h"
#include "daemon/engine/engine_host.h"

namespace flarerig {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// A blocking JSON-lines client on the daemon's socket.
class Client {
 public:
  explicit Client(const std::string& path) {
    fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, path.c_str(), sizeof a.sun_path - 1);
    connected_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  }
  ~Client() { ::close(fd_); }
  bool connected() const { return connected_; }
  nlohmann::json call(const std::string& method, const nlohmann::json& params = nlohmann::json::object()) {
    const std::string line = nlohmann::json{{"id", 1}, {"method", method}, {"params", params}}.dump() + "\n";
    if (::send(fd_, line.data(), line.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(line.size())) return nullptr;
    for (;;) {
      if (auto nl = in_.find('\n'); nl != std::string::npos) {
        auto reply = nlohmann::json::parse(in_.substr(0, nl), nullptr, false);
        in_.erase(0, nl + 1);
        return reply;
      }
      char buf[65536];
      const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) return nullptr;
      in_.append(buf, static_cast<size_t>(n));
    }
  }

 private:
  int fd_ = -1;
  bool connected_ = false;
  std::string in_;
};

class Daemon {
 public:
  Daemon(const fs::path& root, SimRigOptions o) : catalog_(*Catalog::open(root)), rig_(std::move(*make_sim_rig(o))) {
    host_ = std::make_unique<EngineHost>(catalog_, rig_, [this](const nlohmann::json& e) {
      if (server_) server_->broadcast(e);
    });
    socket_ = (root / "d.sock").string();
    auto s = JsonLineServer::listen(
        socket_, [this](const std::string& m, const nlohmann::json& p, bool& sub, JsonLineServer::Respond later) {
          return handle_request(*host_, m, p, sub, std::move(later));
        });
    server_ = std::make_unique<JsonLineServer>(std::move(*s));
    if (rig_.plate) (void)rig_.plate->open();
    host_->start();
    serving_ = std::thread([this] {
      while (!stop_) server_->poll_once(20);
    });
  }
  ~Daemon() {
    host_->stop();
    stop_ = true;
    serving_.join();
    server_.reset();
  }
  const std::string& socket() const { return socket_; }
  EngineHost& host() { return *host_; }
  std::int64_t count(const char* sql) { return *catalog_.db().query_int(sql); }  // only with the worker idle

 private:
  Catalog catalog_;
  Rig rig_;
  std::unique_ptr<EngineHost> host_;
  std::unique_ptr<JsonLineServer> server_;
  std::string socket_;
  std::atomic<bool> stop_{false};
  std::thread serving_;
};

double ms_since(Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); }

// The slowest of `n` status round trips through the socket.
double slowest_status_ms(Client& c, int n) {
  double worst = 0;
  for (int i = 0; i < n; ++i) {
    const auto t = Clock::now();
    auto r = c.call("status");
    EXPECT_TRUE(r.is_object() && r.value("ok", false));
    worst = std::max(worst, ms_since(t));
  }
  return worst;
}

class EngineHostTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("flarerig-host-" + std::to_string(::getpid()) + "-" +
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  void TearDown() override { fs::remove_all(root_); }
  fs::path root_;
};

TEST_F(EngineHostTest, StatusAnswersDuringACaptureAndAbortLandsInIt) {
  SimRigOptions o;
  o.width = 384;
  o.height = 256;
  o.plate = false;
  o.capture_ms = 4000;  // a long exposure: the worker waits on the camera
  Daemon d(root_, o);
  Client c(d.socket());
  ASSERT_TRUE(c.connected());
  auto started = c.call("start", {{"plan", {{"operator", "ana"}, {"scenes", 1}, {"degradations", 1}, {"shots", 1}}}});
  ASSERT_TRUE(started.value("ok", false)) << started.dump();
  ASSERT_TRUE(c.call("confirm").value("ok", false));
  const auto t0 = Clock::now();
  ASSERT_TRUE(c.call("confirm").value("ok", false));  // POSITION -> the GT capture starts on the worker
  EXPECT_LT(ms_since(t0), 1000) << "confirm is answered without waiting for the shot";
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const double worst = slowest_status_ms(c, 20);
  EXPECT_LT(worst, 100) << "status waits for nothing";
  auto st = c.call("status")["result"];
  EXPECT_EQ(st["state"], "running");
  EXPECT_TRUE(st["last_shot"].is_null()) << "the GT is still being exposed";
  const auto ta = Clock::now();
  auto aborted = c.call("abort", {{"reason", "clouds"}});
  const double abort_ms = ms_since(ta);
  ASSERT_TRUE(aborted.value("ok", false)) << aborted.dump();
  EXPECT_EQ(aborted["result"]["state"], "aborted");
  EXPECT_LT(abort_ms, 1500) << "abort interrupts the 4 s capture";
  d.host().stop();
  EXPECT_EQ(d.count("SELECT count(*) FROM capture"), 0) << "the interrupted shot is not catalogued";
  EXPECT_EQ(d.count("SELECT count(*) FROM session WHERE status = 'aborted' AND abort_reason = 'clouds'"), 1);
  std::printf("status during a capture: slowest of 20 round trips %.2f ms; abort landed in %.0f ms\n", worst, abort_ms);
}

TEST_F(EngineHostTest, StatusAnswersDuringAPlateMovePauseNowAndAbortStopIt) {
  SimRigOptions o;
  o.width = 640;
  o.height = 427;
  Daemon d(root_, o);
  Client c(d.socket());
  ASSERT_TRUE(c.connected());
  // Two points 140 mm apart: the sim stage (40 mm/s) needs 3.5 s for the move between them.
  nlohmann::json plan = {
      {"lens_state", "oil"}, {"grid_x", 2}, {"grid_y", 1}, {"brackets_s", {0.0001, 0.01}}, {"settle_ms", 0}};
  ASSERT_TRUE(c.call("calibrate", {{"plan", plan}}).value("ok", false));
  nlohmann::json st;
  for (int i = 0; i < 400; ++i) {
    st = c.call("status")["result"];
    if (st["progress"].value("frames_done", 0) == 3) break;  // point 1 shot: the stage is on its way to point 2
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_EQ(st["progress"].value("frames_done", 0), 3) << st.dump();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const double worst = slowest_status_ms(c, 20);
  EXPECT_LT(worst, 100);
  const auto tp = Clock::now();
  auto paused = c.call("pause", {{"immediate", true}});
  const double pause_ms = ms_since(tp);
  ASSERT_TRUE(paused.value("ok", false)) << paused.dump();
  EXPECT_EQ(paused["result"]["state"], "paused");
  EXPECT_LT(pause_ms, 1500) << "pause --now stops the move (PSFP STOP) instead of waiting for it";
  EXPECT_EQ(paused["result"]["progress"]["frames_done"], 3) << "no frame of point 2";
  ASSERT_TRUE(c.call("resume").value("ok", false));  // re-homes, then moves to point 2 again
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  const auto ta = Clock::now();
  auto aborted = c.call("abort", {{"reason", "wrong LED"}});
  const double abort_ms = ms_since(ta);
  ASSERT_TRUE(aborted.value("ok", false)) << aborted.dump();
  EXPECT_EQ(aborted["result"]["state"], "aborted");
  EXPECT_LT(abort_ms, 1500);
  d.host().stop();
  EXPECT_EQ(d.count("SELECT count(*) FROM calibration_frame"), 3);
  EXPECT_EQ(d.count("SELECT count(*) FROM event WHERE kind = 'paused'"), 1);
  std::printf(
      "status during a plate move: slowest of 20 round trips %.2f ms; pause --now landed in %.0f ms, abort in %.0f "
      "ms\n",
      worst, pause_ms, abort_ms);
}

}  // namespace
}  // namespace flarerig

namespace flarerig {
namespace {

// #16.1 / 16.3: another process holds the catalogue locked while a shot commits. The daemon keeps
// answering; the commit fails after SQLite's busy timeout and the session suspends; resume quarantines
// the file the failed step left (as a restart would) and shoots the step again: no restart needed.
TEST_F(EngineHostTest, AFailedCommitSuspendsAndResumeRecoversWithoutARestart) {
  SimRigOptions o;
  o.width = 384;
  o.height = 256;
  o.plate = false;
  o.capture_ms = 800;
  Daemon d(root_, o);
  Client c(d.socket());
  ASSERT_TRUE(c.call("start", {{"plan", {{"operator", "ana"}, {"scenes", 1}, {"degradations", 1}, {"shots", 1}}}})
                  .value("ok", false));
  ASSERT_TRUE(c.call("confirm").value("ok", false));
  ASSERT_TRUE(c.call("confirm").value("ok", false));  // the GT capture starts (800 ms)
  auto other = Database::open(root_ / "catalog.sqlite");
  ASSERT_TRUE(other);
  ASSERT_TRUE(other->exec("BEGIN EXCLUSIVE"));  // held across the GT's commit
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  const double worst = slowest_status_ms(c, 10);
  EXPECT_LT(worst, 100) << "status answers while the worker waits on the lock";
  nlohmann::json st;
  for (int i = 0; i < 200; ++i) {
    st = c.call("status")["result"];
    if (st.value("state", "") == "suspended") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_EQ(st.value("state", ""), "suspended") << st.dump();
  EXPECT_NE(st.value("fault", "").find("lock"), std::string::npos) << st.dump();
  ASSERT_TRUE(other->exec("ROLLBACK"));
  EXPECT_TRUE(fs::exists(root_ / "sessions/s0001/scene-01/gt-01.png")) << "the file is in place, without its row";
  auto resumed = c.call("resume");
  ASSERT_TRUE(resumed.value("ok", false)) << resumed.dump();
  for (int i = 0; i < 200; ++i) {
    st = c.call("status")["result"];
    if (!st["prompt"].is_null() && st["prompt"].value("kind", "") == "degrade") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_EQ(st["prompt"].value("kind", ""), "degrade") << "the GT was shot again and committed: " << st.dump();
  d.host().stop();
  EXPECT_EQ(d.count("SELECT count(*) FROM capture WHERE kind = 'gt'"), 1);
  EXPECT_EQ(d.count("SELECT count(*) FROM event WHERE kind = 'quarantined'"), 1);
  std::printf("status while the catalogue was locked by another process: slowest of 10 round trips %.2f ms\n", worst);
}

}  // namespace
}  // namespace flarerig
