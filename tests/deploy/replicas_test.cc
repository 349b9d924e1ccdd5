// Replicas that agree (docs/deploy.md, "How replicas share object models"):
// discern-server processes on one model store see each other's registrations
// and deletions within a second, whichever back end (SQLite: three servers on
// one file, as the single-node Kubernetes layout runs them; PostgreSQL: three
// servers on one database on a real server the test starts), and the faults an
// operator meets with PostgreSQL: the database stopped while streams run, a
// server killed with SIGKILL while registering, two replicas registering one
// label at once, a database restored from an older backup.

#include <signal.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/time/clock.h"
#include "core/store/model_store.h"
#include "gmock/gmock.h"
#include "grpcpp/create_channel.h"
#include "gtest/gtest.h"
#include "httplib.h"
#include "tests/core/store/store_test_util.h"
#include "tests/server/server_test_util.h"
#include "tests/testing/postgres_server.h"
#include "tests/testing/sanitizers.h"
#include "tests/testing/server_process.h"
#include "tests/testing/status_matchers.h"

#ifndef DISCERN_SERVER_BINARY
#error "DISCERN_SERVER_BINARY must name the discern-server executable"
#endif

namespace discern::server {
namespace {

using ::discern::testing::PostgresServer;
using ::discern::testing::ServerProcess;

constexpr double kSlowdown = ::discern::testing::kSanitizerSlowdown;

enum class Backend { kSqlite, kPostgres };

std::string BackendName(const ::testing::TestParamInfo<Backend>& info) {
  return info.param == Backend::kSqlite ? "Sqlite" : "Postgres";
}

std::unique_ptr<v1::Discern::Stub> Connect(const std::string& address) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(64 << 20);
  args.SetMaxSendMessageSize(64 << 20);
  return v1::Discern::NewStub(grpc::CreateCustomChannel(
      address, grpc::InsecureChannelCredentials(), args));
}

// One discern-server process with its stub.
struct Replica {
  std::unique_ptr<ServerProcess> process;
  std::string address;
  std::string metrics_address;
  std::unique_ptr<v1::Discern::Stub> stub;
};

// The frames: a synthetic scene whose colour image is registered as a model,
// and the same frame sent for analysis (recognition on the whole image).
const std::vector<v1::Frame>& Frames() {
  static const std::vector<v1::Frame> frames =
      server::testing::SyntheticFrames(2, 1.0, 77);
  return frames;
}

v1::AnalyzeOptions RecognitionOptions() {
  v1::AnalyzeOptions o = server::testing::TabletopOptions();
  (*o.mutable_parameters())["recognition.use_candidate_regions"] = 0;
  o.mutable_recognition()->set_value(true);
  return o;
}

grpc::Status Register(v1::Discern::Stub* stub, const std::string& label,
                      int64_t* id = nullptr, int frame = 0) {
  v1::RegisterObjectRequest request;
  request.set_label(label);
  *request.add_images()->mutable_image() = Frames()[frame].color();
  v1::RegisterObjectResponse response;
  grpc::ClientContext context;
  context.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::seconds(static_cast<int>(60 * kSlowdown)));
  const grpc::Status s = stub->RegisterObject(&context, request, &response);
  if (s.ok() && id != nullptr) *id = response.model().model_id();
  return s;
}

grpc::Status Delete(v1::Discern::Stub* stub, int64_t id) {
  v1::DeleteObjectRequest request;
  request.set_model_id(id);
  v1::DeleteObjectResponse response;
  grpc::ClientContext context;
  return stub->DeleteObject(&context, request, &response);
}

// The labels detected in frame 0 analysed by `stub` (an error fails the test).
std::set<std::string> Detected(v1::Discern::Stub* stub) {
  v1::AnalyzeRequest request;
  *request.mutable_frame() = Frames()[0];
  *request.mutable_options() = RecognitionOptions();
  v1::AnalyzeResponse response;
  grpc::ClientContext context;
  const grpc::Status s = stub->Analyze(&context, request, &response);
  EXPECT_TRUE(s.ok()) << s.error_message();
  std::set<std::string> out;
  for (const v1::Detection& d : response.result().detections())
    out.insert(d.label());
  return out;
}

