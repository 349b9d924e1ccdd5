# discern::client_lib (everything the sample client does, testable) and the discern-client executable.
# Needs the discern.v1 stubs and their conversions (discern::wire), core/io (readers, writers), core/synth
# (synthetic sequences and scenes) and core/eval (metrics). nlohmann_json writes the output contract; CLI11
# parses the flags (docs/client.md).
discern_cc_library(NAME client_lib
  SRCS frame_result.cc rle.cc label_image.cc result_json.cc overlay.cc progress.cc report.cc stats.cc
       proto_convert.cc discern_client.cc output_writer.cc frame_source.cc command_util.cc stream_command.cc
       eval_command.cc load_command.cc other_commands.cc foxglove_writer.cc
  HDRS frame_result.h rle.h label_image.h result_json.h overlay.h progress.h report.h stats.h proto_convert.h
       discern_client.h output_writer.h frame_source.h commands.h internal/command_util.h
       foxglove_writer.h
  DEPS discern::common discern::io discern::proto discern::foxglove_proto discern::wire absl::status absl::statusor absl::strings
       nlohmann_json::nlohmann_json opencv_core gRPC::grpc++
  PRIVATE_DEPS discern::synth discern::eval absl::str_format opencv_imgproc opencv_imgcodecs)

add_executable(discern-client main.cc)
target_link_libraries(discern-client PRIVATE discern::client_lib CLI11::CLI11)
set_target_properties(discern-client PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
