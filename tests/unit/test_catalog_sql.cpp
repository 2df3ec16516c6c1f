// #16.9: `catalog sql` can only read. The authorizer and the read-only check refuse VACUUM INTO, ATTACH,
// PRAGMA and transactions before anything runs; a second statement is refused, not ignored; size and time
// caps cover the output; BLOBs come out as hex.
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <thread>

#include <gtest/gtest.h>

#include "daemon/catalog/catalog.h"
#include "daemon/catalog/queries.h"

namespace flarerig {
namespace {

namespace fs = std::filesystem;

class CatalogSqlTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("flarerig-sql-" + std::to_string(::getpid()) + "-" +
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    fs::create_directories(root_);
    ASSERT_TRUE(Catalog::open(root_));  // the schema
  }
  void TearDown() override { fs::remove_all(root_); }
  Catalog ro() { return *Catalog::open_read_only(root_); }
  fs::path root_;
};

TEST_F(CatalogSqlTest, OnlyReadingIsAllowed) {
  auto c = ro();
  const fs::path copy = root_ / "copy.sqlite";
  struct Case {
    std::string sql, says;
  };
  for (const Case& k :
       {Case{"VACUUM INTO '" + copy.string() + "'", "it writes"}, Case{"VACUUM", "it writes"},
        Case{"ATTACH '" + (root_ / "other.db").string() + "' AS o", "ATTACH '"},
        Case{"PRAGMA journal_mode", "PRAGMA journal_mode is refused"},
        Case{"PRAGMA writable_schema = 1", "PRAGMA writable_schema"}, Case{"BEGIN", "a transaction statement"},
        Case{"DELETE FROM capture", "changes the database"}, Case{"CREATE TEMP TABLE t(x)", "changes the database"}}) {
    auto r = run_sql(c, k.sql, std::chrono::milliseconds(1000));
    ASSERT_FALSE(r) << k.sql;
    EXPECT_EQ(r.error().code, ErrorCode::BadInput) << k.sql;
    EXPECT_NE(r.error().message.find(k.says), std::string::npos) << k.sql << ": " << r.error().message;
    EXPECT_NE(r.error().message.find("read-only"), std::string::npos) << r.error().message;
  }
  EXPECT_FALSE(fs::exists(copy)) << "VACUUM INTO created a file";
  EXPECT_FALSE(fs::exists(root_ / "other.db"));
  auto ok = run_sql(c,
                    "WITH RECURSIVE r(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM r WHERE x < 3) SELECT sum(x) AS s, "
                    "upper('a') AS u FROM r",
                    std::chrono::milliseconds(1000));
  ASSERT_TRUE(ok) << ok.error().message;
  EXPECT_EQ(std::get<std::int64_t>(ok->rows[0][0]), 6);
  EXPECT_TRUE(run_sql(c, "SELECT count(*) FROM capture", std::chrono::milliseconds(1000)))
      << "the catalogue's tables can be read";
}

TEST_F(CatalogSqlTest, ASecondStatementIsRefusedNotIgnored) {
  auto c = ro();
  auto two = run_sql(c, "SELECT 1; SELECT 2", std::chrono::milliseconds(1000));
  ASSERT_FALSE(two);
  EXPECT_EQ(two.error().code, ErrorCode::BadInput);
  EXPECT_NE(two.error().message.find("one statement only"), std::string::npos) << two.error().message;
  auto sneaky = run_sql(c, "SELECT 1; VACUUM INTO '/tmp/x'", std::chrono::milliseconds(1000));
  EXPECT_FALSE(sneaky);
  for (const char* fine : {"SELECT 1;", "SELECT 1 ;  \n", "SELECT 1; -- a comment", "SELECT 1; /* c */ ;"}) {
    auto r = run_sql(c, fine, std::chrono::milliseconds(1000));
    EXPECT_TRUE(r) << fine << ": " << (r ? "" : r.error().message);
  }
}

TEST_F(CatalogSqlTest, SizeCapsCoverOneValueAndTheWholeResult) {
  auto c = ro();
  SqlLimits l;
  l.max_bytes = 1 << 20;
  const auto t0 = std::chrono::steady_clock::now();
  auto big = run_sql(c, "SELECT zeroblob(1000000000)", l);
  ASSERT_FALSE(big);
  EXPECT_EQ(big.error().code, ErrorCode::BadInput);
  EXPECT_NE(big.error().message.find("larger than 1 MB (--max-mb)"), std::string::npos)
      << big.error().message;  // #30.7: the option's own name
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(2)) << "refused before a gigabyte is made";

