// Hard cases of the static check: verdict rates around the shift limit, bias and sigma calibration.
#pragma once

namespace flarerig::bench {

// `shifts` random sub-pixel translations per case, |t| uniform in [0.1, 0.4] px around the 0.25 px limit.
void hard_case_bench(int shifts);

}  // namespace flarerig::bench
