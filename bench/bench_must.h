// A bench step that fails stops the bench with its error: a table never averages in work that did not happen.
#pragma once
#include <cstdio>
#include <cstdlib>
#include <utility>

#include "drivers/core/error.h"

namespace flarerig {

template <typename T>
T must(Result<T> r, const char* what) {
  if (!r) {
    std::fprintf(stderr, "flarerig_bench: %s: %s\n", what, r.error().describe().c_str());
    std::exit(1);
  }
  return std::move(*r);
}

inline void must(Status s, const char* what) {
  if (!s) {
    std::fprintf(stderr, "flarerig_bench: %s: %s\n", what, s.error().describe().c_str());
    std::exit(1);
  }
}

}  // namespace flarerig
