// #16.4: one user per serial port. Two plate commands on one port used to both fail with confusing
// errors; the second is now refused with "in use by PID N", on a real pty behind the firmware simulator.
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <thread>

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
    dir_ = fs::temp_directory_path() / ("flarerig-lock-" + std::to_string(::getpid()) + "-" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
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
  EXPECT_NE(refused.error().message.find("in use by PID " + std::to_string(::getpid())), std::string::npos)
      << refused.error().message;
  EXPECT_TRUE(first.state() == "Alarm" || first.state() == "Idle")
      << "the holder still talks to its plate: " << first.state();

  first.close();
  EXPECT_FALSE(fs::exists(lock_file)) << "closing removes the lock file";
  EXPECT_TRUE(second.open()) << "free again once the first user closed it";
}

TEST_F(SerialLockTest, TheLockFileIsInformationTheFlockDecides) {
  const std::string lock_file = PortLock::lock_file_for(fw_.pty_path());
  // A holder that died without cleaning up: its PID is gone.
  const pid_t dead = ::fork();
  if (dead == 0) ::_exit(0);
  ::waitpid(dead, nullptr, 0);
  std::ofstream(lock_file) << "      " << dead << "\n";
  auto link = open_serial_link(fw_.pty_path(), 115200);
  ASSERT_TRUE(link) << link.error().message;
  (*link)->close();

  // #30.5: a daemon SIGKILLed and not yet reaped is a zombie; kill(pid, 0) still succeeds on it. Its flock
  // went with it, so the restart must get the port (it was refused with "in use by PID N (flarerigd)").
  const pid_t zombie = ::fork();
  if (zombie == 0) ::_exit(0);
  for (int i = 0; i < 200; ++i) {  // until it is a zombie
    std::ifstream stat("/proc/" + std::to_string(zombie) + "/stat");
    std::string pid, comm, state;
    stat >> pid >> comm >> state;
    if (state == "Z") break;
    std::this_thread::sleep_for(5ms);
  }
  std::ofstream(lock_file) << "      " << zombie << "\n";
  auto restarted = open_serial_link(fw_.pty_path(), 115200);
  ::waitpid(zombie, nullptr, 0);
  ASSERT_TRUE(restarted) << restarted.error().message;
  long named = 0;
  std::ifstream(lock_file) >> named;
  EXPECT_EQ(named, ::getpid()) << "the lock file names the new holder";
  (*restarted)->close();

  // A live process that does not hold the port's flock does not keep it either.
  const pid_t alive = ::fork();
  if (alive == 0) {
    ::pause();
    ::_exit(0);
  }
  std::ofstream(lock_file) << "      " << alive << "\n";
  auto taken = open_serial_link(fw_.pty_path(), 115200);
  ::kill(alive, SIGKILL);
  ::waitpid(alive, nullptr, 0);
  ASSERT_TRUE(taken) << taken.error().message;
  (*taken)->close();
}

}  // namespace
}  // namespace flarerig
