# Server tests: conversions (unit), the service end to end over loopback channels (in-process server), the
# discern-server binary (port 0, SIGTERM during streaming), and a foreign Python grpcio client with TLS, mutual
# TLS and token auth.
if(NOT TARGET discern_server_lib OR NOT TARGET discern_synth)
  return()
endif()

discern_cc_test(NAME server_proto_conversions_test
  SRCS proto_conversions_test.cc
  DEPS discern::server_lib discern::synth discern::io
  TIMEOUT 120 LABELS server)

# Client stubs of the standard health protocol (Debian ships only its server side). Reflection's messages are
# compiled into libgrpc++_reflection, so the test reaches reflection through that library's descriptors.
set(discern_test_protos ${CMAKE_CURRENT_SOURCE_DIR}/protos/grpc/health/v1/health.proto)
set(discern_test_proto_out ${CMAKE_CURRENT_BINARY_DIR}/protos)
file(MAKE_DIRECTORY ${discern_test_proto_out})
add_library(discern_server_test_protos STATIC ${discern_test_protos})
protobuf_generate(TARGET discern_server_test_protos LANGUAGE cpp
                  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}/protos PROTOC_OUT_DIR ${discern_test_proto_out})
protobuf_generate(TARGET discern_server_test_protos LANGUAGE grpc GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
                  PLUGIN "protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>"
                  IMPORT_DIRS ${CMAKE_CURRENT_SOURCE_DIR}/protos PROTOC_OUT_DIR ${discern_test_proto_out})
# protobuf_generate names the outputs by their path below this folder: "protos/grpc/health/v1/health.pb.h".
target_include_directories(discern_server_test_protos PUBLIC ${discern_test_proto_out})
target_link_libraries(discern_server_test_protos PUBLIC protobuf::libprotobuf gRPC::grpc++)
target_compile_options(discern_server_test_protos PRIVATE -w)

discern_cc_test(NAME server_result_size_test
  SRCS result_size_test.cc
  DEPS discern::server_lib
  TIMEOUT 60 LABELS server)

discern_cc_test(NAME server_config_test
  SRCS server_config_test.cc
  DEPS discern::server_lib discern::synth
  TIMEOUT 60 LABELS server)

discern_cc_test(NAME server_request_path_test
  SRCS request_path_test.cc
  DEPS discern::server_lib discern::synth
  TIMEOUT 120 LABELS server)

discern_cc_test(NAME server_service_test
  SRCS service_test.cc
  DEPS discern::server_lib discern::synth discern_server_test_protos PkgConfig::HTTPLIB gRPC::grpc++_reflection
  TIMEOUT 240 LABELS server)

discern_cc_test(NAME server_binary_test
  SRCS server_binary_test.cc
  DEPS discern::server_lib discern::synth discern::io
  TIMEOUT 240 LABELS server)
target_compile_definitions(server_binary_test PRIVATE DISCERN_SERVER_BINARY="$<TARGET_FILE:discern-server>")
add_dependencies(server_binary_test discern-server)

# The foreign client: a Python interpreter that has grpcio and grpc_tools (Debian: python3-grpcio,
# python3-grpc-tools), and openssl for the throwaway certificates.
find_program(DISCERN_OPENSSL openssl)
set(DISCERN_GRPC_PYTHON "")
foreach(candidate /usr/bin/python3 python3)
  if(NOT DISCERN_GRPC_PYTHON)
    find_program(discern_python_candidate NAMES ${candidate} NO_CACHE)
    if(discern_python_candidate)
      execute_process(COMMAND ${discern_python_candidate} -c "import grpc, grpc_tools.protoc"
                      RESULT_VARIABLE discern_python_ok OUTPUT_QUIET ERROR_QUIET)
      if(discern_python_ok EQUAL 0)
        set(DISCERN_GRPC_PYTHON ${discern_python_candidate})
      endif()
    endif()
    unset(discern_python_candidate)
  endif()
endforeach()
if(DISCERN_GRPC_PYTHON AND DISCERN_OPENSSL)
  add_test(NAME server_python_client_test
           COMMAND ${DISCERN_GRPC_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/python_client_test.py
                   $<TARGET_FILE:discern-server> ${PROJECT_SOURCE_DIR}/proto ${CMAKE_CURRENT_SOURCE_DIR}/protos
                   ${CMAKE_CURRENT_BINARY_DIR}/python_client)
  set_tests_properties(server_python_client_test PROPERTIES TIMEOUT 120 LABELS server)
  # Hostile clients (a REAL_TIME flood of over-long ids, a cloud of identical points, PNG bombs, idle streams)
  # for 60 s beside a well-behaved stream whose latency it measures: run alone, ~80 s (docs/hardening.md).
  add_test(NAME server_hostile_client_test
           COMMAND ${DISCERN_GRPC_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/hostile_client_test.py
                   $<TARGET_FILE:discern-server> ${PROJECT_SOURCE_DIR}/proto ${CMAKE_CURRENT_SOURCE_DIR}/protos
                   ${CMAKE_CURRENT_BINARY_DIR}/hostile_client)
  set_tests_properties(server_hostile_client_test PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE LABELS server)
else()
  message(STATUS "server_python_client_test, server_hostile_client_test skipped: no python3 with grpcio + grpc_tools, or no openssl")
endif()

# The foreign Node client written from the .proto alone (tests/node/client_from_proto.js: @grpc/grpc-js and
# @grpc/proto-loader as tests/node/package-lock.json pins them). node is looked up when the test runs; without
# it, or without the npm packages, the test says so and is skipped (exit 77).
add_test(NAME server_node_client_test
         COMMAND ${PROJECT_SOURCE_DIR}/tests/node/run_with_node.sh ${PROJECT_SOURCE_DIR}/tests/node/client_from_proto.js
                 $<TARGET_FILE:discern-server> ${PROJECT_SOURCE_DIR}/proto ${CMAKE_CURRENT_SOURCE_DIR}/protos)
set_tests_properties(server_node_client_test PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77 LABELS server)
