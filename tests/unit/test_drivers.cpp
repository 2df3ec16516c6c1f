// Driver seams without hardware: gphoto2 error translation and value parsing, the pty serial link
// against a real pseudo-terminal, the libserialport refusal of ptys, USB id parsing.
#include <pty.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <thread>

#include <gtest/gtest.h>
#include <libserialport.h>

#include "drivers/gphoto2/gphoto2_camera.h"
#include "drivers/gphoto2/gphoto2_errors.h"
#include "drivers/gphoto2/gphoto2_values.h"
#include "drivers/serial/libserialport_link.h"
#include "drivers/serial_link.h"
#include "drivers/usb/usb_devices.h"

namespace flarerig {
namespace {

using namespace std::chrono_literals;

TEST(GPhoto2Errors, KnownTrapsGetTheirOwnCodeAndHint) {
  Error claimed = translate_gphoto2_error(-53, "open camera");
  EXPECT_EQ(claimed.code, ErrorCode::Claimed);
  EXPECT_NE(claimed.message.find("gvfs"), std::string::npos);
  Error busy = translate_gphoto2_error(-110, "capture");
  EXPECT_EQ(busy.code, ErrorCode::Busy);
  EXPECT_TRUE(busy.retryable);
  EXPECT_EQ(translate_gphoto2_error(-105, "open").code, ErrorCode::NotFound);
  EXPECT_EQ(translate_gphoto2_error(-10, "capture").code, ErrorCode::Timeout);
  EXPECT_NE(translate_gphoto2_error(-7, "x").message.find("gphoto2 -7"), std::string::npos);
}

TEST(GPhoto2Values, ShutterApertureAndChoices) {
  EXPECT_NEAR(*parse_shutter_text("1/60"), 1.0 / 60, 1e-12);
  EXPECT_NEAR(*parse_shutter_text("2.5"), 2.5, 1e-12);
  EXPECT_NEAR(*parse_shutter_text("30\""), 30.0, 1e-12);
  EXPECT_FALSE(parse_shutter_text("bulb"));
  EXPECT_NEAR(*parse_aperture_text("f/8"), 8.0, 1e-12);
  EXPECT_NEAR(*parse_aperture_text("F5.6"), 5.6, 1e-12);
  EXPECT_NEAR(*parse_aperture_text("11"), 11.0, 1e-12);
  EXPECT_FALSE(parse_number_text("Auto"));
  const std::vector<std::string> shutters{"bulb", "30", "1/50", "1/60", "1/80"};
  EXPECT_EQ(choose_value(shutters, 1.0 / 60, parse_shutter_text), "1/60");
  EXPECT_FALSE(choose_value(shutters, 1.0 / 70, parse_shutter_text)) << "no silent rounding to a neighbour";
}

TEST(GPhoto2Camera, NoCameraIsNotFoundNotACrash) {
  auto cams = detect_gphoto2_cameras();
  ASSERT_TRUE(cams) << cams.error().message;
  if (!cams->empty()) GTEST_SKIP() << "a real camera is attached";
  GPhoto2Camera cam("");
  auto s = cam.open();
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().code, ErrorCode::NotFound);
  EXPECT_FALSE(cam.settings());
  cam.close();
  cam.close();  // idempotent
}

struct Pty {
  int master = -1, slave = -1;
  std::string path;
  Pty() {
    char name[256];
    if (::openpty(&master, &slave, name, nullptr, nullptr) == 0) path = name;
  }
  ~Pty() {
    if (master >= 0) ::close(master);
    if (slave >= 0) ::close(slave);
  }
};

TEST(SerialLink, PtyIsRecognisedAndLibserialportRefusesIt) {
  Pty pty;
  ASSERT_FALSE(pty.path.empty());
  EXPECT_TRUE(is_pseudo_terminal(pty.path));
  EXPECT_FALSE(is_pseudo_terminal("/dev/null"));
  // The trap this seam exists for: libserialport does not accept a pseudo-terminal.
  sp_port* port = nullptr;
  const sp_return r = sp_get_port_by_name(pty.path.c_str(), &port);
  bool refused = r != SP_OK;
  if (!refused) {
    refused = sp_open(port, SP_MODE_READ_WRITE) != SP_OK;
    sp_close(port);
  }
  if (port) sp_free_port(port);
  EXPECT_TRUE(refused);
}

TEST(SerialLink, LinesBothWaysOverAPty) {
  Pty pty;
  ASSERT_FALSE(pty.path.empty());
  auto link = open_serial_link(pty.path, 115200);
  ASSERT_TRUE(link) << link.error().message;
  ASSERT_TRUE((*link)->write("ID?\n"));
  char buf[16] = {};
  ASSERT_EQ(::read(pty.master, buf, 4), 4);
  EXPECT_EQ(std::string(buf, 4), "ID?\n");
  // Firmware replies in pieces, with CRLF, and two lines in one write.
  ASSERT_EQ(::write(pty.master, "PSFP 1 ", 7), 7);
  std::thread later([&] {
    std::this_thread::sleep_for(20ms);
    (void)!::write(pty.master, "sim S1\r\nEVT x\n", 14);
  });
  auto line = (*link)->read_line(1000ms);
  later.join();
  ASSERT_TRUE(line) << line.error().message;
  EXPECT_EQ(*line, "PSFP 1 sim S1");
  EXPECT_EQ(*(*link)->read_line(100ms), "EVT x");
  auto none = (*link)->read_line(50ms);
  ASSERT_FALSE(none);
  EXPECT_EQ(none.error().code, ErrorCode::Timeout);
  EXPECT_TRUE(none.error().retryable);
}

TEST(SerialLink, MissingPortIsNotFound) {
  auto link = open_serial_link("/dev/does-not-exist-flarerig", 115200);
  ASSERT_FALSE(link);
  EXPECT_EQ(link.error().code, ErrorCode::NotFound);
}

TEST(Usb, VidPidParsingAndEnumeration) {
  auto ok = parse_vid_pid("16c0:05DC");
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->first, 0x16c0);
  EXPECT_EQ(ok->second, 0x05dc);
  EXPECT_FALSE(parse_vid_pid("16c0"));
  EXPECT_FALSE(parse_vid_pid("16c0:05dc:1"));
  EXPECT_FALSE(parse_vid_pid("123456:1"));
  auto list = list_usb_devices();
  // A container may have no USB bus at all; enumeration must then be an error value or empty, never a crash.
  if (list) {
    for (const auto& d : *list) EXPECT_GT(d.bus, 0) << "bus numbers start at 1";
  }
}

}  // namespace
}  // namespace flarerig

