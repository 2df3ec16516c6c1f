// PSF similarity analysis: speed against error for the crop radius and the number of HDR stops, and the
// whole-run analysis time against the time just to decode its frames.
#pragma once

namespace flarerig::bench {

void psf_bench();

}  // namespace flarerig::bench
