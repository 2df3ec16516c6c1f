// The capture loop on the PTP/IP camera simulator: flarerig's loop (one session, settings locked once,
// event-driven download, durable write + hash + catalogue, static check pipelined with the next capture)
// against a loop of `gphoto2 --capture-image-and-download`, with the per-shot time split.
#pragma once

namespace flarerig::bench {

void capture_loop_bench(bool quick);

}  // namespace flarerig::bench
