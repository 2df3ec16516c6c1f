// #16.4: one user per serial port. Two plate commands on one port used to both fail with confusing
// errors; the second is now refused with "in use by PID N", on a real pty behind the firmware simulator.
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "drivers/plate/grbl_plate.h"
#include "drivers/serial/port_lock.h"
#include "drivers/serial_link.h"
#include "mocks/firmware/grbl_firmware.h"

namespace flarerig {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

class SerialLockTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("flarerig-lock-" + std::to_string(::getpid()) + "-" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    ::setenv("FLARERIG_LOCK_DIR", dir_.c_str(), 1);
    ASSERT_TRUE(fw_.start());
  }
  void TearDown() override {
    ::unsetenv("FLARERIG_LOCK_DIR");
    fs::remove_all(dir_);
  }
  fs::path dir_;
  sim::GrblFirmware fw_;
};

TEST_F(SerialLockTest, TheSecondPlateOnAPortIsRefusedWithTheHoldersPid) {
  GrblPlate::Options o;
  o.reply_timeout = 600ms;
  GrblPlate first(fw_.pty_path(), o);
  ASSERT_TRUE(first.open());
  const std::string lock_file = PortLock::lock_file_for(fw_.pty_path());
  ASSERT_TRUE(fs::exists(lock_file)) << lock_file;
  std::ifstream in(lock_file);
  long pid = 0;
  in >> pid;
  EXPECT_EQ(pid, ::getpid()) << "the lock file names its holder (UUCP style: the PID in ASCII)";

  GrblPlate second(fw_.pty_path(), o);
  auto refused = second.open();
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().code, ErrorCode::Claimed);
  EXPECT_NE(refused.error().message.find("in use by PID " + std::to_string(::getpid())), std::string::npos) << refused.error().message;
  EXPECT_TRUE(first.state() == "Alarm" || first.state() == "Idle") << "the holder still talks to its plate: " << first.state();

  first.close();
  EXPECT_FALSE(fs::exists(lock_file)) << "closing removes the lock file";
  EXPECT_TRUE(second.open()) << "free again once the first user closed it";
}

TEST_F(SerialLockTest, AStaleLockFileIsReplacedALiveOneRefuses) {
  const std::string lock_file = PortLock::lock_file_for(fw_.pty_path());
  // A holder that died without cleaning up: its PID is gone.
  const pid_t dead = ::fork();
  if (dead == 0) ::_exit(0);
  ::waitpid(dead, nullptr, 0);
  std::ofstream(lock_file) << "      " << dead << "\n";
  auto link = open_serial_link(fw_.pty_path(), 115200);
  ASSERT_TRUE(link) << link.error().message;
  (*link)->close();

  // A live process named in the lock file (a tool that uses lock files only, without flock) keeps the port.
  const pid_t alive = ::fork();
  if (alive == 0) {
    ::pause();
    ::_exit(0);
  }
  std::ofstream(lock_file) << "      " << alive << "\n";
  auto refused = open_serial_link(fw_.pty_path(), 115200);
  ::kill(alive, SIGKILL);
  ::waitpid(alive, nullptr, 0);
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().code, ErrorCode::Claimed);
  EXPECT_NE(refused.error().message.find("in use by PID " + std::to_string(alive)), std::string::npos) << refused.error().message;
  EXPECT_TRUE(open_serial_link(fw_.pty_path(), 115200)) << "its holder is gone: the lock is stale now";
}

}  // namespace
}  // namespace flarerig
