// `flarerig catalog sessions|scenes|captures|pairs|show|sql|verify`: find, inspect and check pairs.
// Everything opens the catalogue read-only, so it runs while flarerigd is capturing (WAL).
#include <cstdio>
#include <fstream>
#include <memory>
#include <thread>
#include <vector>

#include <unistd.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli/catalog_args.h"
#include "daemon/catalog/catalog_location.h"
#include "cli/commands.h"
#include "daemon/catalog/pg/rig_reader.h"
#include "daemon/catalog/pg/shared_queries.h"
#include "daemon/catalog/queries.h"
#include "daemon/catalog/verify.h"

namespace flarerig::cli {
namespace {

struct OutputArgs {
  std::string root;
  bool json = false, csv = false;
};

// `catalog pairs` on a terminal without --columns: what tells pairs apart, within 100 characters.
// (At most 92 characters: numbers print with 6 significant digits, degradation kinds are <= 11 letters.)
const std::vector<std::string> kCompactPairColumns = {"pair_id",  "session_id", "scene",   "degradation",
                                                      "shift_px", "confidence", "verdict", "light_sources"};

// ---- `catalog show` for a reader: the JSON's fields in sentences (--json gives the object) ----
std::string text_of(const nlohmann::json& v, const char* number_format = "{}") {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number_integer()) return std::to_string(v.get<long long>());
  if (v.is_number()) return fmt::format(fmt::runtime(number_format), v.get<double>());
  if (v.is_boolean()) return v.get<bool>() ? "yes" : "no";
  return "-";
}

std::string shutter_text(const nlohmann::json& v) {
  if (!v.is_number()) return "-";
  const double t = v.get<double>();
  return t < 1 ? fmt::format("1/{:.0f} s", 1 / t) : fmt::format("{:g} s", t);
}

void print_capture_lines(const nlohmann::json& c, const char* indent) {
  std::printf("%s%s  (%s x %s, %.1f MB, sha256 %s)\n", indent, text_of(c["path"]).c_str(), text_of(c["width"]).c_str(),
              text_of(c["height"]).c_str(), c["bytes"].is_number() ? c["bytes"].get<double>() / 1e6 : 0.0,
              text_of(c["sha256"]).c_str());
  std::printf("%sISO %s, %s, f/%s, %s mm, white balance %s; camera serial %s; captured %s\n", indent,
              text_of(c["iso"]).c_str(), shutter_text(c["shutter_s"]).c_str(), text_of(c["aperture_f"], "{:g}").c_str(),
              text_of(c["focal_length_mm"], "{:g}").c_str(), text_of(c["white_balance"]).c_str(),
              text_of(c["camera_serial"]).c_str(), text_of(c["captured_at"]).c_str());
  if (c["light_sources"].is_array()) {
    int saturated = 0;
    for (const auto& l : c["light_sources"]) saturated += l.value("saturated", 0);
    std::printf("%slight sources: %zu (%d saturated)\n", indent, c["light_sources"].size(), saturated);
  }
}

void print_shown_capture(const nlohmann::json& c) {
  std::printf("capture %s: %s, status %s, take %s\n", text_of(c["id"]).c_str(), text_of(c["kind"]).c_str(),
              text_of(c["status"]).c_str(), text_of(c["take"]).c_str());
  print_capture_lines(c, "  ");
  if (c["pairs"].is_array())
    for (const auto& p : c["pairs"])
      std::printf("  pair %s: %s%s%s (GT capture %s, flare capture %s)\n", text_of(p["pair_id"]).c_str(),
                  text_of(p["verdict"]).c_str(), p.value("reason", "").empty() ? "" : ": ",
                  p.value("reason", "").c_str(), text_of(p["gt_capture_id"]).c_str(),
                  text_of(p["flare_capture_id"]).c_str());
}

void print_shown_pair(const nlohmann::json& p) {
  std::printf("pair %s: %s%s%s\n", text_of(p["pair_id"]).c_str(), text_of(p["verdict"]).c_str(),
              p.value("reason", "").empty() ? "" : ": ", p.value("reason", "").c_str());
  std::printf("  session %s (operator %s), scene %s, degradation %s %s%s\n", text_of(p["session_id"]).c_str(),
              text_of(p["operator"]).c_str(), text_of(p["scene"]).c_str(), text_of(p["degradation_index"]).c_str(),
              text_of(p["degradation"]).c_str(),
              p.value("degradation_note", "").empty()
                  ? ""
                  : (" — note: \"" + p.value("degradation_note", "") + "\"" +
                     (p.contains("degradation_first_note") ? " (applied again; the first smear's note: \"" +
                                                                 p.value("degradation_first_note", "") + "\")"
                                                           : ""))
                        .c_str());
  std::printf(
      "  static check: shift %s px (dx %s, dy %s), rotation %s deg, confidence %s, scene change %s\n",
      text_of(p["shift_px"], "{:.3f}").c_str(), text_of(p["dx_px"], "{:+.3f}").c_str(),
      text_of(p["dy_px"], "{:+.3f}").c_str(), text_of(p["rotation_deg"], "{:+.4f}").c_str(),
      text_of(p["confidence"], "{:.2f}").c_str(),
      text_of(p["scene_change"].is_number() ? nlohmann::json(p["scene_change"].get<int>() != 0) : p["scene_change"])
          .c_str());
  std::printf("  camera %s %s\n", text_of(p["camera_model"]).c_str(), text_of(p["camera_serial"]).c_str());
  if (p.contains("gt")) {
    std::printf("  GT     capture %s\n", text_of(p["gt_capture_id"]).c_str());
    print_capture_lines(p["gt"], "         ");
  }
  if (p.contains("flare")) {
    std::printf("  flare  capture %s\n", text_of(p["flare_capture_id"]).c_str());
    print_capture_lines(p["flare"], "         ");
  }
}

void add_output(CLI::App* cmd, OutputArgs& o, bool root_required = true) {
  auto* root = cmd->add_option("--root", o.root, "Dataset root (holds catalog.sqlite)");
  if (root_required) root->required();
  auto* j = cmd->add_flag("--json", o.json, "JSON array of objects");
  auto* c = cmd->add_flag("--csv", o.csv, "CSV with a header line");
  j->excludes(c);
}

int print_table(const OutputArgs& o, const Result<Table>& t) {
  if (!t) return report_error(t.error());
  // Text from the catalogue is not always valid UTF-8 (a camera's own strings): replaced, never a throw.
  if (o.json)
    std::printf("%s\n", table_to_json(*t).dump(2, ' ', false, nlohmann::json::error_handler_t::replace).c_str());
  else if (o.csv)
    std::fputs(table_to_csv(*t).c_str(), stdout);
  else
    std::fputs(table_to_text(*t).c_str(), stdout);
  return 0;
}

// `catalog sql --json / --csv`: each row printed as it comes, so a large result never sits in memory.
int stream_sql_rows(const OutputArgs& o, Catalog& c, const std::string& sql, const SqlLimits& limits) {
  std::vector<std::string> columns;
  bool first = true;
  auto status = stream_sql(
      c, sql, limits,
      [&](const std::vector<std::string>& cols) {
        columns = cols;
        if (o.json)
          std::fputs("[", stdout);
        else
          std::fputs(table_to_csv(Table{cols, {}}).c_str(), stdout);
      },
      [&](const std::vector<SqlValue>& row) {
        const Table one{columns, {row}};
        if (o.json) {
          std::printf("%s\n  %s", first ? "" : ",",
                      table_to_json(one)[0].dump(-1, ' ', false, nlohmann::json::error_handler_t::replace).c_str());
        } else {
          const std::string csv = table_to_csv(one);
          std::fputs(csv.c_str() + csv.find('\n') + 1, stdout);  // without the header line
        }
        first = false;
      });
  if (o.json && !columns.empty()) std::fputs(first ? "]\n" : "\n]\n", stdout);
  std::fflush(stdout);
  if (!status) return report_error(status.error());
  return 0;
}

template <typename F>
int with_catalog(const std::string& root, F f) {
  auto cat = open_catalog_read_only(rig_catalog_at(root));
  if (!cat) return report_error(cat.error());
  return f(*cat);
}

}  // namespace

