// Replays every input kept under tests/fuzz-regressions/TARGET/ through the fuzz harness of TARGET
// (fuzz/harnesses.h) in the normal build: what a fuzzer once found stays fixed without clang.
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include <gtest/gtest.h>

#include "fuzz/harnesses.h"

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
  for (const Target& t : {Target{"csv", fuzz::csv}, Target{"plan", fuzz::plan}, Target{"utf8", fuzz::utf8}, Target{"image_header", fuzz::image_header}}) {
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

}  // namespace
}  // namespace flarerig
