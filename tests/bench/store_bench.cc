// Registration in the model store (ModelStore::Add: one transaction, durable
// when it returns) on SQLite and on PostgreSQL over a Unix socket and over
// TCP on loopback, with a model of a typical registration's size (one view,
// 800 SIFT keypoints: 410 KB of descriptors). Reports p50 and p99 besides
// Google Benchmark's mean. The PostgreSQL server is started here (initdb in a
// temporary directory; fsync on), as the tests do.
//
//   build/tests/bench/store_bench --benchmark_filter=Postgres

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "benchmark/benchmark.h"
#include "core/store/model_store.h"
#include "tests/core/store/store_test_util.h"
#include "tests/testing/postgres_server.h"

namespace discern::store {
namespace {

discern::testing::PostgresServer* Postgres() {
  static std::string why;
  static std::unique_ptr<discern::testing::PostgresServer> pg = [] {
    auto server = discern::testing::PostgresServer::Start(&why);
    if (server == nullptr) std::fprintf(stderr, "no PostgreSQL: %s\n", why.c_str());
    return server;
  }();
  return pg.get();
}

const recognition::ObjectModel& Model() {
  static const recognition::ObjectModel m =
      SyntheticModel("bench", 7, 800, /*with_points=*/true);
  return m;
}

void RunAdds(benchmark::State& state, ModelStore& store) {
  std::vector<double> ms;
  int i = 0;
  for (auto _ : state) {
    recognition::ObjectModel m = Model();
    m.label = absl::StrCat("bench-", i++);
    const auto start = std::chrono::steady_clock::now();
    if (!store.Add(m).ok()) {
      state.SkipWithError("Add failed");
      return;
    }
    ms.push_back(std::chrono::duration<double, std::milli>(
                     std::chrono::steady_clock::now() - start)
                     .count());
  }
  std::sort(ms.begin(), ms.end());
  if (!ms.empty()) {
    state.counters["p50_ms"] = ms[ms.size() / 2];
    state.counters["p99_ms"] = ms[std::min(ms.size() - 1, ms.size() * 99 / 100)];
  }
}

void BM_AddSqlite(benchmark::State& state) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("discern_store_bench_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  {
    auto store = ModelStore::Open((dir / "models.db").string());
    if (!store.ok()) {
      state.SkipWithError(std::string(store.status().message()).c_str());
      return;
    }
    RunAdds(state, **store);
  }
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_AddSqlite)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(200);

void BM_AddPostgres(benchmark::State& state, bool tcp) {
  discern::testing::PostgresServer* pg = Postgres();
  if (pg == nullptr) {
    state.SkipWithError("PostgreSQL could not start");
    return;
  }
  static int db_counter = 0;
  const std::string db = absl::StrCat("bench_", ++db_counter);
  if (!pg->CreateDatabase(db).ok()) {
    state.SkipWithError("CREATE DATABASE failed");
    return;
  }
  auto store = ModelStore::Open(tcp ? pg->TcpUri(db) : pg->Uri(db));
  if (!store.ok()) {
    state.SkipWithError(std::string(store.status().message()).c_str());
    return;
  }
  RunAdds(state, **store);
}
BENCHMARK_CAPTURE(BM_AddPostgres, unix_socket, false)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(200);
BENCHMARK_CAPTURE(BM_AddPostgres, tcp_loopback, true)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(200);

}  // namespace
}  // namespace discern::store

BENCHMARK_MAIN();
