// File: core/io/recording.h
//
// Robot recordings read message by message: MCAP files (ROS 2's default
// storage since Iron, and any other MCAP with ROS 2 CDR or ROS 1 messages),
// rosbag2 sqlite3 databases (.db3, the default of Humble) and ROS 1 bags. A
// Recording lists its topics and the messages of each, in file order, and reads
// any message's serialized bytes on demand, so a long recording is indexed once
// and then played in constant memory. Decoding the bytes is ros_messages.h's
// job.
//
// MCAP (the published specification, version 0x30): records inside and outside
// chunks; chunks stored uncompressed, "zstd" or "lz4" (LZ4 frame format). A
// file with a summary section is read through its chunk indexes; a file
// without one (an unindexed writer, or a recorder that crashed before writing
// the summary) is scanned from the start, and a file cut short plays up to the
// last complete message before the cut, with a warning saying where it was cut
// and what was lost. Every length is checked against the bytes that hold it
// before it is used, and chunk CRCs are verified when present.
//
// rosbag2 sqlite3: the "topics" and "messages" tables of a .db3 file.
//
// ROS 1 bags (format 2.0): the chunks (none, bz2, lz4) and their connection
// and message records, scanned in file order; the index at the end is not
// needed, so an unindexed or cut bag plays up to its last complete chunk.
//
//   DISCERN_ASSIGN_OR_RETURN(std::unique_ptr<Recording> bag,
//                            OpenRecording("run.mcap"));
//   for (const RecordingMessage& m : bag->messages()) {
//     DISCERN_ASSIGN_OR_RETURN(std::string bytes, bag->Read(m)); ... }

#ifndef DISCERN_CORE_IO_RECORDING_H_
#define DISCERN_CORE_IO_RECORDING_H_

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace discern::io {

// How a topic's messages are serialized.
enum class MessageEncoding {
  kCdr,   // ROS 2 (OMG CDR / XCDR, with its 4-byte encapsulation header)
  kRos1,  // ROS 1 serialization
  kOther  // anything else (protobuf, JSON, ...): listed, never decoded
};

struct RecordingTopic {
  std::string name;  // "/camera/color/image_raw"
  // The message type with the ROS 2 "/msg/" removed: "sensor_msgs/Image" for
  // both "sensor_msgs/msg/Image" (ROS 2) and "sensor_msgs/Image" (ROS 1).
  std::string type;
  std::string encoding_name;  // as recorded: "cdr", "ros1", "protobuf", ...
  MessageEncoding encoding = MessageEncoding::kOther;
  int64_t message_count = 0;
};

struct RecordingMessage {
  int topic = 0;            // index into topics()
  int64_t log_time_ns = 0;  // when the recorder received it
  // Where the bytes are (the format's own address: for MCAP the chunk and the
  // offset in it, or the file offset; for sqlite3 the row id).
  int64_t block = -1;
  uint64_t offset = 0;
  uint64_t size = 0;
};

struct RecordingOptions {
  // The largest chunk (uncompressed) or single message accepted, in bytes;
  // larger ones are an error rather than an allocation. 1..2^40.
  uint64_t max_block_bytes = uint64_t{1} << 30;
};

// OK, or kInvalidArgument naming the field.
absl::Status Validate(const RecordingOptions& options);

class Recording {
 public:
  virtual ~Recording() = default;

  // "mcap", "rosbag2 sqlite3" or "ros1 bag".
  virtual std::string format() const = 0;
  const std::string& path() const { return path_; }
  const std::vector<RecordingTopic>& topics() const { return topics_; }
  // Every message, in file order (MCAP: chunk by chunk; sqlite3: by time).
  const std::vector<RecordingMessage>& messages() const { return messages_; }
  // What was wrong but did not stop the recording from playing: a file cut
  // short, a chunk that failed its CRC or does not decompress, a missing
  // summary. Each names the place in the file.
  const std::vector<std::string>& warnings() const { return warnings_; }

  // The serialized bytes of `message` (one of messages()). Errors
  // (kInvalidArgument, kDataLoss for a file changed since it was opened):
  // the storage's. Safe to call from several threads.
  absl::StatusOr<std::string> Read(const RecordingMessage& message) const {
    return ReadPrefix(message, message.size);
  }
  // The first min(max_bytes, message.size) bytes only (a header, cheaply).
  virtual absl::StatusOr<std::string> ReadPrefix(
      const RecordingMessage& message, uint64_t max_bytes) const = 0;

  // "topic (type, N messages)" lines of every topic, for error messages.
  std::string DescribeTopics() const;

 protected:
  std::string path_;
  std::vector<RecordingTopic> topics_;
  std::vector<RecordingMessage> messages_;
  std::vector<std::string> warnings_;
};

// An MCAP file on disk. Errors: kNotFound for a missing file;
// kInvalidArgument for a file that is not MCAP (bad magic), a chunk compressed
// with anything but zstd or lz4, or a record that contradicts itself.
absl::StatusOr<std::unique_ptr<Recording>> OpenMcapFile(
    const std::string& path, const RecordingOptions& options = {});

// The same over bytes in memory (a copy is kept); `name` stands for the path
// in messages.
absl::StatusOr<std::unique_ptr<Recording>> OpenMcapBytes(
    std::string bytes, const std::string& name = "<memory>",
    const RecordingOptions& options = {});

// A rosbag2 sqlite3 database (.db3). Errors: kNotFound for a missing file,
// kInvalidArgument for a file that is not SQLite or lacks rosbag2's tables.
absl::StatusOr<std::unique_ptr<Recording>> OpenRosbag2Sqlite(
    const std::string& path, const RecordingOptions& options = {});

// A ROS 1 bag (format 2.0; chunks none, bz2 or lz4), and the same over bytes
// in memory. Errors: kNotFound for a missing file; kInvalidArgument for a file
// that is not a version 2.0 bag, a chunk compressed otherwise, or a record
// that contradicts itself. A bag cut short plays up to its last complete chunk
// (a warning).
absl::StatusOr<std::unique_ptr<Recording>> OpenRos1Bag(
    const std::string& path, const RecordingOptions& options = {});
absl::StatusOr<std::unique_ptr<Recording>> OpenRos1BagBytes(
    std::string bytes, const std::string& name = "<memory>",
    const RecordingOptions& options = {});

// "sensor_msgs/msg/Image" -> "sensor_msgs/Image".
std::string NormalizeRosType(std::string_view type);

// The encoding named by an MCAP message_encoding or a rosbag2
// serialization_format ("cdr" -> kCdr, "ros1" -> kRos1).
MessageEncoding MessageEncodingFromName(std::string_view name);

}  // namespace discern::io

#endif  // DISCERN_CORE_IO_RECORDING_H_
