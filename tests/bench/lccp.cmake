# PCL's LCCP (supervoxels + LCCPSegmentation) as a baseline for structure discovery, in tests only: its speed
# beside DiscoverStructures' (lccp_bench, docs/performance.md) and its quality under core/eval (lccp_eval,
# docs/structure-discovery.md).
add_library(discern_lccp_baseline STATIC ${CMAKE_CURRENT_LIST_DIR}/lccp_baseline.cc)
target_include_directories(discern_lccp_baseline PUBLIC ${PROJECT_SOURCE_DIR})
target_include_directories(discern_lccp_baseline SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(discern_lccp_baseline PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(discern_lccp_baseline PUBLIC discern::regionlets
                      PRIVATE ${PCL_COMMON_LIBRARIES} ${PCL_SEGMENTATION_LIBRARIES} ${PCL_OCTREE_LIBRARIES})
discern_cc_benchmark(NAME lccp_bench
  SRCS ${CMAKE_CURRENT_LIST_DIR}/lccp_bench.cc
  DEPS discern_lccp_baseline discern::eval discern::structure discern::regionlets discern::segmentation discern::synth discern::io)
add_executable(lccp_eval ${CMAKE_CURRENT_LIST_DIR}/lccp_eval_main.cc)
target_link_libraries(lccp_eval PRIVATE discern_lccp_baseline discern::eval discern::io discern::synth)
# Three learn scenes (one every fifteen) scored with LCCP: sane figures, or skipped without DISCERN_DATA_DIR.
add_test(NAME lccp_eval_learn_sample COMMAND lccp_eval --mosd-step=15 --simple=0 --clutter=0 --check)
set_tests_properties(lccp_eval_learn_sample PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
