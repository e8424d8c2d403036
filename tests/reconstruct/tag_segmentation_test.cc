#include "server/reconstruct/tag_segmentation.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <numbers>
#include <set>

#include "tests/reconstruct/synthetic_beams.h"

namespace kerf {
namespace {

// A tag of side 20 mm centred at `c` on a face with normal `n`.
TagQuad Tag(int id, const Eigen::Vector3d& c, const Eigen::Vector3d& n) {
  const Eigen::Vector3d x = n.unitOrthogonal(), y = n.cross(x);
  const double h = 0.01;
  TagQuad t;
  t.id = id;
  t.corners = {c - h * x + h * y, c + h * x + h * y, c + h * x - h * y, c - h * x - h * y};
  return t;
}

TEST(TagSegmentation, NormalFollowsTheCornerOrder) {
  const TagQuad t = Tag(1, Eigen::Vector3d(0.1, 0.2, 0.3), Eigen::Vector3d(0, 0, 1));
  EXPECT_LT((t.Normal() - Eigen::Vector3d(0, 0, 1)).norm(), 1e-12);
  EXPECT_LT((t.Centre() - Eigen::Vector3d(0.1, 0.2, 0.3)).norm(), 1e-12);
}

TEST(TagSegmentation, OneFacePerPlaneOfEachSyntheticBeam) {
  for (const auto& beam : testing::AllSyntheticBeams()) {
    SCOPED_TRACE(beam.name);
    const auto gt = testing::BuildGroundTruth(beam);
    for (const auto layout : {testing::TagLayout::kStripe, testing::TagLayout::kRing}) {
      testing::TagOptions to;
      to.layout = layout;
      const auto tags = testing::LayTags(beam, gt, to);
      TagSegmentation seg;
      ASSERT_TRUE(SegmentTags(TagSegmentationOptions(), tags, &seg).ok());
      // One plane per distinct face plane of the solid (the faces that
      // carry tags: here all of them).
      std::set<int> planes(gt.facet_plane.begin(), gt.facet_plane.end());
      EXPECT_EQ(seg.faces.size(), planes.size());
      for (const FacePlane& p : seg.faces) {
        EXPECT_LT(p.rms_distance, 0.0005);  // 0.2 mm noise
        // Matches one of the true planes: within 0.5 degrees (2.5 for faces
        // of one or two tags: 0.2 mm noise on a 20 mm tag tilts it ~1 degree),
        // and its tags' centroid within 0.5 mm of the true plane.
        Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
        for (int t : p.tags) centroid += tags[t].Centre();
        centroid /= static_cast<double>(p.tags.size());
        const double max_angle = (p.tags.size() >= 3 ? 0.5 : 2.5) * std::numbers::pi / 180;
        bool found = false;
        for (const auto& sp : beam.planes) {
          const Eigen::Vector3d n = sp.normal.normalized();
          const double d = sp.offset / sp.normal.norm();
          found |= std::abs(p.normal.dot(n)) > std::cos(max_angle) &&
                   std::abs(n.dot(centroid) - d) < 0.0005;
        }
        EXPECT_TRUE(found) << "plane n=" << p.normal.transpose() << " d=" << p.offset;
      }
      for (int f : seg.face_of_tag) EXPECT_GE(f, 0);
    }
  }
}

TEST(TagSegmentation, StepsStaySeparateAndDistantStripesMerge) {
  std::vector<TagQuad> tags;
  const Eigen::Vector3d up(0, 1, 0);
  // Two stripes on y = 0, 0.3 m apart (not connected), and one on a step 5 mm
  // lower.
  for (int i = 0; i < 5; ++i) tags.push_back(Tag(i, {0.03 * i, 0, 0}, up));
  for (int i = 0; i < 5; ++i) tags.push_back(Tag(10 + i, {0.42 + 0.03 * i, 0, 0}, up));
  for (int i = 0; i < 5; ++i) tags.push_back(Tag(20 + i, {0.2 + 0.03 * i, -0.005, 0.1}, up));
  TagSegmentation seg;
  ASSERT_TRUE(SegmentTags(TagSegmentationOptions(), tags, &seg).ok());
  ASSERT_EQ(seg.faces.size(), 2u);
  EXPECT_EQ(seg.faces[0].tags.size(), 10u);
  EXPECT_NEAR(seg.faces[0].offset, 0.0, 1e-12);
  EXPECT_NEAR(seg.faces[1].offset, -0.005, 1e-12);
  EXPECT_EQ(seg.face_of_tag[0], seg.face_of_tag[7]);   // the two stripes
  EXPECT_NE(seg.face_of_tag[0], seg.face_of_tag[12]);  // the step
}

TEST(TagSegmentation, PerpendicularTagsNeverShareAFace) {
  std::vector<TagQuad> tags = {Tag(1, {0, 0, 0}, {0, 1, 0}), Tag(2, {0.02, 0, 0}, {1, 0, 0})};
  TagSegmentation seg;
  ASSERT_TRUE(SegmentTags(TagSegmentationOptions(), tags, &seg).ok());
  EXPECT_EQ(seg.faces.size(), 2u);
}

TEST(TagSegmentation, BadOptionsAndCornersAreErrors) {
  TagSegmentationOptions o;
  o.normal_angle_deg = 0;
  TagSegmentation seg;
  Status s = SegmentTags(o, {}, &seg);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("normal_angle_deg"), std::string::npos);
  TagQuad bad = Tag(7, {0, 0, 0}, {0, 0, 1});
  bad.corners[1].y() = std::numeric_limits<double>::infinity();
  s = SegmentTags(TagSegmentationOptions(), {bad}, &seg);
  EXPECT_NE(s.message().find("tag 7"), std::string::npos) << s.message();
}

}  // namespace
}  // namespace kerf
