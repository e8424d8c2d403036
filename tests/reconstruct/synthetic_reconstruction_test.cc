// Beams with known meshes (box, half-lap, cross-lap, notch, scarf) and tags
// laid on their faces in stripe and ring layouts with 0.2 mm corner noise:
// the reconstruction must be watertight, have the shape's faces, and be
// within E_r <= 0.5 mm of the true mesh.
#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "mapstore/map_file.h"
#include "server/reconstruct/beam_reconstruction.h"
#include "server/reconstruct/mesh_eval.h"
#include "server/reconstruct/reconstruct_io.h"
#include "tests/reconstruct/synthetic_beams.h"
#include "tests/support/test_env.h"

namespace kerf {
namespace {

using testing::AllSyntheticBeams;
using testing::BuildGroundTruth;
using testing::LayTags;
using testing::TagLayout;
using testing::TagOptions;

double ErMm(const TriangleMesh& est, const TriangleMesh& gt) {
  MeshEvalOptions o;
  o.samples = 20000;  // enough for the mean at 5 mm voxels; 100k is the CLI default
  MeshEvalResult r;
  EXPECT_TRUE(EvaluateMesh(o, est, gt, &r).ok());
  return r.er * 1e3;
}

class SyntheticBeams : public ::testing::TestWithParam<TagLayout> {};

TEST_P(SyntheticBeams, WatertightWithTheShapesFacesAndSubMillimetreError) {
  for (const auto& beam : AllSyntheticBeams()) {
    SCOPED_TRACE(beam.name);
    const auto gt = BuildGroundTruth(beam);
    ASSERT_FALSE(gt.mesh.triangles.empty());
    TagOptions to;
    to.layout = GetParam();
    const auto tags = LayTags(beam, gt, to);
    ASSERT_GT(tags.size(), 20u);

    BeamReconstruction r;
    Status s = ReconstructBeam(BeamReconstructionOptions(), tags, &r);
    ASSERT_TRUE(s.ok()) << s.message();
    EXPECT_TRUE(r.check.watertight()) << r.check.problem;
    EXPECT_EQ(static_cast<int>(r.faces.size()), gt.faces);
    EXPECT_EQ(r.inferred_faces, 0);
    const double er = ErMm(r.mesh, gt.mesh);
    std::printf("%-10s %zu tags: %zu faces (gt %d), E_r %.3f mm, volume %.6f vs %.6f, %.1f ms\n",
                beam.name.c_str(), tags.size(), r.faces.size(), gt.faces, er, r.check.volume,
                SignedVolume(gt.mesh), r.seconds * 1e3);
    EXPECT_LE(er, 0.5);
    // The mesh's box is the beam's box, to a millimetre.
    EXPECT_LT((r.check.bounding_box.min() - beam.min).cwiseAbs().maxCoeff(), 1e-3);
    EXPECT_LT((r.check.bounding_box.max() - beam.max).cwiseAbs().maxCoeff(), 1e-3);
  }
}

INSTANTIATE_TEST_SUITE_P(Layouts, SyntheticBeams,
                         ::testing::Values(TagLayout::kStripe, TagLayout::kRing),
                         [](const auto& info) {
                           return info.param == TagLayout::kStripe ? "Stripe" : "Ring";
                         });

// Without tags on the end faces the ends are closed at the outermost tag
// corner and reported as inferred.
TEST(SyntheticBeams, UntaggedEndsAreClosedAtTheTagExtentAndReported) {
  const auto beam = testing::BoxBeam();
  const auto gt = BuildGroundTruth(beam);
  TagOptions to;
  to.tag_ends = false;
  const auto tags = LayTags(beam, gt, to);
  BeamReconstruction r;
  Status s = ReconstructBeam(BeamReconstructionOptions(), tags, &r);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_TRUE(r.check.watertight());
  EXPECT_EQ(r.faces.size(), 6u);
  EXPECT_EQ(r.inferred_faces, 2);
  EXPECT_EQ(r.observed_faces, 4);
  // Along the beam the mesh spans exactly the tags.
  EXPECT_NEAR(r.check.bounding_box.min().x(), r.tag_bounding_box.min().x(), 2e-4);
  EXPECT_NEAR(r.check.bounding_box.max().x(), r.tag_bounding_box.max().x(), 2e-4);
  EXPECT_NEAR(r.check.bounding_box.sizes().y(), 0.10, 1e-3);
  EXPECT_NEAR(r.check.bounding_box.sizes().z(), 0.12, 1e-3);
}

TEST(SyntheticBeams, MissingSideFailsAndNamesIt) {
  const auto beam = testing::BoxBeam();
  const auto gt = BuildGroundTruth(beam);
  auto tags = LayTags(beam, gt, TagOptions());
  // Remove every tag on the bottom face (normal -y).
  std::erase_if(tags, [](const TagQuad& t) { return t.Normal().y() < -0.9; });
  BeamReconstruction r;
  Status s = ReconstructBeam(BeamReconstructionOptions(), tags, &r);
  ASSERT_FALSE(s.ok());
  EXPECT_TRUE(r.mesh.triangles.empty());
  EXPECT_NE(s.message().find("do not close the beam's section"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("section side"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("-1.000,"), std::string::npos) << s.message();
  // With the guess allowed, the side is closed at the outermost tag corner
  // and reported as inferred.
  BeamReconstructionOptions o;
  o.allow_inferred_sides = true;
  s = ReconstructBeam(o, tags, &r);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_TRUE(r.check.watertight());
  EXPECT_EQ(r.faces.size(), 6u);
  EXPECT_EQ(r.inferred_faces, 1);
  ASSERT_FALSE(r.warnings.empty());
  EXPECT_NE(r.warnings[0].find("a guess"), std::string::npos);
  EXPECT_NEAR(r.check.bounding_box.min().y(), r.tag_bounding_box.min().y(), 5e-4);
  EXPECT_LT(r.check.bounding_box.min().y(), 0.015);  // the end faces' lowest tags: 9 mm up
}

TEST(SyntheticBeams, MirroredFaceIsFlippedAndReported) {
  const auto beam = testing::BoxBeam();
  const auto gt = BuildGroundTruth(beam);
  auto tags = LayTags(beam, gt, TagOptions());
  int mirrored = 0;
  for (TagQuad& t : tags) {
    if (t.Normal().x() > 0.9) {  // the +x end: mirror the corner order (TL<->TR, BL<->BR)
      std::swap(t.corners[0], t.corners[1]);
      std::swap(t.corners[2], t.corners[3]);
      ++mirrored;
    }
  }
  ASSERT_GT(mirrored, 2);
  BeamReconstruction r;
  Status s = ReconstructBeam(BeamReconstructionOptions(), tags, &r);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(r.faces.size(), 6u);
  EXPECT_EQ(r.inferred_faces, 0);
  ASSERT_FALSE(r.warnings.empty());
  EXPECT_NE(r.warnings[0].find("point into the beam"), std::string::npos);
  EXPECT_LE(ErMm(r.mesh, gt.mesh), 0.5);
}

TEST(SyntheticBeams, TooFewTagsFail) {
  BeamReconstruction r;
  EXPECT_FALSE(ReconstructBeam(BeamReconstructionOptions(), {}, &r).ok());
  const auto beam = testing::BoxBeam();
  auto tags = LayTags(beam, BuildGroundTruth(beam), TagOptions());
  tags.resize(3);
  Status s = ReconstructBeam(BeamReconstructionOptions(), tags, &r);
  EXPECT_FALSE(s.ok());
}

}  // namespace
}  // namespace kerf

namespace kerf {
namespace {

// The command path reads Kerf maps too: the same tags through a .kmap give
// the same mesh.
TEST(SyntheticBeams, KerfMapInputGivesTheSameMesh) {
  const auto beam = testing::NotchBeam();
  const auto gt = BuildGroundTruth(beam);
  const auto tags = LayTags(beam, gt, TagOptions());
  BeamMap map;
  map.beam_id = "notch";
  map.tag_size = 0.020;
  for (const TagQuad& t : tags) {
    MapMarker m;
    m.id = t.id;
    m.corners = t.corners;
    m.T_beam_marker = MarkerPoseFromCorners(t.corners);  // a map's two copies agree
    map.markers.push_back(m);
  }
  const auto path = ::kerf::testing::TempDir() / "notch.kmap";
  Status s = WriteMapFile(path.string(), map);
  ASSERT_TRUE(s.ok()) << s.message();
  ReconstructFileRequest request;
  request.input = path.string();
  request.mesh_path = (::kerf::testing::TempDir() / "notch.obj").string();
  BeamReconstruction from_file, direct;
  s = ReconstructFile(request, &from_file);
  ASSERT_TRUE(s.ok()) << s.message();
  ASSERT_TRUE(ReconstructBeam(BeamReconstructionOptions(), tags, &direct).ok());
  EXPECT_EQ(from_file.mesh.triangles.size(), direct.mesh.triangles.size());
  EXPECT_NEAR(from_file.check.volume, direct.check.volume, 1e-12);
  EXPECT_TRUE(std::filesystem::exists(request.mesh_path));
}

// Degenerate tag sets fail with a message; they never crash or hang.
TEST(SyntheticBeams, DegenerateInputsFailCleanly) {
  const auto beam = testing::BoxBeam();
  const auto all = LayTags(beam, BuildGroundTruth(beam), TagOptions());
  // Only the top face: one plane.
  std::vector<TagQuad> top;
  for (const auto& t : all) {
    if (t.Normal().y() > 0.9) top.push_back(t);
  }
  BeamReconstruction r;
  Status s = ReconstructBeam(BeamReconstructionOptions(), top, &r);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("face planes"), std::string::npos) << s.message();
  // The same tag many times, and a tag with a NaN corner.
  std::vector<TagQuad> same(50, all[0]);
  EXPECT_FALSE(ReconstructBeam(BeamReconstructionOptions(), same, &r).ok());
  auto with_nan = all;
  with_nan[3].corners[2].x() = std::nan("");
  s = ReconstructBeam(BeamReconstructionOptions(), with_nan, &r);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("non-finite"), std::string::npos) << s.message();
  // Random tag soup: whatever comes out is either an error or a valid solid.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  for (int trial = 0; trial < 6; ++trial) {
    std::vector<TagQuad> soup;
    for (int i = 0; i < (trial % 2 ? 60 : 25); ++i) {
      TagQuad t;
      t.id = i;
      const Eigen::Vector3d c(u(rng), u(rng), u(rng));
      const Eigen::Vector3d a = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized() * 0.01;
      const Eigen::Vector3d b = a.unitOrthogonal() * 0.01;
      t.corners = {c - a + b, c + a + b, c + a - b, c - a - b};
      soup.push_back(t);
    }
    s = ReconstructBeam(BeamReconstructionOptions(), soup, &r);
    if (s.ok()) {
      EXPECT_TRUE(r.check.watertight());
    } else {
      EXPECT_FALSE(s.message().empty());
      EXPECT_TRUE(r.mesh.triangles.empty());
    }
  }
}

}  // namespace
}  // namespace kerf
