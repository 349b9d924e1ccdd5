// File: core/io/rosbag2_sqlite.cc
//
// rosbag2's sqlite3 storage: the "topics" table (id, name, type,
// serialization_format) and the "messages" table (id, topic_id, timestamp,
// data), opened read-only and immutable, so a recording is never modified and
// no journal or WAL file is created beside it.

#include <sqlite3.h>

#include <filesystem>
#include <map>
#include <mutex>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_replace.h"
#include "core/common/status_macros.h"
#include "core/io/recording.h"

namespace discern::io {
namespace {

class SqliteRecording final : public Recording {
 public:
  explicit SqliteRecording(const RecordingOptions& options)
      : options_(options) {}
  ~SqliteRecording() override {
    if (read_ != nullptr) sqlite3_finalize(read_);
    if (db_ != nullptr) sqlite3_close(db_);
  }

  std::string format() const override { return "rosbag2 sqlite3"; }

  absl::Status Load(const std::string& path) {
    path_ = path;
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec))
      return absl::NotFoundError(absl::StrCat(path, ": no such file"));
    const std::string uri = absl::StrCat(
        "file:",
        absl::StrReplaceAll(path, {{"%", "%25"}, {"?", "%3f"}, {"#", "%23"}}),
        "?immutable=1");
    if (sqlite3_open_v2(uri.c_str(), &db_,
                        SQLITE_OPEN_READONLY | SQLITE_OPEN_URI,
                        nullptr) != SQLITE_OK)
      return Fail("cannot open as SQLite");
    std::map<int64_t, int> topic_of;
    {
      sqlite3_stmt* st = nullptr;
      if (sqlite3_prepare_v2(db_,
                             "SELECT id, name, type, serialization_format FROM "
                             "topics ORDER BY id",
                             -1, &st, nullptr) != SQLITE_OK) {
        return Fail(
            "not a rosbag2 database (no topics table with id, name, type, "
            "serialization_format)");
      }
      int rc;
      while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
        RecordingTopic t;
        t.name = Text(st, 1);
        t.type = NormalizeRosType(Text(st, 2));
        t.encoding_name = Text(st, 3);
        t.encoding = MessageEncodingFromName(t.encoding_name);
        topic_of[sqlite3_column_int64(st, 0)] =
            static_cast<int>(topics_.size());
        topics_.push_back(std::move(t));
      }
      sqlite3_finalize(st);
      if (rc != SQLITE_DONE) return Fail("reading the topics table failed");
    }
    {
      sqlite3_stmt* st = nullptr;
      if (sqlite3_prepare_v2(db_,
                             "SELECT id, topic_id, timestamp, length(data) "
                             "FROM messages ORDER BY timestamp, id",
                             -1, &st, nullptr) != SQLITE_OK) {
        return Fail(
            "not a rosbag2 database (no messages table with id, topic_id, "
            "timestamp, data)");
      }
      int rc;
      while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
        auto it = topic_of.find(sqlite3_column_int64(st, 1));
        if (it == topic_of.end()) {
          sqlite3_finalize(st);
          return Fail(absl::StrCat("message ", sqlite3_column_int64(st, 0),
                                   " has topic_id ",
                                   sqlite3_column_int64(st, 1),
                                   ", which the topics table does not list"));
        }
        RecordingMessage m;
        m.topic = it->second;
        m.log_time_ns = sqlite3_column_int64(st, 2);
        m.block = sqlite3_column_int64(st, 0);
        m.size = static_cast<uint64_t>(
            std::max<int64_t>(0, sqlite3_column_int64(st, 3)));
        ++topics_[m.topic].message_count;
        messages_.push_back(m);
      }
      sqlite3_finalize(st);
      if (rc != SQLITE_DONE)
        return Fail("reading the messages table failed (a damaged database?)");
    }
    if (sqlite3_prepare_v2(
            db_, "SELECT substr(data, 1, ?2) FROM messages WHERE id = ?1", -1,
            &read_, nullptr) != SQLITE_OK)
      return Fail("cannot prepare the message query");
    return absl::OkStatus();
  }

  absl::StatusOr<std::string> ReadPrefix(const RecordingMessage& m,
                                         uint64_t max_bytes) const override {
    if (m.size > options_.max_block_bytes) {
      return absl::InvalidArgumentError(absl::StrCat(
          path_, ": message ", m.block, " of ", m.size,
          " bytes is above the limit of ", options_.max_block_bytes));
    }
    std::lock_guard<std::mutex> lock(mu_);
    sqlite3_reset(read_);
    sqlite3_bind_int64(read_, 1, m.block);
    sqlite3_bind_int64(
        read_, 2,
        static_cast<int64_t>(std::min<uint64_t>(max_bytes, INT32_MAX)));
    if (sqlite3_step(read_) != SQLITE_ROW)
      return absl::DataLossError(
          absl::StrCat(path_, ": message ", m.block, " is gone"));
    const void* blob = sqlite3_column_blob(read_, 0);
    const int n = sqlite3_column_bytes(read_, 0);
    std::string out(blob != nullptr ? static_cast<const char*>(blob) : "",
                    static_cast<size_t>(std::max(n, 0)));
    sqlite3_reset(read_);
    return out;
  }

 private:
  static std::string Text(sqlite3_stmt* st, int column) {
    const unsigned char* t = sqlite3_column_text(st, column);
    return t != nullptr ? reinterpret_cast<const char*>(t) : "";
  }
  absl::Status Fail(absl::string_view reason) const {
    return absl::InvalidArgumentError(absl::StrCat(
        path_, ": ", reason,
        db_ != nullptr ? absl::StrCat(" (", sqlite3_errmsg(db_), ")") : ""));
  }

  RecordingOptions options_;
  sqlite3* db_ = nullptr;
  mutable std::mutex mu_;
  sqlite3_stmt* read_ = nullptr;
};

}  // namespace

absl::StatusOr<std::unique_ptr<Recording>> OpenRosbag2Sqlite(
    const std::string& path, const RecordingOptions& options) {
  DISCERN_RETURN_IF_ERROR(Validate(options));
  auto recording = std::make_unique<SqliteRecording>(options);
  DISCERN_RETURN_IF_ERROR(recording->Load(path));
  return std::unique_ptr<Recording>(std::move(recording));
}

}  // namespace discern::io
