#include "mocks/firmware/pty_firmware.h"

#include <cerrno>
#include <cstdio>

#include <fcntl.h>
#include <poll.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

namespace flarerig::sim {

PtyFirmware::PtyFirmware() = default;
PtyFirmware::~PtyFirmware() { stop(); }

bool PtyFirmware::start() {
  char name[256];
  termios raw{};
  cfmakeraw(&raw);
  if (::openpty(&master_, &slave_keepalive_, name, &raw, nullptr) != 0) return false;
  path_ = name;
  running_ = true;
  thread_ = std::thread([this] { run(); });
  return true;
}

void PtyFirmware::stop() {
  if (running_.exchange(false) && thread_.joinable()) thread_.join();
  if (master_ >= 0) ::close(master_);
  if (slave_keepalive_ >= 0) ::close(slave_keepalive_);
  master_ = slave_keepalive_ = -1;
}

void PtyFirmware::inject(const LinkFaults& f) {
  std::lock_guard lock(faults_mutex_);
  faults_ = f;
}

std::vector<std::string> PtyFirmware::received() const {
  std::lock_guard lock(faults_mutex_);
  return received_;
}

void PtyFirmware::write_raw(const std::string& bytes) {
  std::chrono::microseconds per_byte;
  {
    std::lock_guard lock(faults_mutex_);
    per_byte = faults_.per_byte;
  }
  if (per_byte.count() > 0) {
    for (char c : bytes) {
      (void)!::write(master_, &c, 1);
      std::this_thread::sleep_for(per_byte);
    }
    return;
  }
  (void)!::write(master_, bytes.data(), bytes.size());
}

void PtyFirmware::send(const std::string& line, bool reply) {
  bool drop = false, garbage = false, split = false;
  if (reply) {
    std::lock_guard lock(faults_mutex_);
    if (faults_.drop_replies > 0) {
      --faults_.drop_replies;
      drop = true;
    }
    if (faults_.garbage_before > 0) {
      --faults_.garbage_before;
      garbage = true;
    }
    if (faults_.split_replies > 0) {
      --faults_.split_replies;
      split = true;
    }
  }
  if (drop) return;
  if (garbage) write_raw(std::string("\x7f\xfe#%\x01garbage\xff", 13) + "\r\n");
  const std::string out = line + "\r\n";
  if (split && out.size() > 2) {
    write_raw(out.substr(0, out.size() / 2));
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    write_raw(out.substr(out.size() / 2));
  } else {
    write_raw(out);
  }
}

void PtyFirmware::run() {
  while (running_) {
    pollfd p{master_, POLLIN, 0};
    const int r = ::poll(&p, 1, 5);
    if (r > 0 && (p.revents & POLLIN)) {
      char buf[512];
      const ssize_t n = ::read(master_, buf, sizeof buf);
      for (ssize_t i = 0; i < n; ++i) {
        const char c = buf[i];
        if (is_realtime(c)) {
          {
            std::lock_guard lock(faults_mutex_);
            char tag[16];
            std::snprintf(tag, sizeof tag, "<0x%02x>", static_cast<unsigned char>(c));
            received_.emplace_back(tag);
          }
          std::lock_guard lock(state_);
          on_realtime(c);
          continue;
        }
        if (c == '\n') {
          std::string line = inbuf_;
          inbuf_.clear();
          if (!line.empty() && line.back() == '\r') line.pop_back();
          {
            std::lock_guard lock(faults_mutex_);
            received_.push_back(line);
          }
          std::lock_guard lock(state_);
          on_line(line);
        } else {
          inbuf_ += c;
        }
      }
    }
    std::lock_guard lock(state_);
    on_tick(std::chrono::steady_clock::now());
  }
}

}  // namespace flarerig::sim
