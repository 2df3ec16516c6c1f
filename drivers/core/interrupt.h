// A flag another thread raises to cut a device wait short (abort, pause --now): drivers poll it in
// their wait loops, stop the device themselves and return ErrorCode::Interrupted.
#pragma once
#include <atomic>

namespace flarerig {

class Interrupt {
 public:
  void raise() { raised_.store(true); }
  void clear() { raised_.store(false); }
  bool raised() const { return raised_.load(); }

 private:
  std::atomic<bool> raised_{false};
};

// What device interfaces inherit: the interrupt they watch (none by default).
class Interruptible {
 public:
  virtual ~Interruptible() = default;
  virtual void watch(const Interrupt* interrupt) { interrupt_ = interrupt; }

 protected:
  bool interrupted() const { return interrupt_ && interrupt_->raised(); }

 private:
  const Interrupt* interrupt_ = nullptr;
};

}  // namespace flarerig