v1::GetServerInfoResponse Info(v1::Discern::Stub* stub) {
  v1::GetServerInfoResponse info;
  grpc::ClientContext context;
  const grpc::Status s = stub->GetServerInfo(&context, {}, &info);
  EXPECT_TRUE(s.ok()) << s.error_message();
  return info;
}

std::set<std::string> Listed(v1::Discern::Stub* stub) {
  v1::ListObjectsResponse list;
  grpc::ClientContext context;
  const grpc::Status s = stub->ListObjects(&context, {}, &list);
  EXPECT_TRUE(s.ok()) << s.error_message();
  std::set<std::string> out;
  for (const v1::ObjectModel& m : list.models()) out.insert(m.label());
  return out;
}

// A metric's value from the replica's /metrics ("" when absent).
std::string MetricValue(const std::string& metrics_address,
                        const std::string& name) {
  const size_t colon = metrics_address.rfind(':');
  httplib::Client client(metrics_address.substr(0, colon),
                         std::stoi(metrics_address.substr(colon + 1)));
  httplib::Result r = client.Get("/metrics");
  if (!r || r->status != 200) return "";
  std::istringstream in(r->body);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(name + " ", 0) == 0) return line.substr(name.size() + 1);
  }
  return "";
}

double Percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p * v.size()))];
}

class ReplicasTest : public ::testing::TestWithParam<Backend> {
 protected:
  void SetUp() override {
    std::string name =
        ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::replace(name.begin(), name.end(), '/', '_');
    dir_ = server::testing::TempDir("replicas_" + name);
    if (GetParam() == Backend::kSqlite) {
      location_ = dir_ + "/models.db";
      return;
    }
    std::string why;
    pg_ = PostgresServer::Start(&why);
    if (pg_ == nullptr) DISCERN_SKIP_OR_FAIL_WITHOUT_POSTGRES(why);
    ASSERT_TRUE(pg_->CreateDatabase("discern").ok());
    location_ = pg_->Uri("discern");
  }

  // Starts replicas until there are `n`; fails the test when one does not
  // start.
  void StartReplicas(int n) {
    while (static_cast<int>(replicas_.size()) < n) {
      const int i = static_cast<int>(replicas_.size());
      Replica r;
      r.process = std::make_unique<ServerProcess>(
          DISCERN_SERVER_BINARY,
          std::vector<std::string>{"--port=0", "--metrics_port=0",
                                   "--model_store=" + location_,
                                   "--log_level=info", "--shutdown_grace_s=1"},
          std::vector<std::pair<std::string, std::string>>{},
          absl::StrCat(dir_, "/replica", i, ".log"));
      r.address = r.process->WaitForAddress();
      ASSERT_FALSE(r.address.empty())
          << "replica " << i << " did not start; see " << dir_ << "/replica"
          << i << ".log";
      r.metrics_address = r.process->WaitForMetricsAddress();
      r.stub = Connect(r.address);
      replicas_.push_back(std::move(r));
    }
  }

  Replica& replica(int i) { return replicas_[i]; }

  // Waits up to `timeout` for `done`; the time it took, or -1 s.
  template <typename Done>
  static absl::Duration WaitFor(absl::Duration timeout, Done done,
                                absl::Duration step = absl::Milliseconds(5)) {
    const absl::Time start = absl::Now();
    while (absl::Now() - start < timeout) {
      if (done()) return absl::Now() - start;
      absl::SleepFor(step);
    }
    return absl::Seconds(-1);
  }

  std::string dir_;
  std::string location_;
  std::unique_ptr<PostgresServer> pg_;
  std::vector<Replica> replicas_;
};

