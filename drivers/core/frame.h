// What a camera hands back for one shot: the file on disk, the decoded linear image and its metadata.
#pragma once
#include <filesystem>
#include <string>

#include <opencv2/core.hpp>

namespace flarerig {

// Exposure settings that must stay fixed between a GT and its flare shots.
struct ExposureSettings {
  int iso = 100;
  double shutter_s = 1.0 / 60;
  double aperture_f = 8.0;
  double focal_length_mm = 50.0;
  std::string white_balance = "daylight";

  bool operator==(const ExposureSettings&) const = default;
};

struct FrameMetadata {
  ExposureSettings exposure;
  std::string camera_model;
  std::string camera_serial;
  std::string lens_model;
};

struct Frame {
  std::filesystem::path path;  // where the camera's file was downloaded to
  cv::Mat linear;              // CV_32FC1 or CV_32FC3, linear, 1.0 = sensor white level
  FrameMetadata metadata;
};

}  // namespace flarerig
