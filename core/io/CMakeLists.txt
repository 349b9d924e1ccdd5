# discern::io — the only core library that reads files or bytes: PCD (through PCL, kept PRIVATE), mOSD scenes,
# colour/depth images (OpenCV imgcodecs; JPEG through libjpeg directly, so that corrupt data is an error), intrinsics files (OpenCV's YAML/XML formats read with yaml-cpp and
# tinyxml2, PCL grabber XML with tinyxml2, JSON with nlohmann_json), recorded sequences and robot recordings (MCAP with
# Debian's libzstd and liblz4 for its chunks, rosbag2 sqlite3 with libsqlite3; ROS 2 CDR and ROS 1 messages decoded
# here). See docs/io.md.

discern_cc_library(NAME io
  SRCS image_io.cc pcd_io.cc mosd.cc intrinsics_io.cc sequence.cc yaml_text.cc recording.cc rosbag2_sqlite.cc
       ros_messages.cc bag_sequence.cc mcap_writer.cc
  HDRS image_io.h pcd_io.h mosd.h intrinsics_io.h sequence.h yaml_text.h recording.h ros_messages.h mcap_writer.h
  DEPS discern::common absl::status absl::statusor opencv_core
  PRIVATE_DEPS absl::strings absl::str_format opencv_imgcodecs opencv_imgproc nlohmann_json::nlohmann_json
               yaml-cpp tinyxml2::tinyxml2 JPEG::JPEG PkgConfig::ZSTD PkgConfig::LZ4 ZLIB::ZLIB BZip2::BZip2 SQLite::SQLite3
               ${PCL_COMMON_LIBRARIES} ${PCL_IO_LIBRARIES})
target_include_directories(discern_io SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(discern_io PRIVATE ${PCL_DEFINITIONS})