  // 2000 rows of 1 KB against a 1 MB cap: the rows before the cap are streamed, then it stops.
  int rows = 0;
  auto s = stream_sql(
      c,
      "WITH RECURSIVE r(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM r WHERE x < 2000) SELECT x, printf('%01000d', x) "
      "AS pad FROM r",
      l, [](const std::vector<std::string>&) {}, [&](const std::vector<SqlValue>&) { ++rows; });
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().code, ErrorCode::BadInput);
  EXPECT_NE(s.error().message.find("the result is larger than"), std::string::npos) << s.error().message;
  EXPECT_GT(rows, 900);
  EXPECT_LT(rows, 1100);
}

TEST_F(CatalogSqlTest, TheTimeLimitCoversTheOutput) {
  auto c = ro();
  SqlLimits l;
  l.time = std::chrono::milliseconds(200);
  int rows = 0;
  // Each row takes 20 ms to "print" (a slow pipe): the query itself is instant.
  auto s = stream_sql(
      c, "WITH RECURSIVE r(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM r WHERE x < 1000) SELECT x FROM r", l,
      [](const std::vector<std::string>&) {},
      [&](const std::vector<SqlValue>&) {
        ++rows;
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      });
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().code, ErrorCode::Timeout);
  EXPECT_LT(rows, 100) << "stopped at the limit, not after 1000 rows";
}

// #30.7: fts3_tokenizer('porter') returned a pointer into the process; printf('%.*c', 2e9, 'x') ran 7.4 s
// against a 5 s limit (SQLite 3.40 appends the field a character at a time, blind to every limit).
TEST_F(CatalogSqlTest, NoPointersAndNoFieldsPastTheLimits) {
  auto c = ro();
  for (const char* sql : {"SELECT fts3_tokenizer('porter')", "SELECT hex(fts3_tokenizer('simple'))"}) {
    auto r = run_sql(c, sql, std::chrono::milliseconds(1000));
    ASSERT_FALSE(r) << sql;
    EXPECT_EQ(r.error().code, ErrorCode::BadInput);
    EXPECT_NE(r.error().message.find("fts3_tokenizer"), std::string::npos) << r.error().message;
  }
  const auto t0 = std::chrono::steady_clock::now();
  SqlLimits l;
  l.time = std::chrono::milliseconds(5000);
  for (const char* sql : {"SELECT printf('%.*c', 2e9, 'x')", "SELECT format('%2000000000d', 1)",
                          "SELECT length(printf('%0*d', 2000000000, 7))"}) {
    auto r = run_sql(c, sql, l);
    ASSERT_FALSE(r) << sql;
    EXPECT_NE(r.error().message.find("width or precision"), std::string::npos) << r.error().message;
  }
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(1));
  auto fine = run_sql(c, "SELECT printf('%05d|%.3s|%s|%%|%*d', 42, 'abcdef', NULL, 4, 7) AS p, format('%d', 1) AS f",
                      std::chrono::milliseconds(1000));
  ASSERT_TRUE(fine) << fine.error().message;
  EXPECT_EQ(std::get<std::string>(fine->rows[0][0]), "00042|abc||%|   7");
  EXPECT_EQ(std::get<std::string>(fine->rows[0][1]), "1");
  auto after = run_sql(c, "SELECT printf('%d', 3)", std::chrono::milliseconds(1000));
  ASSERT_TRUE(after) << after.error().message;
}

TEST_F(CatalogSqlTest, BlobsAreHex) {
  auto c = ro();
  auto r = run_sql(c, "SELECT x'00ff10' AS b, CAST(x'ff' AS TEXT) AS t", std::chrono::milliseconds(1000));
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(std::get<std::string>(r->rows[0][0]), "X'00ff10'");
  // Non-UTF-8 text is handed on as it is; the CLI's JSON writer replaces it rather than throwing.
  const auto j = table_to_json(*r);
  EXPECT_NO_THROW((void)j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
}

}  // namespace
}  // namespace flarerig