namespace flarerig {
namespace {

// libgphoto2's "Directory Browse" camera (port disk:PATH) runs opening, folder listing and download
// through the real library without hardware; it has no config and no capture, which is also tested.
TEST(GPhoto2Camera, DirectoryBrowseThroughTheRealLibrary) {
  const auto dir = std::filesystem::temp_directory_path() / ("flarerig-gp2-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir / "DCIM/100FLARE");
  { std::ofstream(dir / "DCIM/100FLARE/IMG_0001.JPG", std::ios::binary) << std::string(4096, 'j'); }
  { std::ofstream(dir / "DCIM/100FLARE/IMG_0001.NEF", std::ios::binary) << std::string(8192, 'r'); }
  GPhoto2Camera cam("disk:" + dir.string());
  auto opened = cam.open();
  ASSERT_TRUE(opened) << opened.error().message;
  EXPECT_EQ(cam.model(), "Directory Browse");
  auto files = cam.list_files();
  ASSERT_TRUE(files) << files.error().message;
  EXPECT_EQ(files->size(), 2u);
  EXPECT_NE(std::find(files->begin(), files->end(), "/DCIM/100FLARE/IMG_0001.NEF"), files->end());
  const auto local = dir / "copy.nef";
  ASSERT_TRUE(cam.download("/DCIM/100FLARE/IMG_0001.NEF", local));
  EXPECT_EQ(std::filesystem::file_size(local), 8192u);
  auto missing = cam.download("/DCIM/100FLARE/NOPE.NEF", dir / "x");
  ASSERT_FALSE(missing);
  EXPECT_TRUE(missing.error().code == ErrorCode::NotFound || missing.error().code == ErrorCode::Io)
      << missing.error().describe();
  auto shot = cam.capture(dir / ".shot.part");
  ASSERT_FALSE(shot);
  EXPECT_EQ(shot.error().code, ErrorCode::Unsupported) << shot.error().message;
  EXPECT_NE(shot.error().message.find("gphoto2 -6"), std::string::npos) << "the library's own code is kept";
  auto settings = cam.settings();
  ASSERT_FALSE(settings) << "no exposure settings must not read as defaults";
  EXPECT_EQ(settings.error().code, ErrorCode::Unsupported);
  cam.close();
  std::filesystem::remove_all(dir);
}

TEST(GPhoto2Camera, UnknownSerialIsNotFound) {
  GPhoto2Camera cam("serial=NO-SUCH-BODY");
  auto s = cam.open();
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().code, ErrorCode::NotFound);
  EXPECT_NE(s.error().message.find("NO-SUCH-BODY"), std::string::npos);
}

}  // namespace
}  // namespace flarerig

#include <deque>

#include "drivers/gphoto2/capture_sequence.h"

namespace flarerig {
namespace {

// A camera body as the capture sequence sees it: scripted trigger results and events; it records
// what it was asked (downloads, deletes, reconnects).
struct ScriptedBody : CaptureIo {
  std::deque<int> trigger_results;  // gphoto2 results of successive triggers
  std::string first = "/store_00010001/DCIM/100D7500/DSC_0001.JPG";
  std::deque<std::pair<Event, std::string>> events;
  int download_result = 0;
  int reconnect_failures = 0;
  std::vector<std::string> downloaded, removed;
  int reconnects = 0, drained = 0;

