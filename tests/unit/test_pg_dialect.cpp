// The one place the catalogue's SQLite SQL becomes PostgreSQL's (daemon/catalog/pg/pg_dialect.h).
#include <gtest/gtest.h>

#include "daemon/catalog/pg/pg_dialect.h"
#include "daemon/catalog/query_terms.h"

namespace flarerig::pg {
namespace {

const std::set<std::string, std::less<>> kIds = {"session", "capture", "camera"};

TEST(PgDialect, NumberedAndBarePlaceholdersBecomeDollarsOutsideQuotes) {
  auto t = to_postgres(
      "SELECT id FROM capture WHERE path = ?2 AND kind = '?1' AND \"odd?name\" = ?1 -- ?9\n AND seq > ?", kIds);
  EXPECT_EQ(t.text,
            "SELECT id FROM capture WHERE path = $2 AND kind = '?1' AND \"odd?name\" = $1 -- ?9\n AND seq > $3");
  EXPECT_EQ(t.parameters, 3);
  EXPECT_FALSE(t.returns_id);
  EXPECT_EQ(to_postgres("SELECT 'it''s ?' || ?", kIds).text, "SELECT 'it''s ?' || $1");
}

TEST(PgDialect, InsertsIntoTablesWithAnIdReturnIt) {
  auto t = to_postgres("INSERT INTO session(operator, started_at) VALUES (?1, ?2);\n", kIds);
  EXPECT_EQ(t.text, "INSERT INTO session(operator, started_at) VALUES ($1, $2) RETURNING id");
  EXPECT_TRUE(t.returns_id);
  auto ls = to_postgres("INSERT INTO light_source(capture_id, idx) VALUES (?1, ?2)", kIds);
  EXPECT_FALSE(ls.returns_id) << "light_source has no id column";
  EXPECT_EQ(ls.text.find("RETURNING"), std::string::npos);
  auto own = to_postgres("INSERT INTO capture(path) VALUES (?1) RETURNING seq", kIds);
  EXPECT_FALSE(own.returns_id) << "a RETURNING of its own is the caller's";
}

TEST(PgDialect, InsertOrIgnoreAndUpsertsKeyOnTheRig) {
  EXPECT_EQ(to_postgres("INSERT OR IGNORE INTO camera(model, serial) VALUES (?1, ?2)", kIds).text,
            "INSERT INTO camera(model, serial) VALUES ($1, $2) ON CONFLICT DO NOTHING RETURNING id");
  EXPECT_EQ(to_postgres("insert into session_progress(session_id, state) VALUES (?1, ?2) "
                        "ON CONFLICT(session_id) DO UPDATE SET state = excluded.state",
                        kIds)
                .text,
            "insert into session_progress(session_id, state) VALUES ($1, $2) "
            "ON CONFLICT (rig_uid, session_id) DO UPDATE SET state = excluded.state");
}

TEST(PgDialect, CommentsKeepTheirQuestionMarksAndClausesStayOutOfThem) {
  EXPECT_EQ(to_postgres("SELECT /* a = ? isn't bound */ x FROM t WHERE a = ? AND b = ?", kIds).text,
            "SELECT /* a = ? isn't bound */ x FROM t WHERE a = $1 AND b = $2");
  EXPECT_EQ(to_postgres("INSERT INTO session(operator) VALUES (?1) -- the operator", kIds).text,
            "INSERT INTO session(operator) VALUES ($1) -- the operator\nRETURNING id");
}

TEST(PgDialect, TransactionsAreRecognisedWhateverTheirCase) {
  EXPECT_TRUE(to_postgres("BEGIN IMMEDIATE", kIds).begin_immediate);
  EXPECT_FALSE(to_postgres("begin", kIds).begin_immediate);
  EXPECT_EQ(to_postgres("begin transaction", kIds).text, "BEGIN");
  EXPECT_EQ(to_postgres("commit;", kIds).text, "COMMIT");
  EXPECT_EQ(to_postgres("Rollback", kIds).text, "ROLLBACK");
}

TEST(PgDialect, SqliteIndexHintsAreDropped) {
  EXPECT_EQ(to_postgres("SELECT * FROM p WHERE TRUE AND +verdict = ? AND +shift_px >= ? AND x = a + b", kIds).text,
            "SELECT * FROM p WHERE TRUE AND verdict = $1 AND shift_px >= $2 AND x = a + b");
}

TEST(PgDialect, GroupConcatAndBeginImmediate) {
  EXPECT_EQ(to_postgres("SELECT coalesce(group_concat(id, ', '), '') FROM (SELECT id FROM t ORDER BY id)", kIds).text,
            "SELECT coalesce(string_agg((id)::text, ', '), '') FROM (SELECT id FROM t ORDER BY id)");
  EXPECT_EQ(to_postgres("SELECT group_concat(lower(kind))", kIds).text, "SELECT string_agg((lower(kind))::text,',')");
  EXPECT_EQ(to_postgres("BEGIN IMMEDIATE", kIds).text, "BEGIN");
  EXPECT_EQ(to_postgres("  begin immediate ; ", kIds).text, "BEGIN");
}

// The pair rows are written once (query_terms.h): a rig's catalogue gets them without a trace of the rig
// keys, the shared one with every join also on rig_uid.
TEST(PairRows, OneTextServesOneRigAndEveryRig) {
  const std::string one = pair_rows_sql(PairScope::OneRig), all = pair_rows_sql(PairScope::AcrossRigs);
  EXPECT_EQ(one.find('@'), std::string::npos);
  EXPECT_EQ(all.find('@'), std::string::npos);
  EXPECT_EQ(one.find("rig_uid"), std::string::npos);
  EXPECT_NE(one.find("JOIN capture f ON f.id = pr.flare_capture_id"), std::string::npos);
  EXPECT_NE(all.find("JOIN capture f ON f.rig_uid = pr.rig_uid AND f.id = pr.flare_capture_id"), std::string::npos);
  EXPECT_NE(all.find("JOIN rig_root rr ON rr.rig_uid = pr.rig_uid"), std::string::npos);
  EXPECT_NE(all.find("SELECT pr.rig_uid::text AS rig_uid, rr.host AS rig_host, rr.root AS rig_root,"),
            std::string::npos);
  EXPECT_NE(all.find("WHERE ls.rig_uid = g.rig_uid AND ls.capture_id = g.id"), std::string::npos);
  size_t joins = 0;
  for (size_t at = all.find(".rig_uid = "); at != std::string::npos; at = all.find(".rig_uid = ", at + 1)) ++joins;
  EXPECT_EQ(joins, 8u) << all;  // rig_root, 2 captures, scene, session, degradation, camera, light_source
}

}  // namespace
}  // namespace flarerig::pg
