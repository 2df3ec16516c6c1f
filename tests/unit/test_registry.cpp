// Registry: spec parsing, lookup, and the error that lists known backends.
#include <gtest/gtest.h>

#include "drivers/registry.h"

namespace flarerig {
namespace {

TEST(Registry, ParsesSpecs) {
  auto s = parse_device_spec("gphoto2:usb:001,004");
  ASSERT_TRUE(s);
  EXPECT_EQ(s->backend, "gphoto2");
  EXPECT_EQ(s->argument, "usb:001,004");
  auto sim = parse_device_spec("sim");
  ASSERT_TRUE(sim);
  EXPECT_EQ(sim->argument, "");
  EXPECT_FALSE(parse_device_spec(""));
  EXPECT_FALSE(parse_device_spec(":x"));
}

TEST(Registry, UnknownBackendListsTheKnownOnes) {
  DeviceRegistry reg;
  std::string asked;
  reg.add_camera("sim", [&](const std::string& arg) -> Result<std::unique_ptr<Camera>> {
    asked = arg;
    return fail(ErrorCode::NotFound, "no world");
  });
  auto c = reg.make_camera("nikon:1");
  ASSERT_FALSE(c);
  EXPECT_NE(c.error().message.find("known: sim"), std::string::npos);
  auto s = reg.make_camera("sim:abc");
  ASSERT_FALSE(s);
  EXPECT_EQ(asked, "abc");
  EXPECT_EQ(reg.camera_backends(), std::vector<std::string>{"sim"});
}

}  // namespace
}  // namespace flarerig