// A registration through A is recognised in frames sent to C within 1 s; a
// deletion through B stops C recognising it within 1 s.
TEST_P(ReplicasTest, RegistrationAndDeletionReachEveryReplicaWithinOneSecond) {
  StartReplicas(3);
  v1::Discern::Stub* a = replica(0).stub.get();
  v1::Discern::Stub* b = replica(1).stub.get();
  v1::Discern::Stub* c = replica(2).stub.get();
  EXPECT_EQ(Detected(c).count("mug"), 0u);
  EXPECT_EQ(Info(c).model_store_backend(),
            GetParam() == Backend::kSqlite ? "sqlite" : "postgresql");

  int64_t id = 0;
  ASSERT_TRUE(Register(a, "mug", &id).ok());
  const absl::Time registered = absl::Now();
  // Frames go to C one after the other from the moment A acknowledged.
  absl::Duration sent_after = absl::ZeroDuration();
  bool recognised = false;
  while (!recognised && absl::Now() - registered < absl::Seconds(10)) {
    sent_after = absl::Now() - registered;
    recognised = Detected(c).count("mug") > 0;
  }
  ASSERT_TRUE(recognised) << "C never recognised the model registered via A";
  std::printf("registered via A: first recognising frame sent to C %.0f ms "
              "after the acknowledgement\n",
              absl::ToDoubleMilliseconds(sent_after));
  EXPECT_LT(sent_after, absl::Seconds(1) * kSlowdown);
  // Every replica holds the revision of that registration.
  const int64_t revision = Info(a).model_store_revision();
  EXPECT_GT(revision, 0);
  EXPECT_GE(Info(c).model_store_revision(), revision);
  EXPECT_EQ(MetricValue(replica(2).metrics_address,
                        "discern_model_store_revision"),
            std::to_string(Info(c).model_store_revision()));
  EXPECT_EQ(MetricValue(replica(2).metrics_address, "discern_model_store_up"),
            "1");

  ASSERT_TRUE(Delete(b, id).ok());
  const absl::Time deleted = absl::Now();
  bool gone = false;
  while (!gone && absl::Now() - deleted < absl::Seconds(10)) {
    sent_after = absl::Now() - deleted;
    gone = Detected(c).count("mug") == 0;
  }
  ASSERT_TRUE(gone) << "C still recognises the model deleted via B";
  std::printf("deleted via B: first frame sent to C without it %.0f ms after "
              "the acknowledgement\n",
              absl::ToDoubleMilliseconds(sent_after));
  EXPECT_LT(sent_after, absl::Seconds(1) * kSlowdown);
  EXPECT_EQ(Detected(c).count("mug"), 0u);  // and it stays gone
  EXPECT_EQ(Info(a).model_count(), 0u);
}

// 100 registrations through A: the time until C's recognizer holds each, p50
// and p99 (target: p99 under 1 s).
TEST_P(ReplicasTest, HundredRegistrationsAreVisibleOnOtherReplicasWithinASecond) {
  StartReplicas(3);
  v1::Discern::Stub* a = replica(0).stub.get();
  v1::Discern::Stub* c = replica(2).stub.get();
  constexpr int kRegistrations = 100;
  std::vector<double> visible_ms;
  for (int k = 1; k <= kRegistrations; ++k) {
    ASSERT_TRUE(Register(a, absl::StrCat("object-", k), nullptr, k % 2).ok());
    const absl::Duration took = WaitFor(absl::Seconds(10), [&] {
      return Info(c).model_count() >= static_cast<uint32_t>(k);
    });
    ASSERT_GE(took, absl::ZeroDuration()) << "registration " << k
                                          << " never reached C";
    visible_ms.push_back(absl::ToDoubleMilliseconds(took));
  }
  std::printf(
      "%s: %d registrations via A visible on C after p50 %.1f ms, p99 %.1f "
      "ms, max %.1f ms\n",
      GetParam() == Backend::kSqlite ? "sqlite" : "postgresql",
      kRegistrations, Percentile(visible_ms, 0.5), Percentile(visible_ms, 0.99),
      Percentile(visible_ms, 1.0));
  EXPECT_LT(Percentile(visible_ms, 0.99), 1000.0 * kSlowdown);
  EXPECT_EQ(Listed(c).size(), static_cast<size_t>(kRegistrations));
}

