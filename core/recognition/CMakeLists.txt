# Keypoint object recognition (SIFT, FLANN, Hough pose clustering, RANSAC); see docs/recognition.md.
discern_cc_library(NAME recognition
  SRCS sift_features.cc object_model.cc recognizer.cc
  HDRS sift_features.h object_model.h recognizer.h
  DEPS discern::common discern::geometry absl::status absl::statusor absl::strings absl::synchronization
       opencv_core opencv_imgproc
  PRIVATE_DEPS opencv_features2d opencv_flann opencv_calib3d)
