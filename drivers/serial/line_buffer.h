// Splits a byte stream into lines; shared by both link kinds.
#pragma once
#include <optional>
#include <string>

namespace flarerig {

class LineBuffer {
 public:
  static constexpr size_t kMaxLine = 4096;
  void append(const char* data, size_t n) {
    buf_.append(data, n);
    // A line this long is noise (wrong baud rate, a babbling board): drop it rather than grow forever.
    if (buf_.size() > kMaxLine && buf_.find('\n') == std::string::npos) buf_.clear();
  }
  std::optional<std::string> take_line() {
    const auto nl = buf_.find('\n');
    if (nl == std::string::npos) return std::nullopt;
    std::string line = buf_.substr(0, nl);
    buf_.erase(0, nl + 1);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    return line;
  }
  void clear() { buf_.clear(); }

 private:
  std::string buf_;
};

}  // namespace flarerig
