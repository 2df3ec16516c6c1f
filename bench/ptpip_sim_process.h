// The PTP/IP camera simulator as a child process for the benches: started beside the bench binary,
// its port read from what it prints, stopped with the object.
#pragma once
#include <sys/types.h>

#include <filesystem>
#include <string>
#include <vector>

namespace flarerig::bench {

struct PtpIpSimProcess {
  pid_t pid = -1;
  std::string port;  // "ptpip:127.0.0.1:P:P"-style port string for libgphoto2, as the simulator prints it
  PtpIpSimProcess() = default;
  PtpIpSimProcess(const PtpIpSimProcess&) = delete;
  ~PtpIpSimProcess();
};

// --size SIZE --format FORMAT --fixed-frame, plus `extra` arguments; false when it did not come up.
bool start_ptpip_sim(PtpIpSimProcess& sim, const std::string& size, const std::string& format,
                     const std::filesystem::path& dir, const std::vector<std::string>& extra = {});

}  // namespace flarerig::bench