// The reload does not pause analyses: C's analysis latency while 100 models
// stream into the store (written by this process, so that the only extra work
// on C is applying them) against its latency with none.
TEST_P(ReplicasTest, AnalysisLatencyHoldsWhileModelsStreamIn) {
  StartReplicas(1);
  v1::Discern::Stub* c = replica(0).stub.get();
  ASSERT_TRUE(Register(c, "seed").ok());
  auto analyse_ms = [&] {
    const absl::Time start = absl::Now();
    EXPECT_EQ(Detected(c).count("seed"), 1u);
    return absl::ToDoubleMilliseconds(absl::Now() - start);
  };
  std::vector<double> quiet;
  for (int i = 0; i < 12; ++i) quiet.push_back(analyse_ms());
  ASSERT_OK_AND_ASSIGN(std::unique_ptr<store::ModelStore> store,
                       store::ModelStore::Open(location_));
  std::atomic<bool> done{false};
  std::atomic<int> added{0};
  std::thread writer([&] {
    for (int k = 0; k < 100 && !done.load(); ++k) {
      if (store->Add(store::SyntheticModel(absl::StrCat("streamed-", k), k + 1,
                                           300, false))
              .ok()) {
        ++added;
      }
      absl::SleepFor(absl::Milliseconds(50));
    }
  });
  std::vector<double> busy;
  while (added.load() < 100 && busy.size() < 200) busy.push_back(analyse_ms());
  done = true;
  writer.join();
  ASSERT_GE(WaitFor(absl::Seconds(10),
                    [&] { return Info(c).model_count() == 101u; }),
            absl::ZeroDuration());
  // The same index size as at the end of the stream, nothing streaming.
  std::vector<double> after;
  for (int i = 0; i < 12; ++i) after.push_back(analyse_ms());
  std::printf(
      "%s: C's analyses p50 %.1f ms quiet with 1 model, %.1f ms while %d "
      "models streamed in (%zu analyses), %.1f ms after with all of them\n",
      GetParam() == Backend::kSqlite ? "sqlite" : "postgresql",
      Percentile(quiet, 0.5), Percentile(busy, 0.5), added.load(), busy.size(),
      Percentile(after, 0.5));
  ASSERT_FALSE(busy.empty());
  // A pause for the reload would cost whole analyses; the index growing to
  // 100 more models is what `after` measures. Under a sanitizer an analysis
  // takes seconds, so the stream holds two or three of them and the writer's
  // own (instrumented) work shares the two cores: the figures are printed,
  // not bounded.
  if (kSlowdown == 1.0) {
    EXPECT_GE(busy.size(), 5u);
    EXPECT_LT(Percentile(busy, 0.5),
              2.0 * std::max(Percentile(quiet, 0.5), Percentile(after, 0.5)) +
                  100.0);
  }
}

// Two replicas registering one label at the same instant: one wins, the other
// gets ALREADY_EXISTS, and the store holds the label once.
TEST_P(ReplicasTest, SameLabelAtOnceOnTwoReplicasLetsOneWin) {
  StartReplicas(2);
  for (int round = 0; round < 5; ++round) {
    const std::string label = absl::StrCat("contested-", round);
    std::atomic<int> ready{0};
    grpc::Status sa, sb;
    auto run = [&](v1::Discern::Stub* stub, grpc::Status* out) {
      ++ready;
      while (ready.load() < 2) {
      }
      *out = Register(stub, label);
    };
    std::thread ta(run, replica(0).stub.get(), &sa);
    std::thread tb(run, replica(1).stub.get(), &sb);
    ta.join();
    tb.join();
    EXPECT_NE(sa.ok(), sb.ok()) << sa.error_message() << " / "
                                << sb.error_message();
    const grpc::Status& lost = sa.ok() ? sb : sa;
    EXPECT_EQ(lost.error_code(), grpc::StatusCode::ALREADY_EXISTS)
        << lost.error_message();
  }
  const std::set<std::string> listed = Listed(replica(0).stub.get());
  EXPECT_EQ(listed.size(), 5u);
  // And both recognizers converge on the five.
  EXPECT_GE(WaitFor(absl::Seconds(5), [&] {
              return Info(replica(0).stub.get()).model_count() == 5 &&
                     Info(replica(1).stub.get()).model_count() == 5;
            }),
            absl::ZeroDuration());
}

INSTANTIATE_TEST_SUITE_P(Backends, ReplicasTest,
                         ::testing::Values(Backend::kSqlite,
                                           Backend::kPostgres),
                         BackendName);

// --- PostgreSQL faults ------------------------------------------------------

class PostgresFaultTest : public ReplicasTest {};

