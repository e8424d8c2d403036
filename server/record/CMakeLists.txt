# Layer 3: recording and replaying sessions as ROS 2 bags (rosbag2's sqlite3
# storage, CDR messages; docs/formats.md). Serialization is Cyclone DDS's
# (the IDL's generated descriptors); storage is SQLite.
find_package(CycloneDDS 0.10 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
kerf_module(kerf_record
  PUBLIC_LIBS kerf_core kerf_service kerf_idl Threads::Threads
  PRIVATE_LIBS SQLite::SQLite3 yaml-cpp opencv_core opencv_imgproc opencv_imgcodecs)
