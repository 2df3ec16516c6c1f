// #16.12: a camera's strings are whatever bytes its firmware sends; the drivers hand on valid UTF-8 only,
// so the JSON writers (status, --json, the catalogue's JSON columns) never throw on them.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "drivers/core/utf8.h"

namespace flarerig {
namespace {

TEST(Utf8, DeviceStringsBecomeValidUtf8) {
  EXPECT_EQ(sanitize_utf8("Nikon D850"), "Nikon D850");
  EXPECT_EQ(sanitize_utf8("caf\xc3\xa9 \xe2\x9c\x93"), "caf\xc3\xa9 \xe2\x9c\x93") << "valid UTF-8 is kept as it is";
  for (const std::string& bad :
       {std::string("EOS\xff"
                    "5D"),
        std::string("\xc3"), std::string("\xe2\x9c"), std::string("\xc0\xaf"), std::string("\xed\xa0\x80"),
        std::string("ser\0ial", 7), std::string("\xf8\x88\x80\x80\x80")}) {
    if (bad.find('\0') == std::string::npos) {
      EXPECT_THROW((void)nlohmann::json(bad).dump(), nlohmann::json::type_error) << "the writer this guards against";
    }
    const std::string clean = sanitize_utf8(bad);
    EXPECT_TRUE(is_valid_utf8(clean));
    EXPECT_EQ(clean.find('\0'), std::string::npos);
    EXPECT_NO_THROW((void)nlohmann::json(clean).dump());
  }
  EXPECT_EQ(sanitize_utf8("EOS\xff"
                          "5D"),
            "EOS\xef\xbf\xbd"
            "5D")
      << "one U+FFFD for the bad byte, the rest kept";
  EXPECT_EQ(sanitize_utf8(std::string("ser\0ial", 7)), "serial");
}

}  // namespace
}  // namespace flarerig