// The database stopped while a stream runs: the stream goes on (recognising
// the models already loaded), registrations fail with UNAVAILABLE, health
// stays SERVING; when the database is back the replica reconnects and catches
// up with what another replica registered meanwhile.
TEST_P(PostgresFaultTest, DatabaseStoppedWhileStreamingThenBack) {
  StartReplicas(2);
  v1::Discern::Stub* a = replica(0).stub.get();
  v1::Discern::Stub* b = replica(1).stub.get();
  ASSERT_TRUE(Register(a, "before").ok());
  ASSERT_GE(WaitFor(absl::Seconds(5),
                    [&] { return Info(b).model_count() == 1; }),
            absl::ZeroDuration());

  // A stream to B for the whole test.
  std::atomic<bool> stop{false};
  std::atomic<int> results{0}, recognised{0}, errors{0};
  std::thread streamer([&] {
    grpc::ClientContext context;
    auto stream = b->StreamAnalyze(&context);
    std::thread reader([&] {
      v1::StreamAnalyzeResponse r;
      while (stream->Read(&r)) {
        ++results;
        if (r.result().has_error()) ++errors;
        for (const v1::Detection& d : r.result().detections())
          if (d.label() == "before") ++recognised;
      }
    });
    for (int i = 0; !stop.load(); ++i) {
      v1::StreamAnalyzeRequest request;
      *request.mutable_frame() = Frames()[0];
      request.mutable_frame()->set_frame_id(absl::StrCat("f", i));
      if (i == 0) *request.mutable_options() = RecognitionOptions();
      if (!stream->Write(request)) break;
    }
    stream->WritesDone();
    reader.join();
    stream->Finish();
  });
  ASSERT_GE(WaitFor(absl::Seconds(30), [&] { return results.load() >= 2; }),
            absl::ZeroDuration());

  ASSERT_TRUE(pg_->Stop().ok());
  const int results_at_stop = results.load();
  // Registrations: UNAVAILABLE, at once (no hang).
  const absl::Time start = absl::Now();
  const grpc::Status refused = Register(b, "during");
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::UNAVAILABLE)
      << refused.error_message();
  EXPECT_LT(absl::Now() - start, absl::Seconds(20));  // SIFT + a fast failure
  // Analyses go on with the loaded model; health stays SERVING.
  ASSERT_GE(WaitFor(absl::Seconds(30),
                    [&] { return results.load() >= results_at_stop + 3; }),
            absl::ZeroDuration());
  EXPECT_GT(recognised.load(), 0);
  EXPECT_EQ(errors.load(), 0);
  {
    grpc::ClientContext context;
    v1::GetServerInfoResponse info;
    EXPECT_TRUE(b->GetServerInfo(&context, {}, &info).ok());
    EXPECT_EQ(info.model_count(), 1u);
  }
  // The watcher notices at its next check: at most PostgreSQL's revision poll
  // interval (2 s, server/model_sync.h) after the stop, plus the check itself.
  EXPECT_GE(WaitFor(
                absl::Seconds(5),
                [&] {
                  return MetricValue(replica(1).metrics_address,
                                     "discern_model_store_up") == "0";
                },
                absl::Milliseconds(50)),
            absl::ZeroDuration())
      << "discern_model_store_up still "
      << MetricValue(replica(1).metrics_address, "discern_model_store_up");

  // Back: A registers (retrying while it reconnects), B catches up.
  ASSERT_TRUE(pg_->Restart().ok());
  grpc::Status again;
  for (int i = 0; i < 60; ++i) {
    again = Register(a, "after");
    if (again.ok()) break;
    absl::SleepFor(absl::Milliseconds(200));
  }
  ASSERT_TRUE(again.ok()) << again.error_message();
  const absl::Duration caught_up =
      WaitFor(absl::Seconds(15), [&] { return Info(b).model_count() == 2; });
  EXPECT_GE(caught_up, absl::ZeroDuration()) << "B did not catch up";
  std::printf("database back: B caught up %.0f ms after A's registration\n",
              absl::ToDoubleMilliseconds(caught_up));
  EXPECT_EQ(
      MetricValue(replica(1).metrics_address, "discern_model_store_up"), "1");
  // B registers again too.
  EXPECT_TRUE(Register(b, "after-b").ok());
  stop = true;
  streamer.join();
}

