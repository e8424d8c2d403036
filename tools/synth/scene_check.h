// The semantic limits of a scene: what the renderer can make in bounded
// memory and time. ParseScene's own checks are about syntax and meaning
// (a known face, positive sizes); these are about scale: a 1e9 m beam lays
// out 1e11 tags (std::length_error), a 200000 x 200000 camera needs 480 GB
// of rays (std::bad_alloc), `effects.chips: 1e9` draws a billion blobs per
// frame (a hang). Every limit is documented in docs/synth.md ("Limits") and
// far beyond any workshop: errors name the field and the limit.
#pragma once

#include <string>

#include "server/core/status.h"
#include "tools/synth/scene.h"

namespace kerf::synth {

struct SceneLimits {
  double max_beam_length = 20.0;          // metres (the longest glulam beams trucks carry)
  double max_beam_section = 2.0;          // metres, width and height
  double min_beam_dimension = 0.01;       // metres
  int max_image_side = 8192;              // camera width and height, pixels
  int64_t max_image_pixels = 36'000'000;  // width x height (8K is 35.4 MP)
  double min_tag_size = 0.002;            // metres
  double max_tag_size = 1.0;              // metres
  int max_frames = 100000;                // trajectory.frames
  double max_fps = 1000.0;
  double max_distance = 20.0;  // trajectory distances, metres
  int max_passes = 100;
  double max_jitter_scale = 100.0;  // trajectory.shake, vibration_scale
  int max_chips = 1000;             // effects.chips, per frame
  double max_exposure_s = 1.0;
  double max_noise_sigma = 255.0;
  double max_frame_readout_s = 1.0;  // rolling_shutter_line_s x camera height
  double max_move = 100.0;           // beam move translation, metres
};

// The first limit `scene` exceeds, named by its JSON field
// ("effects.chips: 1000000000 is more than 1000 per frame"); every number must
// also be finite. `where` prefixes the message (a file name, "scene 'drill'").
Status CheckScene(const Scene& scene, const std::string& where,
                  const SceneLimits& limits = SceneLimits());

}  // namespace kerf::synth
