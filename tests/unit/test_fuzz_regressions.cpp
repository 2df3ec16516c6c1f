// Replays every input kept under tests/fuzz-regressions/TARGET/ through the fuzz harness of TARGET
// (fuzz/harnesses.h) in the normal build: what a fuzzer once found stays fixed without clang.
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include <gtest/gtest.h>

#include "daemon/api/request_line.h"
#include "fuzz/harnesses.h"
#include "mocks/ptpip/ptp_codec.h"

namespace flarerig {
namespace {

namespace fs = std::filesystem;

TEST(FuzzRegressions, EveryKeptInputPasses) {
  const fs::path dir = FLARERIG_FUZZ_REGRESSIONS;
  struct Target {
    const char* name;
    bool (*run)(const std::uint8_t*, std::size_t);
  };
  int replayed = 0;
  for (const Target& t :
       {Target{"csv", fuzz::csv}, Target{"plan", fuzz::plan}, Target{"utf8", fuzz::utf8},
        Target{"image_header", fuzz::image_header}, Target{"request_line", fuzz::request_line},
        Target{"grbl_reply", fuzz::grbl_reply}, Target{"psfp_reply", fuzz::psfp_reply}, Target{"ptpip", fuzz::ptpip}}) {
    ASSERT_TRUE(fs::is_directory(dir / t.name)) << dir / t.name;
    for (const auto& e : fs::directory_iterator(dir / t.name)) {
      std::ifstream in(e.path(), std::ios::binary);
      const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      bool ok = false;
      EXPECT_NO_THROW(ok = t.run(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size())) << e.path();
      EXPECT_TRUE(ok) << t.name << ": " << e.path();
      ++replayed;
    }
  }
  EXPECT_GE(replayed, 10) << "the kept inputs are there";
}

// What the request_line target found: a 64 KiB line nested 32,000 deep overflowed the stack when the
// request's id was copied; past kMaxRequestDepth it is an error reply now.
TEST(FuzzRegressions, ADeeplyNestedRequestIsRefusedWithAReply) {
  const std::string deep = "{\"method\":\"ping\",\"id\":" + std::string(32000, '[') + std::string(32000, ']') + "}";
  auto r = parse_request_line(deep);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().error.code, ErrorCode::BadInput);
  EXPECT_NE(r.error().error.message.find("nested deeper than"), std::string::npos) << r.error().error.message;
  const std::string ok = "{\"method\":\"ping\",\"id\":" + std::string(kMaxRequestDepth - 1, '[') +
                         std::string(kMaxRequestDepth - 1, ']') + "}";
  auto accepted = parse_request_line(ok);
  ASSERT_TRUE(accepted);
  EXPECT_EQ(accepted->method, "ping");
  EXPECT_EQ(reply_to(accepted->id, nlohmann::json{{"pong", true}})["id"], accepted->id);
}

TEST(FuzzRegressions, PtpIpFramingAndCommandRequestsRoundTrip) {
  ptpip::CommandRequest c{1, 0x100E, 7, {0, 0x3801}};
  const ptpip::Bytes payload = ptpip::encode_command_request(c);
  ptpip::Bytes stream = ptpip::packet(ptpip::kCommandRequest, payload);
  const size_t whole = stream.size();
  ptpip::Bytes partial(stream.begin(), stream.end() - 1);
  auto none = ptpip::take_packet(partial);
  ASSERT_TRUE(none);
  EXPECT_FALSE(*none);
  EXPECT_EQ(partial.size(), whole - 1);  // nothing taken while bytes are missing
  auto p = ptpip::take_packet(stream);
  ASSERT_TRUE(p && *p);
  EXPECT_TRUE(stream.empty());
  EXPECT_EQ((*p)->type, ptpip::kCommandRequest);
  auto back = ptpip::decode_command_request((*p)->payload);
  ASSERT_TRUE(back);
  EXPECT_EQ(back->op, 0x100E);
  EXPECT_EQ(back->tid, 7u);
  EXPECT_EQ(back->params, c.params);
  EXPECT_EQ(ptpip::encode_command_request(*back), payload);
  ptpip::Bytes bad = {4, 0, 0, 0, 6, 0, 0, 0};  // length 4: shorter than its own header
  EXPECT_FALSE(ptpip::take_packet(bad));
}

}  // namespace
}  // namespace flarerig
