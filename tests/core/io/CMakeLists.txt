discern_cc_test(NAME io_test
  SRCS pcd_io_test.cc mosd_test.cc image_io_test.cc intrinsics_io_test.cc sequence_test.cc
  DEPS discern::io opencv_imgcodecs opencv_imgproc absl::strings absl::time)
