# libFuzzer targets for every decoder of outside bytes (docs/hardening.md). With DISCERN_FUZZ=ON (set by
# scripts/sanitize.sh in build-asan, clang, -fsanitize=fuzzer-no-link,address,undefined for everything) each
# target is a libFuzzer binary fuzz_<name>, and fuzz_replay_<name> replays the inputs with it. In a normal build each is a replay binary that runs the seeds in
# corpus/<name>/ and every kept crash input in regressions/<name>/ as a ctest test (fuzz_replay_<name>).
option(DISCERN_FUZZ "Build the libFuzzer binaries (clang only) instead of the replay tests" OFF)

set(discern_fuzz_targets)
if(TARGET discern_io)
  list(APPEND discern_fuzz_targets "image=discern::io" "pcd=discern::io" "intrinsics=discern::io" "mcap=discern::io"
       "cdr=discern::io" "ros1bag=discern::io")
endif()
if(TARGET discern_server_lib)
  list(APPEND discern_fuzz_targets "frame_proto=discern::server_lib" "config=discern::server_lib"
       "analyze_request=discern::server_lib" "stream_request=discern::server_lib")
  if(TARGET discern_client_lib)
    list(APPEND discern_fuzz_targets "rle=discern::client_lib,discern::server_lib")
  endif()
endif()

foreach(entry ${discern_fuzz_targets})
  string(REGEX REPLACE "[=,]" ";" parts "${entry}")
  list(GET parts 0 name)
  list(SUBLIST parts 1 -1 deps)
  # analyze_request and stream_request are one source (request_fuzz.cc), the second with
  # DISCERN_REQUEST_FUZZ_STREAM=1.
  set(source ${name}_fuzz.cc)
  set(defines)
  if(name STREQUAL "analyze_request" OR name STREQUAL "stream_request")
    set(source request_fuzz.cc)
    if(name STREQUAL "stream_request")
      set(defines DISCERN_REQUEST_FUZZ_STREAM=1)
    endif()
  endif()
  if(DISCERN_FUZZ)
    add_executable(fuzz_${name} ${source})
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    set(target fuzz_${name})
    # The same replay, by the libFuzzer binary (given files it runs each once and exits), so that the sanitizer
    # suite of build-asan also runs every seed and kept crash input.
    file(GLOB replay_inputs ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}/* ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name}/*)
    if(replay_inputs)
      add_test(NAME fuzz_replay_${name} COMMAND ${target} ${replay_inputs})
      set_tests_properties(fuzz_replay_${name} PROPERTIES TIMEOUT 300 LABELS fuzz)
    endif()
  else()
    add_executable(fuzz_${name}_replay ${source} replay_main.cc)
    set(target fuzz_${name}_replay)
    add_test(NAME fuzz_replay_${name}
             COMMAND ${target} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
    set_tests_properties(fuzz_replay_${name} PROPERTIES TIMEOUT 120 LABELS fuzz)
  endif()
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${target} PRIVATE ${defines})
  target_link_libraries(${target} PRIVATE ${deps})
endforeach()

# The seed writer (scripts/fuzz.sh --seeds regenerates tests/fuzz/corpus from DISCERN_DATA_DIR).
if(NOT DISCERN_FUZZ AND TARGET discern_server_lib)
  add_executable(fuzz_make_seeds make_seeds.cc)
  target_include_directories(fuzz_make_seeds PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(fuzz_make_seeds PRIVATE discern::server_lib discern::io opencv_imgcodecs opencv_imgproc
                        nlohmann_json::nlohmann_json)
  # The mcap and cdr seeds come from tests/node's independent writer.
  target_compile_definitions(fuzz_make_seeds PRIVATE DISCERN_NODE_TESTS_DIR="${PROJECT_SOURCE_DIR}/tests/node")
endif()
