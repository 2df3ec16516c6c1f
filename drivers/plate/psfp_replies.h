// The lines a PSFP 1 plate sends (docs/psfp-protocol.md), read into values: PsfpPlate acts on them, the
// unit tests and the fuzz target fuzz/psfp_reply_fuzz.cpp feed them any bytes. What is accepted is
// well-formed: finite numbers, a grid whose LED indices fit an int.
#pragma once
#include <optional>
#include <string>
#include <string_view>

#include "drivers/plate.h"

namespace flarerig {

// What one line is while a command waits for its reply.
enum class PsfpLineKind {
  Reply,  // OK..., POS ..., STAT ..., PSFP ...: the command's answer
  Error,  // ERR <code> <text>: the command's answer, refused
  Reset,  // EVT ... RESET: the plate restarted
  Event,  // any other EVT line: logged, skipped
  Noise,  // anything else (a garbled burst): skipped
};
struct PsfpLine {
  PsfpLineKind kind = PsfpLineKind::Noise;
  int err = 0;       // Error: the code (0 when it is not a number the protocol has)
  std::string text;  // Error: what follows "ERR "
};
PsfpLine classify_psfp_line(std::string_view line);

// The largest grid side accepted from ID?: LED indices (cols x rows) stay far inside an int.
inline constexpr int kPsfpMaxGridSide = 4096;

// "PSFP 1 <model> <serial> <cols>x<rows> <pitch_mm>": nullopt when it is not an identity line (no PSFP
// magic, no grid of 1..kPsfpMaxGridSide per side, a pitch that is not a finite number >= 0 when present).
// The version is returned as read: the driver refuses any but 1.
struct PsfpIdentity {
  int version = 0;
  std::string model, serial;
  int cols = 0, rows = 0;
  double pitch_mm = 0;
};
std::optional<PsfpIdentity> parse_psfp_id(std::string_view line);

// "POS <x_mm> <y_mm>" with finite numbers.
std::optional<PlatePosition> parse_psfp_position(std::string_view line);

}  // namespace flarerig
