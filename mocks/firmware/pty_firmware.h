// A firmware simulator behind a pseudo-terminal: the driver under test opens pty_path() exactly as it
// would open /dev/ttyUSB0, and the simulator answers on the master side from its own thread.
// Fakes record what they were asked (`received()`), and faults can be injected into the replies.
#pragma once
#include <atomic>
#include <chrono>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace flarerig::sim {

struct LinkFaults {
  int drop_replies = 0;                   // the next N replies are never sent (no reply)
  int garbage_before = 0;                 // the next N replies are preceded by a burst of garbage bytes
  int split_replies = 0;                  // the next N replies arrive in two pieces, 30 ms apart
  std::chrono::microseconds per_byte{0};  // slow link: delay per byte written
};

class PtyFirmware {
 public:
  PtyFirmware();
  virtual ~PtyFirmware();
  PtyFirmware(const PtyFirmware&) = delete;
  PtyFirmware& operator=(const PtyFirmware&) = delete;

  // Opens the pty and starts the thread; false if no pty can be had.
  bool start();
  void stop();
  const std::string& pty_path() const { return path_; }

  void inject(const LinkFaults& f);
  std::vector<std::string> received() const;  // every line (and real-time byte, as "<0x..>") it was sent

 protected:
  // Called on the simulator thread for every complete line (without "\n") / real-time byte.
  virtual void on_line(const std::string& line) = 0;
  virtual void on_realtime(char) {}
  virtual bool is_realtime(char) const { return false; }
  // Called every ~5 ms on the simulator thread: advance motion, push unsolicited lines.
  virtual void on_tick(std::chrono::steady_clock::time_point) {}
  // Sends a reply line (with "\r\n"), subject to the injected faults. `reply` = false for pushed lines.
  void send(const std::string& line, bool reply = true);
  std::mutex& state_mutex() { return state_; }

 private:
  void run();
  void write_raw(const std::string& bytes);

  int master_ = -1, slave_keepalive_ = -1;
  std::string path_;
  std::thread thread_;
  std::atomic<bool> running_{false};
  mutable std::mutex faults_mutex_;
  LinkFaults faults_;
  std::vector<std::string> received_;
  std::mutex state_;
  std::string inbuf_;
};

}  // namespace flarerig::sim
