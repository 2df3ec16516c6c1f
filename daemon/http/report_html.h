// A capture session's report as one self-contained HTML file (images inlined as data: URIs): counts,
// the rejections with their reasons, a histogram of the measured shifts, and every pair with its GT and
// flare thumbnails. The page shows it (GET /report?session=N) and `flarerig report` writes it to share.
#pragma once
#include <string>

#include "daemon/catalog/catalog.h"
#include "daemon/http/thumbnails.h"

namespace flarerig {

// NotFound for an unknown session. `thumbs`: where the thumbnails come from (made when missing).
Result<std::string> session_report_html(Catalog& catalog, RowId session_id, ThumbnailCache* thumbs);

}  // namespace flarerig
