// Tags on joint faces (TagSpec::joint_faces): where the layout puts them,
// checked against the beam's ground-truth mesh (CGAL corefinement), and that
// the renderer draws them where the ground truth says (STag detector).
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <numbers>
#include <set>

#include "server/markers/marker_detector.h"
#include "tools/synth/scene.h"
#include "tools/synth/scene_renderer.h"
#include "tools/synth/tag_layout.h"

namespace kerf::synth {
namespace {

// True when p lies on a triangle of `mesh` whose outward normal is n.
bool OnMeshFace(const TriangleMesh& mesh, const Eigen::Vector3d& p, const Eigen::Vector3d& n) {
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d &a = mesh.vertices[t[0]], &b = mesh.vertices[t[1]],
                          &c = mesh.vertices[t[2]];
    const Eigen::Vector3d tn = (b - a).cross(c - a).normalized();
    if (tn.dot(n) < 1 - 1e-9 || std::abs(tn.dot(p - a)) > 1e-9) continue;
    // Barycentric inside test (edges included).
    const double area = (b - a).cross(c - a).dot(tn);
    const double u = (c - b).cross(p - b).dot(tn) / area, v = (a - c).cross(p - c).dot(tn) / area;
    if (u >= -1e-9 && v >= -1e-9 && u + v <= 1 + 1e-9) return true;
  }
  return false;
}

TEST(JointFaceTags, OffByDefaultAndExistingLayoutsUnchanged) {
  Scene scene;
  ASSERT_TRUE(BuiltinScene("joints-mapping", &scene).ok());
  EXPECT_FALSE(scene.tags.joint_faces);
  std::vector<PlacedTag> tags;
  ASSERT_TRUE(LayoutTags(scene, &tags).ok());
  for (const PlacedTag& t : tags) EXPECT_LT(t.face, kNumBoxFaces) << t.id;
  // Three stripes of 39 tiles (1 m, 10 mm end margins), cut tags included.
  EXPECT_EQ(tags.size(), 3u * 39u);
}

TEST(JointFaceTags, EveryStickerLiesOnTheCutBeamsSurface) {
  Scene scene;
  ASSERT_TRUE(BuiltinScene("workshop-joint-mapping", &scene).ok());
  SceneRenderer renderer;
  ASSERT_TRUE(renderer.Init(scene).ok());
  TriangleMesh gt;
  ASSERT_TRUE(renderer.solid().Mesh(0, &gt).ok());
  std::set<int> ids;
  std::map<int, int> per_face;
  int previous = -1;
  for (const PlacedTag& t : renderer.tags()) {
    EXPECT_TRUE(ids.insert(t.id).second) << "duplicate id " << t.id;
    EXPECT_EQ(t.id, previous + 1);  // consecutive from first_id 0
    previous = t.id;
    ++per_face[t.face];
    // The whole sticker (paper) on one face of the ground-truth solid.
    const Eigen::Vector3d n = t.T_beam_marker.rotation().col(2);
    for (double u : {-0.5, 0.0, 0.5}) {
      for (double v : {-0.5, 0.0, 0.5}) {
        const Eigen::Vector3d p =
            t.T_beam_marker * Eigen::Vector3d(u * t.paper_along, v * t.paper_across, 0);
        EXPECT_TRUE(OnMeshFace(gt, p, n)) << "tag " << t.id << " face " << t.face;
      }
    }
  }
  // Cross-lap (cut 0, 140 x 140 mm floor, 70 mm walls) and half-lap (cut 1,
  // 160 x 140 mm floor, one wall): 25 mm tiles with 3 mm margins.
  EXPECT_EQ(per_face[kNumBoxFaces + 5], 25);      // cross-lap floor (its box's -z)
  EXPECT_EQ(per_face[kNumBoxFaces + 0], 10);      // cross-lap wall at its box's +x (faces -x)
  EXPECT_EQ(per_face[kNumBoxFaces + 1], 10);      // ... and at its -x (faces +x)
  EXPECT_EQ(per_face[kNumBoxFaces + 6 + 5], 30);  // half-lap floor
  EXPECT_EQ(per_face[kNumBoxFaces + 6 + 1], 10);  // half-lap wall (faces +x)
  EXPECT_EQ(per_face[kNumBoxFaces + 6 + 0], 0);   // its box's +x lies past the beam's end
  // The same layout twice: deterministic.
  std::vector<PlacedTag> again;
  ASSERT_TRUE(LayoutTags(scene, &again).ok());
  ASSERT_EQ(again.size(), renderer.tags().size());
  for (size_t i = 0; i < again.size(); ++i) {
    EXPECT_EQ(again[i].id, renderer.tags()[i].id);
    EXPECT_TRUE(again[i].T_beam_marker.isApprox(renderer.tags()[i].T_beam_marker, 0.0));
  }
  // Drill and saw scenes: the same beam, joints and tags.
  for (const char* name : {"workshop-joint-drill", "workshop-joint-saw"}) {
    Scene other;
    ASSERT_TRUE(BuiltinScene(name, &other).ok());
    std::vector<PlacedTag> tags;
    ASSERT_TRUE(LayoutTags(other, &tags).ok());
    ASSERT_EQ(tags.size(), again.size()) << name;
    for (size_t i = 0; i < tags.size(); ++i) {
      EXPECT_EQ(tags[i].id, again[i].id);
      EXPECT_TRUE(tags[i].T_beam_marker.isApprox(again[i].T_beam_marker, 0.0)) << name;
    }
    EXPECT_EQ(other.beam_size, scene.beam_size);
    EXPECT_EQ(other.joints.size(), scene.joints.size());
  }
}

// A view of the half-lap: its floor and wall tags are detected where the
// ground truth puts them.
TEST(JointFaceTags, RenderedJointTagsAreDetectedAtTheirGroundTruthCorners) {
  Scene scene;
  ASSERT_TRUE(BuiltinScene("workshop-joint-mapping", &scene).ok());
  // A still camera beyond the +x end, 30 cm from the top face's plane,
  // looking back down at the half-lap's floor and wall.
  scene.trajectory.type = "fabrication";
  scene.trajectory.vibration = "none";
  scene.trajectory.face = "top";
  scene.trajectory.x = 0.40;
  scene.trajectory.tilt_deg = -25;
  SceneRenderer renderer;
  ASSERT_TRUE(renderer.Init(scene).ok());
  std::map<int, const PlacedTag*> placed;
  for (const PlacedTag& t : renderer.tags()) placed[t.id] = &t;
  RenderedFrame frame;
  ASSERT_TRUE(renderer.Render(0, &frame).ok());
  MarkerDetectorOptions options;
  std::unique_ptr<MarkerDetector> detector;
  ASSERT_TRUE(CreateMarkerDetector(options, &detector).ok());
  std::map<int, MarkerDetection> found;
  for (const MarkerDetection& d : detector->Detect(frame.image)) found[d.id] = d;
  int checked = 0;
  for (const TagGroundTruth& t : frame.gt.tags) {
    const PlacedTag& tag = *placed[t.id];
    if (tag.face < kNumBoxFaces || t.visible_fraction < 1.0 || !t.corners_in_image) continue;
    // Only tags seen large and not too obliquely are promised a detection.
    double side = 1e9;
    for (int k = 0; k < 4; ++k)
      side = std::min(side, (t.corners[k] - t.corners[(k + 1) % 4]).norm());
    const Eigen::Vector3d to_camera =
        (frame.gt.T_beam_camera.translation() - tag.T_beam_marker.translation()).normalized();
    const double angle_deg =
        std::acos(to_camera.dot(tag.T_beam_marker.rotation().col(2))) * 180 / std::numbers::pi;
    if (side < 15 || angle_deg > 60) continue;
    auto it = found.find(t.id);
    EXPECT_NE(it, found.end()) << "joint-face tag " << t.id << " (" << side << " px, " << angle_deg
                               << " deg) not detected";
    if (it == found.end()) continue;
    for (int k = 0; k < 4; ++k) EXPECT_LT((it->second.corners[k] - t.corners[k]).norm(), 0.5);
    ++checked;
  }
  EXPECT_GE(checked, 30);  // 40 joint-face tags in view: 30 floor, 10 wall
}

}  // namespace
}  // namespace kerf::synth
