// The static check's hard cases as sim pair descriptions with known truth (tests and the bench share them).
#pragma once
#include <string>
#include <vector>

#include "mocks/sim/sim_pair.h"

namespace flarerig::sim {

enum class HardCase {
  HeavyFlare,
  FewPhotons,
  RepetitiveTexture,
  OneTexturedRegion,
  OffCentreRotation,
  MovingObject,
  ExposureFlicker
};

const std::vector<HardCase>& all_hard_cases();
std::string hard_case_name(HardCase c);

struct HardCasePair {
  SimPairSpec spec;                 // spec.pose is the camera motion
  double true_dx = 0, true_dy = 0;  // translation at the frame centre (what the check reports as dx, dy)
  double true_rotation_deg = 0;
};

// One pair of case `c` whose camera translation at the frame centre is (dx, dy); seed varies the scene
// and the noise. Off-centre rotation adds a 0.005 deg turn about a point near the top-left corner
// (which moves the centre by the part that rotation adds).
HardCasePair hard_case_pair(HardCase c, double dx, double dy, std::uint64_t seed, cv::Size size = {512, 512});

}  // namespace flarerig::sim
