#include "daemon/engine/engine_host.h"

#include "daemon/engine/kind_registry.h"

namespace flarerig {

EngineHost::EngineHost(Catalog& catalog, Rig& rig, EngineCore::EventSink sink)
    : catalog_(catalog),
      rig_(rig),
      core_(catalog, [this](const nlohmann::json& e) { held_.push_back(e); }),
      sink_(std::move(sink)) {
  snapshot_ = daemon_status_of(core_.status());
}

EngineHost::~EngineHost() { stop(); }

Status EngineHost::restore() {
  KindContext ctx{core_, catalog_, rig_};
  auto s = restore_open_session(ctx);
  publish();
  return s;
}

void EngineHost::start() {
  if (worker_.joinable()) return;
  stopping_ = false;
  worker_ = std::thread([this] { run(); });
}

void EngineHost::stop() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  core_.interrupt();
  changed_.notify_all();
  if (worker_.joinable()) worker_.join();
}

void EngineHost::post(const std::string& method, const nlohmann::json& params, Reply reply) {
  {
    std::lock_guard lock(mutex_);
    queue_.push_back({method, params, std::move(reply)});
  }
  // Raised after the request is queued: the worker clears the interrupt before it takes the queue, so
  // either the step is cut short or the request was already taken.
  if (method == "abort" || (method == "pause" && params.value("immediate", false))) core_.interrupt();
  changed_.notify_all();
}

nlohmann::json EngineHost::status() const {
  std::lock_guard lock(mutex_);
  return snapshot_;
}

nlohmann::json EngineHost::wait_for(const std::vector<std::string>& states, std::chrono::milliseconds timeout) const {
  std::unique_lock lock(mutex_);
  changed_.wait_for(lock, timeout, [&] {
    const std::string st = snapshot_.value("state", "");
    return std::find(states.begin(), states.end(), st) != states.end();
  });
  return snapshot_;
}

void EngineHost::publish() {
  auto s = daemon_status_of(core_.status());
  {
    std::lock_guard lock(mutex_);
    snapshot_ = std::move(s);
  }
  changed_.notify_all();
  // Events go out only now: a client that asks for the status after an event never gets an older one.
  std::vector<nlohmann::json> events;
  events.swap(held_);
  if (sink_)
    for (const auto& e : events) sink_(e);
}

Result<nlohmann::json> EngineHost::execute(const std::string& method, const nlohmann::json& p) {
  Status s;
  if (method == "pause") {
    s = core_.pause(p.value("immediate", false));
  } else if (method == "resume") {
    s = core_.resume();
  } else if (method == "abort") {
    s = core_.abort(p.value("reason", ""));
  } else if (const KindRequest* request = find_kind_request(method)) {
    KindContext ctx{core_, catalog_, rig_};
    s = request->handle(ctx, p);
  } else {
    return fail(ErrorCode::BadInput, "unknown method '" + method + "'");
  }
  if (!s) return std::unexpected(s.error());
  return daemon_status_of(core_.status());
}

void EngineHost::run() {
  for (;;) {
    core_.clear_interrupt();
    std::deque<Request> batch;
    {
      std::unique_lock lock(mutex_);
      if (!core_.wants_work())
        changed_.wait_for(lock, std::chrono::milliseconds(250), [&] { return stopping_ || !queue_.empty(); });
      if (stopping_) return;
      batch.swap(queue_);
    }
    for (auto& r : batch) {
      auto result = execute(r.method, r.params);
      publish();
      if (r.reply) r.reply(std::move(result));
    }
    if (core_.wants_work()) {
      core_.step();
      publish();
    }
  }
}

}  // namespace flarerig
