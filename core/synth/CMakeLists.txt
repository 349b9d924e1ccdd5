# Seeded synthetic RGB-D scenes and sequences with exact ground truth (see docs/synthetic-scenes.md).
discern_cc_library(NAME synth
  SRCS scene_generator.cc sequence_generator.cc internal/scene_layout.cc
  HDRS scene_generator.h sequence_generator.h internal/scene_layout.h
  DEPS discern::common Eigen3::Eigen absl::status absl::statusor absl::strings opencv_core)