// SIGKILL of a server while it handles 20 registrations: every acknowledged
// model is in the store and whole, nothing half-written is visible, and the
// other replica recognises exactly what the store holds.
TEST_P(PostgresFaultTest, ServerKilledDuringRegistrationsLosesNothing) {
  StartReplicas(2);
  v1::Discern::Stub* a = replica(0).stub.get();
  std::mutex mu;
  std::vector<int64_t> acknowledged;
  std::atomic<int> attempted{0};
  std::thread registrar([&] {
    for (int i = 0; i < 20; ++i) {
      ++attempted;
      int64_t id = 0;
      if (!Register(a, absl::StrCat("killed-", i), &id, i % 2).ok()) break;
      std::lock_guard<std::mutex> lock(mu);
      acknowledged.push_back(id);
    }
  });
  ASSERT_GE(WaitFor(absl::Seconds(60),
                    [&] {
                      std::lock_guard<std::mutex> lock(mu);
                      return acknowledged.size() >= 5;
                    }),
            absl::ZeroDuration());
  replica(0).process->Signal(SIGKILL);
  registrar.join();
  EXPECT_EQ(replica(0).process->Wait(absl::Seconds(10)), 128 + SIGKILL);
  std::printf("killed after %zu acknowledged of %d attempted registrations\n",
              acknowledged.size(), attempted.load());

  ASSERT_OK_AND_ASSIGN(std::unique_ptr<store::ModelStore> store,
                       store::ModelStore::Open(location_));
  ASSERT_OK_AND_ASSIGN(std::string check, store->IntegrityCheck());
  EXPECT_EQ(check, "ok");
  ASSERT_OK_AND_ASSIGN(std::vector<store::ModelSummary> all, store->List());
  std::set<int64_t> stored;
  for (const store::ModelSummary& m : all) {
    stored.insert(m.id);
    EXPECT_TRUE(store->Get(m.id).ok()) << "model " << m.id << " is not whole";
  }
  for (int64_t id : acknowledged)
    EXPECT_TRUE(stored.count(id)) << "acknowledged model " << id << " lost";
  // At most the one in flight was stored without an acknowledgement.
  EXPECT_LE(stored.size(), acknowledged.size() + 1);
  v1::Discern::Stub* b = replica(1).stub.get();
  EXPECT_GE(WaitFor(absl::Seconds(5),
                    [&] { return Info(b).model_count() == stored.size(); }),
            absl::ZeroDuration());
}

// A database restored from an older backup: the replicas converge to what it
// holds (models registered after the backup are no longer recognised, the
// ones it has are).
TEST_P(PostgresFaultTest, RestoredOlderBackupConverges) {
  StartReplicas(2);
  v1::Discern::Stub* a = replica(0).stub.get();
  v1::Discern::Stub* b = replica(1).stub.get();
  ASSERT_TRUE(Register(a, "kept-1").ok());
  ASSERT_TRUE(Register(a, "kept-2").ok());
  const std::string dump = dir_ + "/backup.sql";
  ASSERT_TRUE(pg_->Dump("discern", dump).ok());
  int64_t deleted_id = 0;
  ASSERT_TRUE(Register(b, "after-backup", &deleted_id).ok());
  ASSERT_TRUE(Register(b, "after-backup-2").ok());
  ASSERT_GE(WaitFor(absl::Seconds(5),
                    [&] { return Info(a).model_count() == 4; }),
            absl::ZeroDuration());

  ASSERT_TRUE(pg_->RestoreReplacing("discern", dump).ok());
  const absl::Time restored = absl::Now();
  const std::set<std::string> want = {"kept-1", "kept-2"};
  const absl::Duration converged = WaitFor(
      absl::Seconds(30),
      [&] {
        return Info(a).model_count() == 2 && Info(b).model_count() == 2;
      },
      absl::Milliseconds(50));
  ASSERT_GE(converged, absl::ZeroDuration())
      << "A holds " << Info(a).model_count() << ", B "
      << Info(b).model_count();
  std::printf("restored backup: both replicas converged %.0f ms after it\n",
              absl::ToDoubleMilliseconds(absl::Now() - restored));
  EXPECT_EQ(Listed(a), want);
  EXPECT_EQ(Listed(b), want);
  EXPECT_EQ(Detected(b).count("after-backup"), 0u);
  // Registrations go on from the restored state.
  EXPECT_TRUE(Register(b, "after-restore").ok());
  EXPECT_GE(WaitFor(absl::Seconds(5),
                    [&] { return Info(a).model_count() == 3; }),
            absl::ZeroDuration());
}

INSTANTIATE_TEST_SUITE_P(Backends, PostgresFaultTest,
                         ::testing::Values(Backend::kPostgres), BackendName);

}  // namespace
}  // namespace discern::server
