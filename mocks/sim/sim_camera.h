// The simulated camera: renders the sim world through the current lens state, with injected faults.
#pragma once
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "drivers/camera.h"
#include "daemon/optics/field_psf.h"
#include "daemon/optics/night_scene.h"
#include "daemon/optics/pupil_psf.h"
#include "daemon/optics/renderer.h"
#include "daemon/optics/sensor.h"

namespace flarerig::sim {

// One scheduled fault, applied at the Nth capture (1-based) of this camera.
struct ScheduledFault {
  enum class Kind { Bump, MovingObject, Flicker, DroppedFrame, Disconnect, Blur } kind;
  int at_shot = 1;
  optics::Pose bump;     // Bump: the camera stays moved from this shot on
  double flicker = 0.6;  // Flicker: source flux factor for that shot
  double blur_px = 2.5;  // Blur: Gaussian sigma of that shot's image
};

// Parses "bump@3,object@4,flicker@5,drop@6,disconnect@7,blur@8"; bump takes ":DX:DY[:ROT]" (default 2.5:-1.5:0.05);
// blur (the camera shook during that exposure) takes ":SIGMA_PX" (default 2.5).
Result<std::vector<ScheduledFault>> parse_faults(const std::string& spec);

struct SimCameraOptions {
  optics::PupilGrid grid;
  optics::RenderOptions render;
  optics::SensorModel sensor;
  std::vector<ScheduledFault> faults;
  std::string serial = "SIM0001";
  std::uint64_t noise_seed = 0;  // 0: derived from the world seed; the shot number is always mixed in
  // Light sources that are not part of the scene but are in front of the camera at capture time: the
  // point sources of a (simulated) plate. Called for every capture.
  std::function<std::vector<optics::LightSource>()> extra_sources;
  // How long a capture takes (exposure + readout + download of a real body); an Interrupt ends the wait.
  int capture_ms = 0;
  // Where the camera keeps its world across restarts (flarerigd: ROOT/.sim/camera.txt): how many shots it
  // has taken — so a fault scheduled at shot N fires once per dataset, not once per process — and its pose
  // (a bumped tripod stays bumped). Empty: a fresh camera every time (tests, flarerig demo).
  std::filesystem::path state_file;
};

class SimCamera : public Camera {
 public:
  SimCamera(std::shared_ptr<optics::SimWorld> world, SimCameraOptions options);

  Status open() override;
  void close() override { open_ = false; }
  Result<CameraInfo> info() override;
  Result<ExposureSettings> settings() override;
  Status lock(const ExposureSettings& settings) override;
  Result<Frame> capture(const std::filesystem::path& download_path) override;
  std::string file_extension() const override { return ".png"; }

  int shots_taken() const { return shots_; }
  const optics::Pose& pose() const { return pose_; }
  optics::SimWorld& world() { return *world_; }
  optics::SensorModel& sensor_model() { return options_.sensor; }  // tests: a pedestal, planted hot pixels
  // The PSF for the world's current lens state at the current aperture (cached).
  const optics::PsfSet& current_psf();
  // The field-dependent PSFs of the current lens state (a lens with d > 0) at the current aperture.
  optics::FieldPsf& current_field_psf();

 private:
  std::shared_ptr<optics::SimWorld> world_;
  SimCameraOptions options_;
  ExposureSettings settings_;
  optics::Pose pose_;
  bool open_ = false;
  bool disconnected_ = false;
  int shots_ = 0;
  std::string psf_key() const;
  void load_state();
  void save_state() const;
  std::map<std::string, optics::PsfSet> psf_cache_;
  std::map<std::string, std::unique_ptr<optics::FieldPsf>> field_cache_;
};

}  // namespace flarerig::sim
