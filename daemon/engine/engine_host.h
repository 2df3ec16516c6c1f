// EngineHost: runs an EngineCore on its own worker thread, so that no client ever waits on a device.
// status() reads the snapshot the worker publishes after every change (it answers at once, whatever
// the rig is doing); every other request is queued and answered when the worker gets to it; pause --now
// and abort also raise the interrupt, which cuts a capture wait or a plate move short (the driver stops
// the plate) — the step then commits nothing, and the command is handled next.
#pragma once
#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "daemon/engine/rig.h"
#include "daemon/engine/engine_core.h"
#include "daemon/engine/kind_registry.h"

namespace flarerig {

class EngineHost {
 public:
  using Reply = std::function<void(Result<nlohmann::json>)>;

  EngineHost(Catalog& catalog, Rig& rig, EngineCore::EventSink sink);
  ~EngineHost();
  EngineHost(const EngineHost&) = delete;
  EngineHost& operator=(const EngineHost&) = delete;

  Status restore();  // the open session of the dataset, before start()
  void start();      // starts the worker
  void stop();       // interrupts the current step and joins the worker

  // Queues a request (pause, resume, abort or a registered kind's: start, calibrate, confirm, ...); `reply` is
  // called on the worker thread with the daemon's status or the error.
  void post(const std::string& method, const nlohmann::json& params, Reply reply);
  nlohmann::json status() const;  // the latest snapshot
  // Waits until the snapshot's state is one of `states` (or the timeout passes); for tools and tests.
  nlohmann::json wait_for(const std::vector<std::string>& states, std::chrono::milliseconds timeout) const;

  const EngineCore& core() const { return core_; }  // worker-owned: read only when the worker is stopped

 private:
  struct Request {
    std::string method;
    nlohmann::json params;
    Reply reply;
  };
  void run();
  Result<nlohmann::json> execute(const std::string& method, const nlohmann::json& params);
  void publish();

  Catalog& catalog_;
  Rig& rig_;
  EngineCore core_;
  mutable std::mutex mutex_;
  mutable std::condition_variable changed_;
  std::deque<Request> queue_;
  nlohmann::json snapshot_;
  std::vector<nlohmann::json> held_;  // the core's events, sent after the snapshot that includes them
  EngineCore::EventSink sink_;
  bool stopping_ = false;
  std::thread worker_;
};

}  // namespace flarerig
