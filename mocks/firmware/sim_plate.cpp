#include "mocks/firmware/sim_plate.h"

#include "drivers/plate/psfp_plate.h"
#include "mocks/firmware/psfp_firmware.h"

namespace flarerig::sim {
namespace {

// The real PSFP driver talking to a simulator it keeps alive.
class FirmwarePlate final : public Plate {
 public:
  explicit FirmwarePlate(std::shared_ptr<PsfpFirmware> fw) : fw_(std::move(fw)), plate_(fw_->pty_path()) {}
  Status open() override { return plate_.open(); }
  void close() override { plate_.close(); }
  Result<PlateInfo> info() override { return plate_.info(); }
  Status home() override { return plate_.home(); }
  Status move_to(double x, double y) override { return plate_.move_to(x, y); }
  Result<PlatePosition> position() override { return plate_.position(); }
  Status set_source(int index, double level) override { return plate_.set_source(index, level); }
  Status stop() override { return plate_.stop(); }
  void watch(const Interrupt* interrupt) override { plate_.watch(interrupt); }

 private:
  std::shared_ptr<PsfpFirmware> fw_;  // declared first: outlives the driver talking to it
  PsfpPlate plate_;
};

}  // namespace

Result<CoupledSimPlate> make_coupled_sim_plate(const PlateOptics& optics) {
  PsfpOptions o;
  o.model = "simplate";
  o.serial = "SIMPLATE1";
  o.cols = 4;
  o.rows = 3;
  o.pitch_mm = 20.0;
  auto fw = std::make_shared<PsfpFirmware>(o);
  if (!fw->start()) return fail(ErrorCode::Io, "cannot open a pseudo-terminal for the sim plate");
  CoupledSimPlate out;
  // The camera reads the firmware's own state: what the driver really made the plate do.
  out.sources = [fw, optics] {
    std::vector<optics::LightSource> lit;
    const auto [sx, sy] = fw->stage();
    const auto levels = fw->leds();
    const auto& po = fw->options();
    for (int i = 0; i < static_cast<int>(levels.size()); ++i) {
      if (levels[static_cast<size_t>(i)] <= 0) continue;
      const double mx = sx + (i % po.cols) * po.pitch_mm, my = sy + (i / po.cols) * po.pitch_mm;
      const double f = optics.flux_at_full * levels[static_cast<size_t>(i)] / 4095.0;
      lit.push_back({optics.origin_x_px + mx * optics.px_per_mm, optics.origin_y_px + my * optics.px_per_mm,
                     optics.radius_px, cv::Vec3d(f, f, f)});
    }
    return lit;
  };
  out.plate = std::make_unique<FirmwarePlate>(fw);
  return out;
}

Result<std::unique_ptr<Plate>> make_sim_plate() {
  PsfpOptions o;
  o.model = "simplate";
  o.serial = "SIMPLATE1";
  o.needs_home = false;  // a fresh sim per command line: do not make every CLI call home first
  auto fw = std::make_shared<PsfpFirmware>(o);
  if (!fw->start()) return fail(ErrorCode::Io, "cannot open a pseudo-terminal for the sim plate");
  return std::unique_ptr<Plate>(std::make_unique<FirmwarePlate>(std::move(fw)));
}

}  // namespace flarerig::sim
