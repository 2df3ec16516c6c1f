// rejection_cause(): summaries count rejections by cause, not by their decimals (#31 item 10).
#include <gtest/gtest.h>

#include "daemon/catalog/rejection_cause.h"

namespace flarerig {
namespace {

TEST(RejectionCause, TheSameCauseWithOtherNumbersIsOneCause) {
  EXPECT_EQ(rejection_cause("camera moved 2.913 +- 0.012 px (limit 0.25)"), "camera moved");
  EXPECT_EQ(rejection_cause("camera moved 2.914 +- 0.016 px (limit 0.25)"), "camera moved");
  EXPECT_EQ(
      rejection_cause("camera moved 2.905 +- 0.016 px (limit 0.25); camera rotated 0.0474 +- 0.0019 deg (limit 0.01)"),
      "camera moved; camera rotated");
}

TEST(RejectionCause, WordsAfterANumberStayAndAnEmptyReasonIsNamed) {
  EXPECT_EQ(
      rejection_cause("taken while shot 5 was checked; that shot was rejected, so this one is shot again after it"),
      "taken while shot was checked; that shot was rejected, so this one is shot again after it");
  EXPECT_EQ(rejection_cause("no measurement: the flare frame is clipped over 62 % of its area"),
            "no measurement: the flare frame is clipped over of its area");
  EXPECT_EQ(rejection_cause(""), "(no reason recorded)");
  EXPECT_EQ(rejection_cause("(42)"), "(no reason recorded)");
}

}  // namespace
}  // namespace flarerig
