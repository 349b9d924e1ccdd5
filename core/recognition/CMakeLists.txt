# Keypoint object recognition (SIFT, FLANN, Hough pose clustering, RANSAC, PnP poses); see docs/recognition.md.
discern_cc_library(NAME recognition
  SRCS sift_features.cc object_model.cc pose_estimation.cc recognizer.cc
  HDRS sift_features.h object_model.h pose_estimation.h recognizer.h
  DEPS discern::common discern::geometry absl::status absl::statusor absl::strings absl::synchronization
       opencv_core opencv_imgproc
  PRIVATE_DEPS opencv_features2d opencv_flann opencv_calib3d)
