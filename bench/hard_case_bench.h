// Hard cases of the static check: verdict rates around the shift limit, bias and sigma calibration.
#pragma once
#include <string>

namespace flarerig::bench {

// `shifts` random sub-pixel translations per case, |t| uniform in [0.1, 0.4] px around the 0.25 px limit;
// `only_case` non-empty: only the cases whose name contains it.
void hard_case_bench(int shifts, const std::string& only_case = "");

}  // namespace flarerig::bench
