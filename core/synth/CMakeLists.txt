# Seeded synthetic RGB-D scenes and sequences with exact ground truth (see docs/synthetic-scenes.md).
discern_cc_library(NAME synth
  SRCS scene_generator.cc sequence_generator.cc clutter_generator.cc internal/scene_layout.cc
       internal/clutter_layout.cc internal/convex_distance.cc
  HDRS scene_generator.h sequence_generator.h clutter_generator.h internal/scene_layout.h
       internal/clutter_layout.h internal/convex_distance.h
  DEPS discern::common Eigen3::Eigen absl::status absl::statusor absl::strings opencv_core)
