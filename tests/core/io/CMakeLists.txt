discern_cc_test(NAME io_test
  SRCS pcd_io_test.cc mosd_test.cc image_io_test.cc intrinsics_io_test.cc sequence_test.cc recording_test.cc mcap_writer_test.cc
  DEPS discern::io opencv_imgcodecs opencv_imgproc absl::strings absl::time nlohmann_json::nlohmann_json)
# The independent writers of recording_test.cc (tests/node, packages installed by scripts/install_deps.sh).
target_compile_definitions(io_test PRIVATE DISCERN_NODE_TESTS_DIR="${PROJECT_SOURCE_DIR}/tests/node")
