# The core libraries. Dependencies point one way (see docs/architecture.md); no target here links gRPC or
# protobuf, and PCL stays a PRIVATE dependency of the .cc files that use it.

discern_cc_library(NAME common
  SRCS common/camera_intrinsics.cc common/memory.cc common/parallel.cc common/point_cloud.cc common/rgbd_frame.cc
  DEPS Eigen3::Eigen absl::status absl::statusor absl::strings absl::time opencv_core opencv_imgproc)

discern_cc_library(NAME geometry
  SRCS geometry/range_projection.cc geometry/zbuffer.cc geometry/upsample.cc
  DEPS discern::common)

foreach(module io synth eval segmentation regionlets scoring structure planes objects recognition store pipeline)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
