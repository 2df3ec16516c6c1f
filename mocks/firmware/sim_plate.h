// The "sim" plate backend: a PSFP firmware simulator on a pty, driven by the real PsfpPlate driver, so
// --sim runs the same driver code and line protocol as a real plate.
#pragma once
#include <memory>

#include "drivers/plate.h"

namespace flarerig::sim {

Result<std::unique_ptr<Plate>> make_sim_plate();

}  // namespace flarerig::sim
