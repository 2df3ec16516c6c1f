// Fan-out of the engine's events to the page's Server-Sent-Event streams: publish() never blocks (it runs
// on the engine's worker, through the daemon's event sink); each stream has its own bounded queue that
// its HTTP thread drains. A stream that falls too far behind is closed (the page reconnects and reads
// the status again), so a stalled browser never holds memory or the engine.
#pragma once
#include <chrono>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace flarerig {

class EventHub {
 public:
  static constexpr size_t kMaxQueued = 1000;

  class Stream {
   public:
    // The next event line, or nothing after `wait` (a heartbeat is due) or when the stream is closed.
    std::optional<std::string> next(std::chrono::milliseconds wait);
    bool closed() const;
    bool ready() const;  // a line is queued, or the stream is closed: next() would not wait

   private:
    friend class EventHub;
    mutable std::mutex mutex_;
    std::condition_variable ready_;
    std::deque<std::string> queue_;
    bool closed_ = false;
  };

  std::shared_ptr<Stream> open();
  void release(const std::shared_ptr<Stream>& stream);
  void publish(const std::string& line);  // any thread, never blocks on a reader
  void close_all();                       // wakes every reader; later opens are closed at once
  size_t streams() const;

 private:
  mutable std::mutex mutex_;
  std::vector<std::shared_ptr<Stream>> streams_;
  bool closing_ = false;
};

}  // namespace flarerig
