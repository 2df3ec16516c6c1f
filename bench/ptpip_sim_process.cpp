#include "bench/ptpip_sim_process.h"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <thread>

namespace flarerig::bench {

PtpIpSimProcess::~PtpIpSimProcess() {
  if (pid > 0) {
    kill(pid, SIGTERM);
    waitpid(pid, nullptr, 0);
  }
}

bool start_ptpip_sim(PtpIpSimProcess& sim, const std::string& size, const std::string& format,
                     const std::filesystem::path& dir, const std::vector<std::string>& extra) {
  namespace fs = std::filesystem;
  const fs::path exe = fs::read_symlink("/proc/self/exe").parent_path() / "flarerig-ptpip-camera";
  const fs::path out = dir / "sim.out";
  std::vector<std::string> args = {exe.string(), "--port", "0", "--size", size, "--format", format, "--fixed-frame"};
  args.insert(args.end(), extra.begin(), extra.end());
  std::fflush(stdout);  // or the child flushes our buffered lines a second time
  sim.pid = fork();
  if (sim.pid == 0) {
    std::freopen(out.c_str(), "w", stdout);
    std::freopen("/dev/null", "w", stderr);
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(exe.c_str(), argv.data());
    _exit(127);
  }
  for (int i = 0; i < 1200; ++i) {  // a 24 MP frame takes a while to render
    std::ifstream f(out);
    std::string line;
    if (std::getline(f, line) && line.rfind("listening on ", 0) == 0) {
      sim.port = line.substr(13);
      return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

}  // namespace flarerig::bench
