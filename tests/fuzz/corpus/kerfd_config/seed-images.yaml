store: maps
tools:
  - {tool_id: saw, source: frames, calibration: calib.yml, family: stag-hd11, tag_size: 0.02, beam: auto, queue: 2, preload: true}
  - {tool_id: replay, source: 'tum:a.tum', markers: [1, 2, 3], frames: 10}
  - {tool_id: scene, source: 'synthetic:builtin:drill', calibration: calib.yml}
  - {tool_id: cam, source: 'rtsp://10.0.0.2:554/stream1', calibration: calib.yml}
