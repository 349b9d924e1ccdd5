# Hardening tests (docs/hardening.md): the bad-input catalogue through a real in-process server on a
# loopback channel, with a client process that is SIGKILLed mid-stream (vanishing_client), and the replay of
# every kept fuzz input against the normal (non-fuzz) build.
if(TARGET discern_server_lib AND TARGET discern_synth AND TARGET discern_server_test_protos)
  add_executable(hardening_vanishing_client vanishing_client.cc)
  target_include_directories(hardening_vanishing_client PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(hardening_vanishing_client PRIVATE discern::server_lib discern::synth GTest::gtest)

  discern_cc_test(NAME hardening_bad_input_test
    SRCS bad_input_catalogue_test.cc ${PROJECT_SOURCE_DIR}/tests/client/subprocess.cc
    DEPS discern::server_lib discern::synth discern_server_test_protos PkgConfig::HTTPLIB opencv_imgcodecs
    TIMEOUT 300)
  target_compile_definitions(hardening_bad_input_test
                             PRIVATE DISCERN_VANISHING_CLIENT="$<TARGET_FILE:hardening_vanishing_client>")
  add_dependencies(hardening_bad_input_test hardening_vanishing_client)
endif()

# The TSan step's canary (tsan_grpc_race.cc: deliberate races through gRPC callbacks that TSan must report). It
# serves discern's generated service, so its method handler is instrumented code as in discern-server. Built in
# every build (a TSan build links it with the same shims as every executable); run only by scripts/sanitize.sh tsan.
if(TARGET discern_proto)
  add_executable(tsan_grpc_race tsan_grpc_race.cc)
  target_link_libraries(tsan_grpc_race PRIVATE discern::proto gRPC::grpc++)
endif()
