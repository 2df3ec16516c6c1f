#include "daemon/http/report_html.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <vector>

#include <fmt/format.h>
#include <openssl/evp.h>

#include "daemon/catalog/queries.h"
#include "daemon/catalog/rejection_cause.h"

namespace flarerig {
namespace {

std::string escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string field(const nlohmann::json& row, const char* key) {
  if (!row.contains(key) || row[key].is_null()) return "";
  return row[key].is_string() ? row[key].get<std::string>() : row[key].dump();
}

// A thumbnail as a data: URI (base64 by OpenSSL's EVP_EncodeBlock), or "" when it cannot be made.
std::string jpeg_data_uri(ThumbnailCache* thumbs, RowId capture_id) {
  if (!thumbs) return "";
  auto path = thumbs->capture_thumbnail(capture_id);
  if (!path) return "";
  std::ifstream in(*path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  const std::string bytes = s.str();
  if (bytes.empty()) return "";
  std::string b64(4 * ((bytes.size() + 2) / 3) + 1, '\0');
  const int n = EVP_EncodeBlock(reinterpret_cast<unsigned char*>(b64.data()),
                                reinterpret_cast<const unsigned char*>(bytes.data()), static_cast<int>(bytes.size()));
  b64.resize(static_cast<size_t>(std::max(0, n)));
  return "data:image/jpeg;base64," + b64;
}

// Shifts of accepted and rejected pairs, binned on a scale that shows the limit region; an inline SVG.
std::string shift_histogram_svg(const std::vector<std::pair<double, bool>>& shifts) {
  if (shifts.empty()) return "<p>No pairs yet.</p>";
  double top_px = 0.3, largest = 0;
  for (const auto& [s, _] : shifts) largest = std::max(largest, s);
  top_px = std::min(std::max(top_px, largest), 5.0);  // a gross move is counted in the last bin
  const bool clipped = largest > top_px;
  constexpr int kBins = 15;
  std::vector<int> acc(kBins, 0), rej(kBins, 0);
  for (const auto& [s, accepted] : shifts) {
    const int b = std::clamp(static_cast<int>(s / top_px * kBins), 0, kBins - 1);
    (accepted ? acc : rej)[b]++;
  }
  int most = 1;
  for (int b = 0; b < kBins; ++b) most = std::max(most, acc[b] + rej[b]);
  const int w = 600, h = 230, left = 40, top = 26, bottom = 46, bw = (w - left - 20) / kBins, plot_h = h - top - bottom;
  std::string svg = fmt::format(
      "<svg class='hist' viewBox='0 0 {} {}' width='{}' height='{}' role='img' aria-label='shift histogram'>", w, h, w,
      h);
  svg += fmt::format(
      "<text x='{}' y='14' fill='#c9d1d9' font-size='12'>pairs per bin (tallest: {}) · green accepted, red "
      "rejected</text>",
      left, most);
  for (int b = 0; b < kBins; ++b) {
    const double ha = plot_h * acc[b] / static_cast<double>(most), hr = plot_h * rej[b] / static_cast<double>(most);
    const int x = left + b * bw;
    svg += fmt::format(
        "<rect x='{}' y='{:.1f}' width='{}' height='{:.1f}' fill='#3fb950'><title>{} accepted</title></rect>", x,
        top + plot_h - ha, bw - 2, ha, acc[b]);
    svg += fmt::format(
        "<rect x='{}' y='{:.1f}' width='{}' height='{:.1f}' fill='#f85149'><title>{} rejected</title></rect>", x,
        top + plot_h - ha - hr, bw - 2, hr, rej[b]);
  }
  svg += fmt::format("<line x1='{}' y1='{}' x2='{}' y2='{}' stroke='#8b949e'/>", left, top + plot_h, left + kBins * bw,
                     top + plot_h);
  for (int t = 0; t <= 5; ++t) {
    const int x = left + t * (kBins * bw) / 5;
    svg += fmt::format("<text x='{}' y='{}' fill='#c9d1d9' font-size='12' text-anchor='middle'>{:.2f}</text>", x,
                       top + plot_h + 16, top_px * t / 5);
  }
  svg += fmt::format(
      "<text x='{}' y='{}' fill='#c9d1d9' font-size='12' text-anchor='middle'>measured shift, px{}</text></svg>",
      left + kBins * bw / 2, h - 6, clipped ? " (the last bin holds everything beyond)" : "");
  return svg;
}

constexpr const char* kStyle =
    "body{background:#0d1117;color:#e6edf3;font:15px/1.45 system-ui,sans-serif;margin:24px}h1,h2{font-weight:600}"
    "table{border-collapse:collapse}td,th{border-bottom:1px solid #30363d;padding:4px "
    "10px;text-align:left;vertical-align:top}"
    ".ok{color:#3fb950}.bad{color:#f85149}.num{font-variant-numeric:tabular-nums}img{max-width:200px;border-radius:4px}"
    ".counts span{display:inline-block;margin-right:24px;font-size:20px}";

}  // namespace

Result<std::string> session_report_html(Catalog& catalog, RowId session_id, ThumbnailCache* thumbs) {
  auto sessions = query_sessions(catalog);
  if (!sessions) return std::unexpected(sessions.error());
  nlohmann::json session;
  for (const auto& s : table_to_json(*sessions))
    if (s.value("session_id", RowId{0}) == session_id) session = s;
  if (session.is_null())
    return fail(
        ErrorCode::NotFound,
        fmt::format("no capture session {} in this catalogue (flarerig catalog sessions lists them)", session_id));
  PairFilter filter;
  filter.session = session_id;
  filter.verdict = "all";
  auto pairs_t = query_pairs(catalog, filter);
  if (!pairs_t) return std::unexpected(pairs_t.error());
  const nlohmann::json pairs = table_to_json(*pairs_t);

  int accepted = 0, rejected = 0;
  double worst = 0;
  std::map<std::string, int> reasons;
  std::vector<std::pair<double, bool>> shifts;
  for (const auto& p : pairs) {
    const bool ok = p.value("verdict", "") == "accepted";
    const double shift = p.contains("shift_px") && p["shift_px"].is_number() ? p["shift_px"].get<double>() : 0.0;
    shifts.emplace_back(shift, ok);
    if (ok) {
      ++accepted;
      worst = std::max(worst, shift);
    } else {
      ++rejected;
      // The cause, not the numbers ("camera moved 2.893 +- 0.012 px (limit 0.25)" -> "camera moved").
      reasons[rejection_cause(p.value("reason", ""))]++;
    }
  }

  std::string html = "<!doctype html><html lang='en'><head><meta charset='utf-8'><title>";
  html += fmt::format("flarerig session {} report</title><style>{}</style></head><body>", session_id, kStyle);
  html += fmt::format("<h1>Session {} — {}</h1>", session_id, escape(field(session, "operator")));
  html += fmt::format(
      "<p>{} · started {} · ended {} · camera {} · {} scene(s), {} capture(s){}</p>", escape(field(session, "status")),
      escape(field(session, "started_at")), escape(field(session, "ended_at")), escape(field(session, "camera_model")),
      escape(field(session, "scenes")), escape(field(session, "captures")),
      field(session, "abort_reason").empty() ? "" : " · aborted: " + escape(field(session, "abort_reason")));
  html += fmt::format(
      "<div class='counts' id='counts'><span class='ok'>{} accepted</span><span class='bad'>{} rejected</span>"
      "<span class='num'>worst accepted shift {:.3f} px</span></div>",
      accepted, rejected, worst);
  html += "<h2>Rejections</h2>";
  if (reasons.empty())
    html += "<p>None.</p>";
  else {
    html += "<table id='reasons'><tr><th>reason</th><th>pairs</th></tr>";
    for (const auto& [r, n] : reasons) html += fmt::format("<tr><td>{}</td><td class='num'>{}</td></tr>", escape(r), n);
    html += "</table>";
  }
  html += "<h2>Measured shift</h2>" + shift_histogram_svg(shifts);
  html +=
      "<h2>Pairs</h2><table id='pairs'><tr><th>pair</th><th>scene · degradation</th><th>verdict</th><th>shift "
      "px</th><th>GT</th><th>flare</th></tr>";
  for (const auto& p : pairs) {
    const bool ok = p.value("verdict", "") == "accepted";
    html += fmt::format("<tr><td>{}</td><td>{} · {} {}</td><td class='{}'>{}{}</td><td class='num'>{:.3f}</td>",
                        field(p, "pair_id"), field(p, "scene"), field(p, "degradation_index"),
                        escape(field(p, "degradation")), ok ? "ok" : "bad", escape(field(p, "verdict")),
                        ok ? "" : "<br>" + escape(field(p, "reason")), p.value("shift_px", 0.0));
    for (const char* key : {"gt_capture_id", "flare_capture_id"}) {
      const std::string uri = jpeg_data_uri(thumbs, p.value(key, RowId{0}));
      html +=
          uri.empty() ? "<td>(no image)</td>" : "<td><img alt='capture " + field(p, key) + "' src='" + uri + "'></td>";
    }
    html += "</tr>";
  }
  html += "</table></body></html>\n";
  return html;
}

}  // namespace flarerig
