// A capture session's pace (#13.3): flarerig's real engine (pipelined static check) on a simulated body
// with a real body's timing, against the camera's own time per shot and against a script of
// `gphoto2 --capture-image-and-download` + `flarerig check-static` per shot.
#pragma once

namespace flarerig::bench {

void engine_session_bench(bool quick);

}  // namespace flarerig::bench
