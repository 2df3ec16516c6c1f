// Ghost-free GT by multi-view fusion (issue #15 part 4): quality against the ghost-free truth and time
// per sequence, for V = 3 / 5 / 9 views and the median / trimmed-mean estimators, then one large run.
#pragma once

namespace flarerig::bench {

// `sequences` sim sequences (1024x683) per row; with_large: one sequence upscaled to 6000x4000.
void fusion_bench(int sequences, bool with_large);

}  // namespace flarerig::bench
