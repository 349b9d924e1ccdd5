# discern::proto: the discern.v1 messages and gRPC stubs, generated once for every C++ user (server, client,
# tests). Generated headers are included as "discern/v1/<file>.pb.h" / "discern/v1/<file>.grpc.pb.h".
# Other languages generate their own stubs from the same files (${DISCERN_PROTO_DIR}), e.g.
#   python3 -m grpc_tools.protoc -I proto --python_out=OUT --grpc_python_out=OUT proto/discern/v1/*.proto

set(DISCERN_PROTO_DIR ${CMAKE_CURRENT_SOURCE_DIR} CACHE INTERNAL "Import root of the discern.v1 protos")
set(DISCERN_PROTO_FILES
    ${CMAKE_CURRENT_SOURCE_DIR}/discern/v1/frame.proto
    ${CMAKE_CURRENT_SOURCE_DIR}/discern/v1/scene.proto
    ${CMAKE_CURRENT_SOURCE_DIR}/discern/v1/discern_service.proto
    CACHE INTERNAL "The discern.v1 proto files")

set(discern_proto_out ${PROJECT_BINARY_DIR}/proto)
file(MAKE_DIRECTORY ${discern_proto_out})

add_library(discern_proto STATIC ${DISCERN_PROTO_FILES})
protobuf_generate(TARGET discern_proto LANGUAGE cpp
                  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
                  PROTOC_OUT_DIR ${discern_proto_out})
protobuf_generate(TARGET discern_proto LANGUAGE grpc
                  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
                  PLUGIN "protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>"
                  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
                  PROTOC_OUT_DIR ${discern_proto_out})
target_include_directories(discern_proto PUBLIC ${discern_proto_out})
target_link_libraries(discern_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
# Generated code is not ours to warn about.
target_compile_options(discern_proto PRIVATE -w)
add_library(discern::proto ALIAS discern_proto)

# discern::wire: the frame and result conversions both ends of the wire need (proto/wire_conversions.h). Links
# core/common and core/io only, so the client gets them without the pipeline and PCL.
discern_cc_library(NAME wire
  SRCS wire_conversions.cc
  HDRS wire_conversions.h
  DEPS discern::common discern::proto absl::status absl::statusor Eigen3::Eigen opencv_core
  PRIVATE_DEPS discern::io absl::strings opencv_imgproc)

# discern::foxglove_proto: the Foxglove message schemas (proto/foxglove, MIT, generated from @foxglove/schemas by
# scripts/generate_foxglove_protos.js) that the client's MCAP output writes.
file(GLOB discern_foxglove_protos ${CMAKE_CURRENT_SOURCE_DIR}/foxglove/*.proto)
add_library(discern_foxglove_proto STATIC ${discern_foxglove_protos})
protobuf_generate(TARGET discern_foxglove_proto LANGUAGE cpp
                  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}
                  PROTOC_OUT_DIR ${discern_proto_out})
target_include_directories(discern_foxglove_proto PUBLIC ${discern_proto_out})
target_link_libraries(discern_foxglove_proto PUBLIC protobuf::libprotobuf)
target_compile_options(discern_foxglove_proto PRIVATE -w)
add_library(discern::foxglove_proto ALIAS discern_foxglove_proto)
