// A session kind's cursor as the engine core carries it: the kind's own struct, held as a value the core
// cannot read. The core only persists it (to_json(), with the catalogue row) and hands it back to the kind
// that made it (as<Cursor>()): kinds read and write struct fields, never JSON keys.
#pragma once
#include <any>
#include <cstdlib>
#include <type_traits>
#include <utility>

#include <nlohmann/json.hpp>

namespace flarerig {

class DurableCursor {
 public:
  DurableCursor() = default;
  // Any cursor struct with `nlohmann::json to_json() const` (its persisted form, with a version).
  template <typename Cursor>
  requires(!std::is_same_v<std::decay_t<Cursor>, DurableCursor>)
      DurableCursor(Cursor cursor)  // NOLINT(google-explicit-constructor): a kind hands its struct over
      : value_(std::move(cursor)),
        to_json_([](const std::any& v) { return std::any_cast<const Cursor&>(v).to_json(); }) {}

  nlohmann::json to_json() const { return to_json_ ? to_json_(value_) : nlohmann::json::object(); }

  // The kind's struct back. Only the kind that made the cursor asks, with its own type: any other type is
  // a programming error, and the daemon stops rather than run on a cursor it misread.
  template <typename Cursor>
  const Cursor& as() const {
    const Cursor* c = std::any_cast<Cursor>(&value_);
    if (!c) std::abort();
    return *c;
  }
  template <typename Cursor>
  Cursor& as() {
    Cursor* c = std::any_cast<Cursor>(&value_);
    if (!c) std::abort();
    return *c;
  }

 private:
  std::any value_;
  nlohmann::json (*to_json_)(const std::any&) = nullptr;
};

}  // namespace flarerig
