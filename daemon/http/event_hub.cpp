#include "daemon/http/event_hub.h"

#include <algorithm>

namespace flarerig {

std::optional<std::string> EventHub::Stream::next(std::chrono::milliseconds wait) {
  std::unique_lock lock(mutex_);
  ready_.wait_for(lock, wait, [&] { return closed_ || !queue_.empty(); });
  if (closed_ || queue_.empty()) return std::nullopt;
  std::string line = std::move(queue_.front());
  queue_.pop_front();
  return line;
}

bool EventHub::Stream::closed() const {
  std::lock_guard lock(mutex_);
  return closed_;
}

bool EventHub::Stream::ready() const {
  std::lock_guard lock(mutex_);
  return closed_ || !queue_.empty();
}

std::shared_ptr<EventHub::Stream> EventHub::open() {
  auto s = std::make_shared<Stream>();
  std::lock_guard lock(mutex_);
  if (closing_)
    s->closed_ = true;
  else
    streams_.push_back(s);
  return s;
}

void EventHub::release(const std::shared_ptr<Stream>& stream) {
  std::lock_guard lock(mutex_);
  streams_.erase(std::remove(streams_.begin(), streams_.end(), stream), streams_.end());
}

void EventHub::publish(const std::string& line) {
  std::lock_guard lock(mutex_);
  for (const auto& s : streams_) {
    {
      std::lock_guard sl(s->mutex_);
      if (s->closed_) continue;
      if (s->queue_.size() >= kMaxQueued)
        s->closed_ = true;  // too far behind: the page reconnects
      else
        s->queue_.push_back(line);
    }
    s->ready_.notify_all();
  }
}

void EventHub::close_all() {
  std::lock_guard lock(mutex_);
  closing_ = true;
  for (const auto& s : streams_) {
    {
      std::lock_guard sl(s->mutex_);
      s->closed_ = true;
    }
    s->ready_.notify_all();
  }
}

size_t EventHub::streams() const {
  std::lock_guard lock(mutex_);
  return streams_.size();
}

}  // namespace flarerig
