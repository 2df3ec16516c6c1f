// The one point-source plate interface: GRBL stages, PSFP plates, USB plates and the sim plate.
#pragma once
#include <string>

#include "drivers/core/error.h"
#include "drivers/core/interrupt.h"

namespace flarerig {

struct PlatePosition {
  double x_mm = 0;
  double y_mm = 0;
};

struct PlateInfo {
  std::string model;
  std::string serial;
  int led_columns = 1;
  int led_rows = 1;
  double led_pitch_mm = 0;
  bool can_move = true;
};

// home() and move_to() watch the interrupt (watch()): raised, the driver stops the stage (stop()) and
// returns ErrorCode::Interrupted; the position is then unknown until the next move.
class Plate : public Interruptible {
 public:
  virtual Status open() = 0;
  virtual void close() = 0;  // idempotent
  virtual Result<PlateInfo> info() = 0;
  virtual Status home() = 0;
  // Returns only once the plate reports it is idle at the target.
  virtual Status move_to(double x_mm, double y_mm) = 0;
  virtual Result<PlatePosition> position() = 0;
  // index < 0 means all sources; level 0..1 (0 = off).
  virtual Status set_source(int index, double level) = 0;
  virtual Status stop() = 0;
};

}  // namespace flarerig
