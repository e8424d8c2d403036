// A short rendered mapping sweep (tools/synth's workshop-mapping scene on a
// 0.5 m beam, 640x360, 80 frames, two passes) with its ground-truth markers,
// rendered once per test process; and the reconstruction kerfd links. Shared
// by the mapping engine test and the live load test.
#pragma once

#include <gtest/gtest.h>

#include <memory>
#include <opencv2/core.hpp>
#include <vector>

#include "mapstore/beam_map.h"
#include "server/reconstruct/beam_reconstruction.h"
#include "server/reconstruct/reconstruct_io.h"
#include "server/service/frame_source.h"
#include "tools/synth/scene.h"
#include "tools/synth/scene_renderer.h"
#include "tools/synth/sequence.h"

namespace kerf::testing {

struct Sweep {
  Camera camera;
  std::string family;
  double tag_size = 0.0;
  std::vector<service::Frame> frames;
  std::vector<MapMarker> truth;
};

// Renders the sweep once for all tests.
inline const Sweep& RenderedSweep() {
  static const Sweep sweep = [] {
    Sweep s;
    synth::Scene scene;
    EXPECT_TRUE(synth::BuiltinScene("workshop-mapping", &scene).ok());
    scene.beam_size = Eigen::Vector3d(0.5, 0.14, 0.14);
    scene.camera = Camera::Pinhole(640, 360, 450, 450, 319.5, 179.5, {0.02, -0.01, 0, 0, 0});
    scene.trajectory.frames = 80;
    scene.trajectory.passes = 2;
    scene.effects.supersampling = 1;
    s.camera = scene.camera;
    s.family = scene.tags.family;
    s.tag_size = scene.tags.size;
    synth::SceneRenderer renderer;
    const Status init = renderer.Init(scene);
    EXPECT_TRUE(init.ok()) << init.message();
    for (const synth::PlacedTag& t : renderer.tags()) {
      MapMarker m;
      m.id = t.id;
      m.T_beam_marker = t.T_beam_marker;
      m.corners = MarkerCorners(t.T_beam_marker, t.size);
      s.truth.push_back(m);
    }
    const Status r = synth::RenderSequence(scene, {}, [&s](const synth::RenderedFrame& f) {
      service::Frame frame;
      frame.seq = s.frames.size();
      frame.exposure_time = f.gt.timestamp;
      frame.payload = std::make_shared<cv::Mat>(f.image.clone());
      s.frames.push_back(std::move(frame));
      return Status::Ok();
    });
    EXPECT_TRUE(r.ok()) << r.message();
    return s;
  }();
  return sweep;
}

// What kerfd would do with kerf_reconstruct linked: the mapped tags ->
// ReconstructBeam; the scene has no tags on the bottom face, so that side is
// inferred.
inline Status Reconstruct(const BeamMap& map, TriangleMesh* mesh, std::string* report_json) {
  std::vector<TagQuad> tags;
  for (const MapMarker& m : map.markers) tags.push_back(TagQuad{m.id, m.corners});
  BeamReconstructionOptions options;
  options.allow_inferred_sides = true;
  BeamReconstruction result;
  const Status s = ReconstructBeam(options, tags, &result);
  *report_json = ReconstructionReportJson(result, s, map.beam_id, tags.size());
  if (s.ok()) *mesh = result.mesh;
  return s;
}

}  // namespace kerf::testing
