// File: core/io/mcap_writer.h
//
// Writes MCAP files (the published specification, version 0x30): a header,
// the schemas and channels as they are added, messages in chunks (zstd, lz4 or
// uncompressed) each followed by its message indexes, and on Close() the
// summary (schemas, channels, statistics, chunk indexes) with its CRC and the
// footer, so that readers can seek by time. A file whose writer never closed
// it still holds every complete chunk before the cut (recording.h reads it).
//
//   DISCERN_ASSIGN_OR_RETURN(std::unique_ptr<McapWriter> w,
//   McapWriter::Create("out.mcap")); DISCERN_ASSIGN_OR_RETURN(uint16_t schema,
//   w->AddSchema("foxglove.RawImage", "protobuf", descriptor_set));
//   DISCERN_ASSIGN_OR_RETURN(uint16_t channel, w->AddChannel("/camera",
//   "protobuf", schema)); DISCERN_RETURN_IF_ERROR(w->Write(channel, stamp_ns,
//   stamp_ns, bytes)); DISCERN_RETURN_IF_ERROR(w->Close());

#ifndef DISCERN_CORE_IO_MCAP_WRITER_H_
#define DISCERN_CORE_IO_MCAP_WRITER_H_

#include <cstdint>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace discern::io {

struct McapWriterOptions {
  std::string profile;               // the header's profile: "", "ros2", ...
  std::string compression = "zstd";  // "", "zstd" or "lz4"
  uint64_t chunk_bytes = 1 << 20;  // a chunk is closed past this, 1 KiB..1 GiB
  int zstd_level = 3;              // 1..19
};

// OK, or kInvalidArgument naming the field.
absl::Status Validate(const McapWriterOptions& options);

class McapWriter {
 public:
  // Creates (truncates) `path`. Errors: invalid options, a file that cannot
  // be created (kInvalidArgument with the path).
  static absl::StatusOr<std::unique_ptr<McapWriter>> Create(
      const std::string& path, const McapWriterOptions& options = {});
  ~McapWriter();  // closes the file without a summary when Close() was not
                  // called

  // Ids from 1. Errors: more than 65535 schemas / channels, a channel on a
  // schema that was not added, after Close().
  absl::StatusOr<uint16_t> AddSchema(std::string_view name,
                                     std::string_view encoding,
                                     std::string_view data);
  absl::StatusOr<uint16_t> AddChannel(
      std::string_view topic, std::string_view message_encoding,
      uint16_t schema_id,
      const std::map<std::string, std::string>& metadata = {});

  // One message. Errors: an unknown channel, a write that fails, after Close().
  absl::Status Write(uint16_t channel_id, uint64_t log_time_ns,
                     uint64_t publish_time_ns, std::string_view data);

  // The last chunk, the summary and the footer; the file is complete. Errors:
  // a write that fails.
  absl::Status Close();

  const std::string& path() const { return path_; }
  uint64_t message_count() const { return message_count_; }

 private:
  struct ChunkIndex {
    uint64_t start_time = 0, end_time = 0, offset = 0, length = 0;
    std::map<uint16_t, uint64_t> message_index_offsets;
    uint64_t message_index_length = 0;
    uint64_t compressed_size = 0, uncompressed_size = 0;
  };
  McapWriter(std::FILE* file, std::string path, McapWriterOptions options);
  absl::Status Put(std::string_view bytes);
  absl::Status FlushChunk();

  std::FILE* file_;
  std::string path_;
  McapWriterOptions options_;
  uint64_t offset_ = 0;
  bool closed_ = false;
  std::vector<std::string> schema_records_;   // for the summary
  std::vector<std::string> channel_records_;  // for the summary
  std::vector<uint16_t> channel_schema_;      // schema id of channel i + 1
  // The open chunk.
  std::string chunk_records_;
  uint64_t chunk_start_ = 0, chunk_end_ = 0;
  std::map<uint16_t, std::vector<std::pair<uint64_t, uint64_t>>>
      chunk_index_;  // channel -> (time, offset)
  std::vector<ChunkIndex> chunks_;
  // Statistics.
  uint64_t message_count_ = 0;
  uint64_t first_time_ = UINT64_MAX, last_time_ = 0;
  std::map<uint16_t, uint64_t> channel_counts_;
};

}  // namespace discern::io

#endif  // DISCERN_CORE_IO_MCAP_WRITER_H_
