# discern::pipeline: the pure composition of the stages per request (see core/pipeline/pipeline.h).
# Each stage library is linked when its target exists in this build, and the pipeline offers what it links.

if(NOT TARGET discern_recognition OR NOT TARGET discern_store)
  message(STATUS "discern::pipeline needs discern::recognition and discern::store; not built in this tree")
  return()
endif()

set(discern_pipeline_deps discern::common discern::objects discern::recognition discern::store absl::status absl::statusor
    absl::strings absl::time opencv_core)
set(discern_pipeline_defs "")
if(TARGET discern_structure)
  list(APPEND discern_pipeline_deps discern::structure)
  list(APPEND discern_pipeline_defs DISCERN_PIPELINE_HAS_STRUCTURE=1)
endif()
if(TARGET discern_planes)
  list(APPEND discern_pipeline_deps discern::planes)
  list(APPEND discern_pipeline_defs DISCERN_PIPELINE_HAS_PLANES=1)
endif()

discern_cc_library(NAME pipeline
  SRCS pipeline.cc
  HDRS pipeline.h
  DEPS ${discern_pipeline_deps})
target_compile_definitions(discern_pipeline PRIVATE ${discern_pipeline_defs})
