# Scoring and ranking benchmarks (ScoreRegionlets, RankRegionlets) on DiscoverStructures' regionlets, with the
# output digest that proves speed changes leave the results identical.
discern_cc_benchmark(NAME scoring_bench
  SRCS ${CMAKE_CURRENT_LIST_DIR}/scoring_bench.cc
  DEPS discern::eval discern::structure discern::scoring discern::regionlets discern::segmentation discern::synth discern::io)
