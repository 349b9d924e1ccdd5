// The crash test of the model store, for both back ends: a child process
// registers models in a loop and is killed with SIGKILL at random instants;
// after every kill the parent checks the store's integrity and that every
// registration the child acknowledged (reported on a pipe after Add returned)
// is present with exactly the content it wrote, and that nothing half-written
// is visible.

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <map>
#include <random>
#include <sstream>
#include <string>

#include "core/store/model_store.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"
#include "tests/core/store/store_backends.h"
#include "tests/core/store/store_test_util.h"
#include "tests/testing/status_matchers.h"

namespace discern::store {
namespace {

std::string Label(int round, int k) {
  return "r" + std::to_string(round) + "-k" + std::to_string(k);
}
uint64_t Seed(int round, int k) {
  return static_cast<uint64_t>(round) * 1000003u + k + 1;
}
int KeypointsOf(int k) { return 50 + (k * 37) % 400; }

// Runs in the forked child: registers models until killed; writes "k id\n"
// after each acknowledged Add.
[[noreturn]] void WriterChild(const std::string& path, int round, int fd) {
  absl::StatusOr<std::unique_ptr<ModelStore>> store = ModelStore::Open(path);
  if (!store.ok()) _exit(2);
  for (int k = 0; k < 100000; ++k) {
    absl::StatusOr<int64_t> id = (*store)->Add(SyntheticModel(
        Label(round, k), Seed(round, k), KeypointsOf(k), k % 2 == 0));
    if (!id.ok()) _exit(3);
    const std::string line =
        std::to_string(k) + " " + std::to_string(*id) + "\n";
    if (write(fd, line.data(), line.size()) !=
        static_cast<ssize_t>(line.size()))
      _exit(4);
  }
  _exit(0);
}

using ModelStoreDurability = StoreTest;

TEST_P(ModelStoreDurability, AcknowledgedModelsSurviveSigkillAtRandomInstants) {
  const std::string path = Location();
  { ASSERT_OK(ModelStore::Open(path).status()); }
  std::mt19937 rng(20260101);
  std::uniform_int_distribution<int> delay_us(2000, 300000);
  const int kRounds = postgres() ? 20 : 30;
  int total_acknowledged = 0, rounds_with_ack = 0;
  std::map<int64_t, std::pair<int, int>> all_acknowledged;  // id -> (round, k)
  for (int round = 0; round < kRounds; ++round) {
    int pipe_fds[2];
    ASSERT_EQ(pipe(pipe_fds), 0);
    const pid_t child = fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      close(pipe_fds[0]);
      WriterChild(path, round, pipe_fds[1]);
    }
    close(pipe_fds[1]);
    usleep(static_cast<useconds_t>(delay_us(rng)));
    ASSERT_EQ(kill(child, SIGKILL), 0);
    int wstatus = 0;
    ASSERT_EQ(waitpid(child, &wstatus, 0), child);
    ASSERT_TRUE(WIFSIGNALED(wstatus))
        << "the writer exited by itself with status " << WEXITSTATUS(wstatus)
        << " in round " << round;
    std::string acks;
    char buf[4096];
    for (ssize_t n; (n = read(pipe_fds[0], buf, sizeof(buf))) > 0;)
      acks.append(buf, static_cast<size_t>(n));
    close(pipe_fds[0]);

    // Complete lines only: each was written in one write() below PIPE_BUF, so
    // none is torn.
    std::istringstream in(acks);
    int k = 0;
    int64_t id = 0;
    int acknowledged = 0;
    while (in >> k >> id) {
      all_acknowledged[id] = {round, k};
      ++acknowledged;
    }
    total_acknowledged += acknowledged;
    if (acknowledged > 0) ++rounds_with_ack;

    ASSERT_OK_AND_ASSIGN(auto store, ModelStore::Open(path));
    ASSERT_OK_AND_ASSIGN(std::string check, store->IntegrityCheck());
    ASSERT_EQ(check, "ok") << "round " << round;
    for (const auto& [aid, rk] : all_acknowledged) {
      absl::StatusOr<recognition::ObjectModel> got = store->Get(aid);
      ASSERT_TRUE(got.ok())
          << "acknowledged id " << aid << " (round " << rk.first << ", k "
          << rk.second << ") lost after round " << round << ": "
          << got.status();
      std::string why;
      ASSERT_TRUE(SameContent(
          SyntheticModel(Label(rk.first, rk.second), Seed(rk.first, rk.second),
                         KeypointsOf(rk.second), rk.second % 2 == 0),
          *got, &why))
          << "id " << aid << ": " << why;
    }
    // A registration that committed but was not yet acknowledged may be there
    // too; it must be whole.
    ASSERT_OK_AND_ASSIGN(auto summaries, store->List());
    for (const ModelSummary& s : summaries) {
      ASSERT_OK(store->Get(s.id).status()) << "model " << s.id;
    }
  }
  printf(
      "durability: %d rounds, %d acknowledged registrations (%d rounds with at "
      "least one), all present\n",
      kRounds, total_acknowledged, rounds_with_ack);
  EXPECT_GE(rounds_with_ack, kRounds / 2)
      << "the writer rarely got to commit: the test proves little";
}

DISCERN_STORE_BACKENDS(ModelStoreDurability);

}  // namespace
}  // namespace discern::store
