// The real engine behind the service's seams: camera/video/folder sources
// (server/core/image_source.h) as FrameSource, the marker tracker
// (server/tracking/tracker.h) as FrameTracker, and the per-beam store
// (mapstore/store/map_store.h) loaded into the service's catalogue. Kept in
// its own library (kerf_service_engine) so kerf_service and its tests do not
// depend on the engine layers; kerfd links both.
#pragma once

#include <memory>
#include <string>

#include "server/core/camera.h"
#include "server/service/beam_catalog.h"
#include "server/service/frame_source.h"

namespace kerf::service {

// Loads every beam's current version of a MapStore folder (mesh, tag ids,
// family, tag size) into `catalog`. Maps are loaded later, per tool, by
// StoreMapLoader.
Status LoadMapStore(const std::string& root, BeamCatalog* catalog);

// Frames from OpenImageSource(uri) (v4l2:, video files, image folders, and
// any registered scheme). The image travels in Frame::payload (cv::Mat).
// `preload`: decode a folder/video once, at the first Open(), and replay it
// from memory (also across reopens at its end), so that replaying 1280x720
// PNGs at camera rate measures Kerf rather than libpng.
std::unique_ptr<FrameSource> MakeImageFrameSource(const std::string& uri, double fps,
                                                  bool preload = false);

// Marker tracking against the beam maps of the store at `store_root`, with
// the tool's calibration and marker family. It always tracks the store's
// current version of the chosen beam. DetectTags() reports the tags in view
// (for "auto").
Status MakeImageTracker(const std::string& store_root, const Camera& camera,
                        const std::string& family, std::unique_ptr<FrameTracker>* tracker);

}  // namespace kerf::service
