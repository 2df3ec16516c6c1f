#include "mocks/firmware/sim_plate.h"

#include "drivers/plate/psfp_plate.h"
#include "mocks/firmware/psfp_firmware.h"

namespace flarerig::sim {
namespace {

class SimPlate final : public Plate {
 public:
  SimPlate(std::unique_ptr<PsfpFirmware> fw) : fw_(std::move(fw)), plate_(fw_->pty_path()) {}
  Status open() override { return plate_.open(); }
  void close() override { plate_.close(); }
  Result<PlateInfo> info() override { return plate_.info(); }
  Status home() override { return plate_.home(); }
  Status move_to(double x, double y) override { return plate_.move_to(x, y); }
  Result<PlatePosition> position() override { return plate_.position(); }
  Status set_source(int index, double level) override { return plate_.set_source(index, level); }
  Status stop() override { return plate_.stop(); }

 private:
  std::unique_ptr<PsfpFirmware> fw_;  // declared first: outlives the driver talking to it
  PsfpPlate plate_;
};

}  // namespace

Result<std::unique_ptr<Plate>> make_sim_plate() {
  PsfpOptions o;
  o.model = "simplate";
  o.serial = "SIMPLATE1";
  o.needs_home = false;  // a fresh sim per command line: do not make every CLI call home first
  auto fw = std::make_unique<PsfpFirmware>(o);
  if (!fw->start()) return fail(ErrorCode::Io, "cannot open a pseudo-terminal for the sim plate");
  return std::unique_ptr<Plate>(std::make_unique<SimPlate>(std::move(fw)));
}

}  // namespace flarerig::sim
