// `flarerig report --session N --out report.html`: a capture session's report as one static HTML file
// (counts, rejections with their reasons, the shift histogram, every pair with its thumbnails inlined),
// the same page the operator page shows under Report — for mail or a lab notebook.
#include <cstdio>
#include <fstream>
#include <memory>

#include "cli/commands.h"
#include "daemon/catalog/catalog_location.h"
#include "daemon/http/report_html.h"

namespace flarerig::cli {
namespace {

struct ReportArgs {
  std::string root, out;
  std::int64_t session = 0;
};

int run_report(const ReportArgs& a) {
  auto catalog = open_catalog_read_only(rig_catalog_at(a.root));
  if (!catalog) return report_error(catalog.error());
  // Thumbnails come from (and go to) the root's cache, ROOT/.cache/thumbs, which verify and exports ignore.
  ThumbnailCache thumbs(a.root);
  auto html = session_report_html(*catalog, a.session, &thumbs);
  if (!html) return report_error(html.error());
  // Written beside the target and renamed over it: an old report is never left half-overwritten.
  const std::string tmp = a.out + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    f << *html;
    f.close();
    if (!f) return report_error({ErrorCode::Io, "cannot write " + tmp, false});
  }
  if (std::rename(tmp.c_str(), a.out.c_str()) != 0)
    return report_error({ErrorCode::Io, "cannot rename " + tmp + " to " + a.out, false});
  std::printf("wrote %s (%zu KiB): session %lld\n", a.out.c_str(), html->size() / 1024,
              static_cast<long long>(a.session));
  return 0;
}

}  // namespace

void add_report_command(CLI::App& app, Action& action) {
  auto a = std::make_shared<ReportArgs>();
  auto* cmd =
      app.add_subcommand("report",
                         "A capture session's report as one HTML file to share: counts, rejections and reasons, shift "
                         "histogram, every pair with thumbnails (images inlined)");
  cmd->add_option("--root", a->root, "Dataset root (holds catalog.sqlite)")->required()->envname("FLARERIG_ROOT");
  cmd->add_option("--session", a->session, "Capture session id (flarerig catalog sessions)")
      ->required()
      ->check(CLI::PositiveNumber);
  cmd->add_option("--out", a->out, "The HTML file to write")->required();
  cmd->footer("Example:\n  flarerig report --root /data/flare --session 3 --out night-3.html");
  cmd->callback([&action, a] { action = [a] { return run_report(*a); }; });
}

}  // namespace flarerig::cli