void add_catalog_query_commands(CLI::App* cat, Action& action) {
  auto o = std::make_shared<OutputArgs>();
  auto* sessions = cat->add_subcommand("sessions",
                                       "Capture sessions: operator, status, scenes, captures, accepted pairs "
                                       "(calibration runs: catalog calibrations)");
  add_output(sessions, *o);
  sessions->callback([&action, o] {
    action = [o] { return with_catalog(o->root, [&](Catalog& c) { return print_table(*o, query_sessions(c)); }); };
  });

  auto so = std::make_shared<OutputArgs>();
  auto session = std::make_shared<std::int64_t>(0);
  auto* scenes = cat->add_subcommand("scenes", "Scenes of all sessions or one");
  add_output(scenes, *so);
  scenes->add_option("--session", *session, "Session id");
  scenes->callback([&action, so, session] {
    action = [so, session] {
      return with_catalog(so->root, [&](Catalog& c) {
        return print_table(*so, query_scenes(c, *session ? std::optional<RowId>(*session) : std::nullopt));
      });
    };
  });

  auto co = std::make_shared<OutputArgs>();
  auto kind = std::make_shared<std::string>();
  auto csession = std::make_shared<std::int64_t>(0);
  auto limit = std::make_shared<int>(0);
  auto* captures = cat->add_subcommand("captures", "Captured files: kind, status, path, exposure, SHA-256");
  add_output(captures, *co);
  captures->add_option("--kind", *kind, "gt, flare, dark or psf")->check(CLI::IsMember({"gt", "flare", "dark", "psf"}));
  captures->add_option("--session", *csession, "Session id");
  captures->add_option("--limit", *limit, "At most this many rows");
  captures->callback([&action, co, kind, csession, limit] {
    action = [co, kind, csession, limit] {
      return with_catalog(co->root, [&](Catalog& c) {
        return print_table(*co, query_captures(c, kind->empty() ? std::nullopt : std::optional<std::string>(*kind),
                                               *csession ? std::optional<RowId>(*csession) : std::nullopt, *limit));
      });
    };
  });

  auto po = std::make_shared<OutputArgs>();
  auto filter = std::make_shared<PairFilterArgs>();
  auto columns = std::make_shared<std::vector<std::string>>();
  auto shared_url = std::make_shared<std::string>();
  auto rig = std::make_shared<std::string>();
  auto* pairs = cat->add_subcommand("pairs", "GT/flare pairs with their static-check numbers, filtered and sorted");
  add_output(pairs, *po, false);
  add_pair_filter_options(pairs, *filter);
  pairs->add_option("--catalog", *shared_url,
                    "Query the lab's shared catalogue (postgresql://..., filled by `catalog sync`) instead of --root: "
                    "every rig's pairs, with rig_uid, rig_host and rig_root");
  pairs->add_option("--rig", *rig, "With --catalog: only this rig (its uid, host name or dataset root)");
  pairs
      ->add_option("--columns", *columns,
                   "Which columns, in order, e.g. pair_id,shift_px,flare_path (all: every column; an unknown "
                   "name lists them). Default: a compact table, every column with --json / --csv")
      ->delimiter(',');
  pairs->footer(
      "Examples:\n  flarerig catalog pairs --root DS --degradation oil --max-shift 0.1 --sort confidence --desc "
      "--limit 20\n"
      "  flarerig catalog pairs --root DS --min-shift 0.3 --verdict all --columns pair_id,shift_px,reason,flare_path\n"
      "  flarerig catalog pairs --root DS --verdict rejected --csv > rejected.csv\n"
      "  flarerig catalog pairs --catalog postgresql://flarerig@labdb/flarerig --degradation oil --min-sources 6 "
      "--since 2026-12-01");
  pairs->callback([&action, po, filter, columns, shared_url, rig] {
    action = [po, filter, columns, shared_url, rig] {
      auto f = filter->to_filter();
      if (!f) return report_error(f.error());
      auto print = [&](const Result<Table>& t, std::vector<std::string> compact) {
        if (!t) return report_error(t.error());
        const bool all = !columns->empty() ? *columns == std::vector<std::string>{"all"} : po->json || po->csv;
        if (all) return print_table(*po, t);
        return print_table(*po, select_columns(*t, columns->empty() ? compact : *columns));
      };
      if (!shared_url->empty()) {
        if (root_conflicts_with_catalog(po->root))
          return report_error({ErrorCode::BadInput, "--root and --catalog: pick one catalogue", false});
        auto s = shared::SharedCatalog::open(*shared_url);
        if (!s) return report_error(s.error());
        auto compact = kCompactPairColumns;
        compact.insert(compact.begin(), "rig_host");
        return print(shared::query_shared_pairs(*s, *f, rig->empty() ? std::nullopt : std::optional<std::string>(*rig)),
                     compact);
      }
      if (!rig->empty())
        return report_error(
            {ErrorCode::BadInput, "--rig selects among the rigs of a shared catalogue: use it with --catalog", false});
      if (po->root.empty())
        return report_error(
            {ErrorCode::BadInput, "which catalogue? --root DATASET or --catalog postgresql://...", false});
      return with_catalog(po->root, [&](Catalog& c) { return print(query_pairs(c, *f), kCompactPairColumns); });
    };
  });

  auto shroot = std::make_shared<std::string>();
  auto id = std::make_shared<std::int64_t>(0);
  auto is_pair = std::make_shared<bool>(false);
  auto show_json = std::make_shared<bool>(false);
  auto* show = cat->add_subcommand(
      "show", "Everything known about one capture (or --pair: one pair): paths, settings, light sources, verdicts");
  show->add_option("--root", *shroot, "Dataset root")->required();
  show->add_option("id", *id, "Capture id (or pair id with --pair)")->required();
  show->add_flag("--pair", *is_pair, "The id is a pair id");
  show->add_flag("--json", *show_json, "The whole record as one JSON object (every column, each light source)");
  show->footer(
      "Examples:\n  flarerig catalog show --root /data/ds --pair 5\n  flarerig catalog show --root /data/ds 12 --json "
      "| jq .light_sources");
  show->callback([&action, shroot, id, is_pair, show_json] {
    action = [shroot, id, is_pair, show_json] {
      return with_catalog(*shroot, [&](Catalog& c) {
        auto j = *is_pair ? show_pair(c, *id) : show_capture(c, *id);
        if (!j) return report_error(j.error());
        if (*show_json)
          std::printf("%s\n", j->dump(2).c_str());
        else if (*is_pair)
          print_shown_pair(*j);
        else
          print_shown_capture(*j);
        return 0;
      });
    };
  });

  auto qo = std::make_shared<OutputArgs>();
  auto sql = std::make_shared<std::string>();
  auto timeout = std::make_shared<int>(5000);
  auto max_mb = std::make_shared<int>(64);
  auto* q = cat->add_subcommand("sql", "A read-only SQL query for power users (schema: schema/*.sql)");
  add_output(q, *qo);
  q->add_option("query", *sql, "One SELECT / WITH / VALUES statement")->required();
  q->add_option("--timeout-ms", *timeout, "Interrupt a query (and its output) running longer than this")
      ->check(CLI::Range(1, 3600000));
  q->add_option("--max-mb", *max_mb, "Refuse a result larger than this many MB (any one value, and all of them)")
      ->check(CLI::Range(1, 4096));
  q->footer(
      "One read-only statement: ATTACH, PRAGMA, VACUUM [INTO], transactions and writes are refused (exit 2), as is "
      "text\n"
      "after the first ';'. --json and --csv stream rows as they come; BLOBs print as X'hex' (an SQL literal).\n"
      "A query past --timeout-ms or --max-mb stops with exit 1 / 2 after the rows already printed.\n"
      "Example: flarerig catalog sql --root DS --csv \"SELECT kind, count(*) AS n FROM capture GROUP BY kind\"");
  q->callback([&action, qo, sql, timeout, max_mb] {
    action = [qo, sql, timeout, max_mb] {
      // On PostgreSQL as the rig's read-only role (rig_reader.h), never as the rig's own (writing) role.
      const CatalogLocation where = rig_catalog_at(qo->root);
      auto opened = [&]() -> Result<Catalog> {
        if (!where.on_postgres()) return open_catalog_read_only(where);
        auto url = rig_reader_url(qo->root);
        if (!url) return std::unexpected(url.error());
        return open_catalog_as_reader(qo->root, *url);
      }();
      if (!opened) return report_error(opened.error());
      return [&](Catalog& c) {
        SqlLimits limits;
        limits.time = std::chrono::milliseconds(*timeout);
        limits.max_bytes = static_cast<std::int64_t>(*max_mb) * 1024 * 1024;
        if (!qo->json && !qo->csv)
          return print_table(*qo, run_sql(c, *sql, limits));  // aligned text needs every row first
        return stream_sql_rows(*qo, c, *sql, limits);
      }(*opened);
    };
  });

  auto vroot = std::make_shared<std::string>();
  auto report = std::make_shared<std::string>();
  auto vjson = std::make_shared<bool>(false);
  auto* verify =
      cat->add_subcommand("verify",
                          "Re-hash every file; report missing, altered and orphan files and database problems "
                          "(exit 5 when anything is wrong). Changes nothing.");
  verify->add_option("--root", *vroot, "Dataset root")->required();
  verify->add_option("--fix-report", *report, "Write the full report as JSON to this file");
  verify->add_flag("--json", *vjson, "Print the report as JSON");
  verify->callback([&action, vroot, report, vjson] {
    action = [vroot, report, vjson] {
      return with_catalog(*vroot, [&](Catalog& c) {
        const bool tty = isatty(fileno(stderr));
        auto r =
            verify_dataset(c, std::max(1u, std::thread::hardware_concurrency()),
                           [tty](std::int64_t done, std::int64_t total, std::int64_t bytes) {
                             if (tty)
                               std::fprintf(stderr, "\rverify: %lld/%lld files, %.1f MB", static_cast<long long>(done),
                                            static_cast<long long>(total), static_cast<double>(bytes) / 1e6);
                           });
        if (tty) std::fprintf(stderr, "\n");
        if (!r) return report_error(r.error());
        if (!report->empty()) std::ofstream(*report) << r->to_json().dump(2) << "\n";
        if (*vjson) {
          std::printf("%s\n", r->to_json().dump(2).c_str());
        } else {
          std::printf("%lld files, %.1f MB hashed in %.2f s (%.0f MB/s)\n", static_cast<long long>(r->files_checked),
                      static_cast<double>(r->bytes_hashed) / 1e6, r->seconds,
                      static_cast<double>(r->bytes_hashed) / 1e6 / std::max(1e-9, r->seconds));
          for (const auto& m : r->missing) std::printf("MISSING  %s\n", m.c_str());
          for (const auto& m : r->altered) std::printf("ALTERED  %s\n", m.c_str());
          for (const auto& m : r->orphans) std::printf("ORPHAN   %s\n", m.c_str());
          for (const auto& m : r->database) std::printf("DATABASE %s\n", m.c_str());
          std::printf("%s\n",
                      r->ok() ? "ok: every file is present and unaltered" : "PROBLEMS FOUND (nothing was changed)");
        }
        return r->ok() ? 0 : 5;
      });
    };
  });
}

}  // namespace flarerig::cli
