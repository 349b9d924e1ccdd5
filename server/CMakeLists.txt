# discern::server_lib (conversions, the service, config, metrics, the server) and the discern-server binary.
# The service links the pipeline (core), core/io for image decoding and the generated discern::proto.

if(NOT TARGET discern_pipeline)
  message(STATUS "discern-server needs discern::pipeline; not built in this tree")
  return()
endif()

discern_cc_library(NAME server_lib
  SRCS proto_conversions.cc status_conversions.cc worker_pool.cc metrics.cc logging.cc discern_service.cc
       server_config.cc server.cc result_size.cc request_path.cc model_sync.cc
  HDRS proto_conversions.h status_conversions.h worker_pool.h metrics.h logging.h discern_service.h
       server_config.h server.h result_size.h request_path.h model_sync.h
  DEPS discern::pipeline discern::proto discern::wire gRPC::grpc++ absl::status absl::statusor
       absl::synchronization absl::time nlohmann_json::nlohmann_json opencv_core
  PRIVATE_DEPS discern::io gRPC::grpc++_reflection absl::strings yaml-cpp PkgConfig::HTTPLIB opencv_imgproc)

add_executable(discern-server main.cc)
target_link_libraries(discern-server PRIVATE discern::server_lib absl::flags absl::flags_parse absl::flags_usage)
set_target_properties(discern-server PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
