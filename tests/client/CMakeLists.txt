# The sample client's tests: unit tests of the library, and end-to-end tests that run discern-client against
# discern-server processes on loopback (only when the server target exists in this build).
discern_cc_test(NAME client_test
  SRCS rle_test.cc outputs_test.cc proto_convert_test.cc
  DEPS discern::client_lib discern::io)

if(TARGET discern-server)
  discern_cc_test(NAME client_e2e_test
    SRCS client_e2e_test.cc subprocess.cc
    DEPS discern::client_lib discern::io PkgConfig::HTTPLIB
    TIMEOUT 300)
  target_compile_definitions(client_e2e_test PRIVATE DISCERN_CLIENT_BIN="$<TARGET_FILE:discern-client>"
                                                     DISCERN_SERVER_BIN="$<TARGET_FILE:discern-server>"
                                                     DISCERN_NODE_TESTS_DIR="${PROJECT_SOURCE_DIR}/tests/node")
  add_dependencies(client_e2e_test discern-client discern-server)
endif()