  int trigger(std::string& path) override {
    const int r = trigger_results.empty() ? 0 : trigger_results.front();
    if (!trigger_results.empty()) trigger_results.pop_front();
    if (r >= 0) path = first;
    return r;
  }
  int next_event(int, Event& e, std::string& path) override {
    ++drained;
    if (events.empty()) {
      e = Event::Timeout;
      return 0;
    }
    std::tie(e, path) = events.front();
    events.pop_front();
    return 0;
  }
  int download(const std::string& path, const std::filesystem::path&) override {
    downloaded.push_back(path);
    return download_result;
  }
  int remove(const std::string& path) override {
    removed.push_back(path);
    return 0;
  }
  Status reconnect() override {
    ++reconnects;
    if (reconnect_failures-- > 0) return fail(ErrorCode::NotFound, "no connected camera has serial number 3001234");
    return {};
  }
};

CaptureSequenceOptions quick() {
  CaptureSequenceOptions o;
  o.backoff_ms = 1;
  return o;
}

TEST(CaptureSequence, BusyIsDrainedAndRetriedWithBackoff) {
  ScriptedBody body;
  body.trigger_results = {-110, -110, 0};
  body.events = {{CaptureIo::Event::Other, ""}};
  auto r = run_capture_sequence(body, quick(), "/tmp/x");
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->busy_retries, 2);
  EXPECT_GE(body.drained, 2) << "events are drained before every retry";
  EXPECT_EQ(body.downloaded.size(), 1u);
}

TEST(CaptureSequence, BusyForeverIsBusyWithItsRetries) {
  ScriptedBody body;
  body.trigger_results = {-110, -110, -110, -110, -110};
  auto r = run_capture_sequence(body, quick(), "/tmp/x");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::Busy);
  EXPECT_TRUE(r.error().retryable);
  EXPECT_NE(r.error().message.find("3 busy retries"), std::string::npos);
}

TEST(CaptureSequence, RawPlusJpegDownloadsTheRawAndKnowsBoth) {
  ScriptedBody body;
  body.events = {{CaptureIo::Event::FileAdded, "/store_00010001/DCIM/100D7500/DSC_0001.NEF"},
                 {CaptureIo::Event::CaptureComplete, ""}};
  auto r = run_capture_sequence(body, quick(), "/tmp/x");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->primary, "/store_00010001/DCIM/100D7500/DSC_0001.NEF");
  EXPECT_EQ(r->files.size(), 2u);
  EXPECT_EQ(body.downloaded, std::vector<std::string>{r->primary});
  EXPECT_TRUE(body.removed.empty()) << "nothing is deleted from the card unless asked";
  CaptureSequenceOptions del = quick();
  del.delete_from_card = true;
  ScriptedBody again;
  again.events = body.events = {{CaptureIo::Event::FileAdded, "/store_00010001/DCIM/100D7500/DSC_0002.NEF"}};
  ASSERT_TRUE(run_capture_sequence(again, del, "/tmp/x"));
  EXPECT_EQ(again.removed.size(), 2u);
}

TEST(CaptureSequence, LostLinkReconnectsOnceThenFails) {
  for (int code : {-52, -7, -10}) {
    ScriptedBody body;
    body.trigger_results = {code, 0};
    auto r = run_capture_sequence(body, quick(), "/tmp/x");
    ASSERT_TRUE(r) << code;
    EXPECT_TRUE(r->reconnected);
    EXPECT_EQ(body.reconnects, 1);
  }
  ScriptedBody twice;
  twice.trigger_results = {-7, -7};
  auto r = run_capture_sequence(twice, quick(), "/tmp/x");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::Disconnected);
  EXPECT_EQ(twice.reconnects, 1) << "one reconnect, then the session suspends";
  ScriptedBody gone;
  gone.trigger_results = {-52};
  gone.reconnect_failures = 1;
  auto g = run_capture_sequence(gone, quick(), "/tmp/x");
  ASSERT_FALSE(g);
  EXPECT_EQ(g.error().code, ErrorCode::NotFound);
}

TEST(CaptureSequence, ClaimedAndDownloadFailuresKeepGphotoText) {
  ScriptedBody claimed;
  claimed.trigger_results = {-53};
  auto c = run_capture_sequence(claimed, quick(), "/tmp/x");
  ASSERT_FALSE(c);
  EXPECT_EQ(c.error().code, ErrorCode::Claimed);
  EXPECT_NE(c.error().message.find("gvfs"), std::string::npos);
  ScriptedBody dl;
  dl.download_result = -108;
  auto d = run_capture_sequence(dl, quick(), "/tmp/x");
  ASSERT_FALSE(d);
  EXPECT_EQ(d.error().code, ErrorCode::NotFound);
  EXPECT_NE(d.error().message.find("gphoto2 -108"), std::string::npos);
}

}  // namespace
}  // namespace flarerig
