#include "server/core/marker_families.h"

#include <algorithm>

namespace kerf {

const std::vector<std::string>& KnownMarkerFamilies() {
  static const std::vector<std::string> kFamilies = [] {
    std::vector<std::string> f;
    for (int hd = 11; hd <= 23; hd += 2) f.push_back("stag-hd" + std::to_string(hd));
    for (const char* a : {"36h11", "standard41h12", "standard52h13", "circle49h12"}) {
      f.push_back(std::string("apriltag-") + a);
    }
    for (int bits = 4; bits <= 7; ++bits) {
      for (int n : {50, 100, 250, 1000}) {
        f.push_back("aruco-" + std::to_string(bits) + "x" + std::to_string(bits) + "_" +
                    std::to_string(n));
      }
    }
    for (const char* a :
         {"original", "apriltag_16h5", "apriltag_25h9", "apriltag_36h10", "apriltag_36h11"}) {
      f.push_back(std::string("aruco-") + a);
    }
    return f;
  }();
  return kFamilies;
}

bool IsKnownMarkerFamily(const std::string& family) {
  const std::vector<std::string>& known = KnownMarkerFamilies();
  return std::find(known.begin(), known.end(), family) != known.end();
}

}  // namespace kerf
