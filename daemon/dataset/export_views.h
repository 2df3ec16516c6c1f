// Export a multi-view sequence for reconstruction (issue #15 part 5): the accepted views as 8-bit sRGB
// images/ in view order, plus what the tools read —
//   colmap:     cameras.txt (COLMAP's text format, one SIMPLE_PINHOLE camera: f cx cy) when the focal
//               length and the sensor width are known, for `colmap feature_extractor
//               --ImageReader.camera_model SIMPLE_PINHOLE --ImageReader.camera_params f,cx,cy`, and
//               run_colmap.sh, which runs COLMAP (CPU) with the flags a slider sequence needs;
//   nerfstudio: transforms.json (nerfstudio's format: fl_x, fl_y, cx, cy, w, h and a frame per view
//               with its file_path and the slider's nominal camera-to-world pose, OpenGL axes, metres);
//               `ns-process-data images --data images/` reads the same images/ folder.
#pragma once
#include <filesystem>
#include <optional>
#include <string>

#include "daemon/catalog/catalog.h"

namespace flarerig {

struct ViewExportOptions {
  std::string layout = "colmap";  // colmap | nerfstudio
  std::filesystem::path out;
  RowId sequence_id = 0;       // 0: the newest sequence
  double sensor_width_mm = 0;  // 0: known for the sim camera (36 mm), else no intrinsics are written
  bool force = false;          // write into a non-empty folder
};

struct ViewExportReport {
  RowId sequence_id = 0;
  int views = 0;
  std::optional<double> focal_px;  // written to cameras.txt / transforms.json
  std::string note;                // why no intrinsics were written, when not
  std::filesystem::path script;    // colmap: run_colmap.sh
};

Result<ViewExportReport> export_view_sequence(Catalog& catalog, const ViewExportOptions& options);

}  // namespace flarerig
