# Plane-based pipelines: the second paper's Hough + mean shift, and the PCL tabletop baseline.
discern_cc_library(NAME planes
  SRCS hough_mean_shift.cc tabletop.cc internal/frame_points.cc internal/hough.cc
       internal/mean_shift.cc
  HDRS plane_segmentation.h hough_mean_shift.h tabletop.h
  DEPS discern::common discern::geometry absl::status absl::statusor absl::strings opencv_core opencv_imgproc
  PRIVATE_DEPS ${PCL_COMMON_LIBRARIES} ${PCL_SEARCH_LIBRARIES} ${PCL_KDTREE_LIBRARIES} ${PCL_SAMPLE_CONSENSUS_LIBRARIES}
               ${PCL_SEGMENTATION_LIBRARIES} ${PCL_SURFACE_LIBRARIES} ${PCL_FILTERS_LIBRARIES})
target_include_directories(discern_planes SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(discern_planes PRIVATE ${PCL_DEFINITIONS})
