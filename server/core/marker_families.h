// The names of the marker families Kerf detects, as maps, scenes and
// configurations spell them: stag-hd11 ... stag-hd23 (odd), the AprilTag 3
// families (apriltag-36h11, apriltag-standard41h12, apriltag-standard52h13,
// apriltag-circle49h12) and OpenCV's ArUco dictionaries (aruco-4x4_50 ...
// aruco-apriltag_36h11). Layer 0, so files can be checked where the detectors
// are not linked (a map's family when it is read); tests/markers checks that
// every name here creates a detector.
#pragma once

#include <string>
#include <vector>

namespace kerf {

const std::vector<std::string>& KnownMarkerFamilies();
bool IsKnownMarkerFamily(const std::string& family);

}  // namespace kerf
