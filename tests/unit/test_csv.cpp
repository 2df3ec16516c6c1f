// The one CSV reader every flarerig input goes through: what Python's csv module, spreadsheets and
// editors write (CRLF, BOM, quoted fields, blank trailing lines), and bad input named by its line.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "drivers/core/csv.h"

namespace flarerig {
namespace {

using Fields = std::vector<std::string>;

std::vector<Fields> fields_of(const std::vector<CsvRecord>& records) {
  std::vector<Fields> out;
  for (const auto& r : records) out.push_back(r.fields);
  return out;
}

TEST(Csv, CrlfLineEndingsAsPythonWritesThem) {
  auto r = parse_csv("file,exposure_s,x_px,y_px\r\na.png,0.001,10.5,20\r\n", "p.csv");
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(fields_of(*r),
            (std::vector<Fields>{{"file", "exposure_s", "x_px", "y_px"}, {"a.png", "0.001", "10.5", "20"}}));
  EXPECT_EQ((*r)[1].line, 2);
}

TEST(Csv, Utf8ByteOrderMarkIsNotPartOfTheFirstField) {
  auto r = parse_csv(
      "\xEF\xBB\xBF"
      "x_mm,y_mm\n1,2\n",
      "p.csv");
  ASSERT_TRUE(r);
  EXPECT_EQ((*r)[0].fields[0], "x_mm");
}

TEST(Csv, QuotedFieldsWithEscapedQuotesCommasAndLineBreaks) {
  auto r = parse_csv("file,note\n\"a,b.png\",\"say \"\"hi\"\"\"\n\"two\r\nlines\",x\nlast,\"\"\n", "p.csv");
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(fields_of(*r),
            (std::vector<Fields>{{"file", "note"}, {"a,b.png", "say \"hi\""}, {"two\r\nlines", "x"}, {"last", ""}}));
  EXPECT_EQ((*r)[3].line, 5) << "a line break inside quotes still counts as a line";
}

TEST(Csv, BlankLinesAndCommentsAreSkippedTrailingOnesToo) {
  auto r = parse_csv("# plate points\n1,2\n\n3,4\r\n\r\n\n", "p.csv");
  ASSERT_TRUE(r);
  EXPECT_EQ(fields_of(*r), (std::vector<Fields>{{"1", "2"}, {"3", "4"}}));
  EXPECT_EQ((*r)[1].line, 4);
  auto last_without_newline = parse_csv("1,2\n3,4", "p.csv");
  ASSERT_TRUE(last_without_newline);
  EXPECT_EQ(last_without_newline->size(), 2u);
}

TEST(Csv, BadInputNamesTheLine) {
  auto open = parse_csv("a,b\n1,2\n\"never closed,3\n4,5\n", "p.csv");
  ASSERT_FALSE(open);
  EXPECT_EQ(open.error().code, ErrorCode::BadInput);
  EXPECT_NE(open.error().message.find("p.csv line 3"), std::string::npos) << open.error().message;
  auto after_quote = parse_csv("a,b\n\"x\"y,2\n", "p.csv");
  ASSERT_FALSE(after_quote);
  EXPECT_NE(after_quote.error().message.find("line 2"), std::string::npos) << after_quote.error().message;
  auto stray = parse_csv("a,b\n1,2\nx\"y,2\n", "p.csv");
  ASSERT_FALSE(stray);
  EXPECT_NE(stray.error().message.find("line 3"), std::string::npos) << stray.error().message;
  auto rows = parse_csv("x_mm,y_mm\n1,2\n3,abc\n", "p.csv");
  ASSERT_TRUE(rows);
  auto n = csv_number((*rows)[2], 1, "p.csv", "y_mm");
  ASSERT_FALSE(n);
  EXPECT_NE(n.error().message.find("p.csv line 3: y_mm must be a number, got 'abc'"), std::string::npos)
      << n.error().message;
  EXPECT_DOUBLE_EQ(*csv_number((*rows)[1], 0, "p.csv", "x_mm"), 1.0);
  EXPECT_FALSE(csv_number((*rows)[1], 5, "p.csv", "z"));
}

TEST(Csv, ReadsAFileAndReportsAMissingOne) {
  const auto path = std::filesystem::temp_directory_path() / ("flarerig-csv-" + std::to_string(::getpid()) + ".csv");
  std::ofstream(path, std::ios::binary) << "\xEF\xBB\xBF"
                                           "file,exposure_s\r\n\"a.png\",1\r\n\r\n";
  auto r = read_csv_file(path);
  ASSERT_TRUE(r);
  EXPECT_EQ(fields_of(*r), (std::vector<Fields>{{"file", "exposure_s"}, {"a.png", "1"}}));
  std::filesystem::remove(path);
  auto missing = read_csv_file(path);
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, ErrorCode::NotFound);
}

}  // namespace
}  // namespace flarerig
